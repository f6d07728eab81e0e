"""Graded boundary splitting of two matched polygons.

:func:`.boundary.split_boundary` cuts each boundary edge into equal parts at the same fractions in
both shapes, so a short edge next to a long one stays a jump of the boundary spacing, and where
the jump is in one shape only (a feature of one outline matched to a short straight stretch of the
other), a jump of the length ratio between the shapes that the triangles at that vertex must
absorb alone (needles in one shape, caps in the other).

Here each shape gets its own spacing function along its outline, the graded size bound that the
edge splitting uses inside (:class:`.refinement.EdgeSizing`):
``h(x) = min(H, gamma * h_v + alpha * |x - v|)`` over the vertices v, with ``h_v`` the shorter of
v's two edges and H the size bound (gamma = 2, alpha = 0.5: a piece may be twice the short edge
at its end, and further pieces grow by about e^alpha = 1.65).  An edge gets
``k = max(ceil(int dx / h))`` pieces over the two shapes (at least the equal split's count), and
the pieces of each shape are placed at equal steps of its own ``int dx / h``: they stay on the
edge and in order, the original vertices still match and the outlines do not change; only the
correspondence along the edge becomes piecewise linear, so the length ratio between the shapes is
graded across the vertex too.

Edges whose spacing is the bound all along in both shapes (``gamma * h_v >= H`` at both ends)
keep the equal split bit for bit; the others depend on their neighbours, so pieces sharing a cut
edge must not use this (see ``CompatibleOptions.grade_boundary``).
"""
from __future__ import annotations

import numpy as np

from .boundary import boundary_split_counts, split_boundary

__all__ = ["graded_split_boundary"]

_SAMPLES = 33   # samples per edge of the integral of 1 / h


def _spacing_integral(p, bound, gamma, alpha):
    """Cumulative integral of 1 / h along each edge i -> i+1 of polygon ``p``, sampled at
    ``_SAMPLES`` equal steps (trapezoids): (n, _SAMPLES), first column 0; and whether h is the
    bound all along the edge."""
    length = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    h_v = gamma * np.minimum(length, np.roll(length, 1))
    h_w = np.roll(h_v, -1)
    x = np.linspace(0.0, 1.0, _SAMPLES)[None, :] * length[:, None]
    h = np.minimum(np.minimum(h_v[:, None] + alpha * x, h_w[:, None] + alpha * (length[:, None] - x)), bound)
    f = 1.0 / h
    steps = 0.5 * (f[:, 1:] + f[:, :-1]) * np.diff(x, axis=1)
    flat = (h_v >= bound) & (h_w >= bound)
    return np.concatenate([np.zeros((len(p), 1)), np.cumsum(steps, axis=1)], axis=1), flat


def _fractions(cum, k):
    """Where along each edge (fraction of its length) its ``k`` pieces start, at equal steps of
    the sampled integral ``cum``: one array of sum(k) values, 0 at each edge's first piece."""
    n = len(cum)
    edge = np.repeat(np.arange(n), k)
    j = np.arange(int(k.sum())) - np.repeat(np.cumsum(k) - k, k)
    # one increasing sequence over all edges: edge i's normalised integral shifted by 2 i
    xp = (cum / cum[:, -1:] + 2.0 * np.arange(n)[:, None]).ravel()
    fp = np.tile(np.linspace(0.0, 1.0, _SAMPLES), n)
    return np.interp(j / k[edge] + 2.0 * edge, xp, fp)


def graded_split_boundary(a, b, max_edge_p, max_edge_q, gamma=2.0, alpha=0.5):
    """Matched polygons ``a``, ``b`` (n, 2) with every edge split to the graded spacing of each
    shape (see the module docstring).  Returns (a2, b2, corners) as
    :func:`.boundary.split_boundary`."""
    (cum_a, flat_a), (cum_b, flat_b) = (_spacing_integral(p, h, gamma, alpha)
                                        for p, h in ((a, max_edge_p), (b, max_edge_q)))
    need = np.maximum(cum_a[:, -1], cum_b[:, -1])
    k = np.maximum(boundary_split_counts(a, b, max_edge_p, max_edge_q),
                   np.ceil(need * (1.0 - 1e-9)).astype(np.int64))
    a2, b2, corners = split_boundary(a, b, max_edge_p, max_edge_q, counts=k)
    n = len(a)
    edge = np.repeat(np.arange(n), k)
    graded = ~(flat_a & flat_b)[edge] & (k[edge] > 1)
    graded[corners] = False
    if graded.any():
        for p, p2, cum in ((a, a2, cum_a), (b, b2, cum_b)):
            f = _fractions(cum, k)[graded, None]
            e = edge[graded]
            p2[graded] = p[e] + f * (p[(e + 1) % n] - p[e])
    return a2, b2, corners
