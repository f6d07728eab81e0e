"""Initial triangulations with few overlay crossings (an addition to paper §3.1).

Every crossing of a chord of the source triangulation with a chord of the target triangulation
becomes a Steiner point of the overlay (:mod:`.overlay`), and on pairs whose outlines differ a
lot, two independent constrained Delaunay triangulations cross hundreds of times: the overlay is
then a mesh of slivers that the smoothing cannot open and the splitting multiplies.  The paper
asks for "similar triangulations" of similar regions; here that is made an optimisation: the
triangulation of one polygon is chosen, among all its triangulations, to minimise

    sum over its chords c of  crossings(c, chords of the other triangulation)
      + mu * sum over its triangles t of (1 / sin(smallest angle of t) - 1),

by the classic O(n^3) dynamic programme over sub-polygons (i, j) (minimum-weight triangulation
of a simple polygon, chords restricted to its valid diagonals); whether two chords cross is
combinatorial (their endpoints interleave on the circle of the overlay).  The two polygons are
re-triangulated in turn, each against the other's current triangulation, a few rounds.  The
shape term keeps the chords from becoming slivers; ``mu`` weighs one crossing against it.
"""
from __future__ import annotations

import numpy as np

from ..engine import jit
from .diagonals import valid_diagonals
from .overlay import chord_crossings, interior_chords

__all__ = ["crossing_count", "fewer_crossings", "min_weight_triangulation"]


def _valid_matrix(P):
    """(n, n) bool: (i, j) is a boundary edge or a diagonal of the CCW polygon P."""
    n = len(P)
    i, j = np.triu_indices(n, 2)
    keep = ~((i == 0) & (j == n - 1))
    i, j = i[keep], j[keep]
    ok = valid_diagonals(P, np.column_stack([i, j]))
    V = np.zeros((n, n), dtype=bool)
    V[i[ok], j[ok]] = True
    k = np.arange(n)
    V[k, (k + 1) % n] = True
    return V | V.T


def _crossing_matrix(n, chords):
    """W[i, j] (i < j): how many of ``chords`` (k, 2), i < j rows, cross chord (i, j): those with
    i < p < j < q or p < i < q < j, counted for all (i, j) at once from the 2D prefix sums of the
    chords' (p, q) histogram (two rectangle counts per chord (i, j))."""
    W = np.zeros((n, n))
    if len(chords) == 0:
        return W
    H = np.zeros((n + 1, n + 1))
    np.add.at(H, (chords[:, 0], chords[:, 1]), 1.0)
    S = np.zeros((n + 2, n + 2))
    S[1:, 1:] = H.cumsum(0).cumsum(1)           # S[a, b]: chords with p < a, q < b

    def rect(p0, p1, q0, q1):
        return S[p1, q1] - S[p0, q1] - S[p1, q0] + S[p0, q0]
    i, j = np.triu_indices(n, 2)
    W[i, j] = rect(i + 1, j, j + 1, n) + rect(0, i, i + 1, j)
    return W


def _shape_penalty(P, i, k, j):
    """1 / sin(smallest angle) - 1 of the triangles (i, k, j) of P (index arrays broadcast): 0
    for an equilateral triangle, growing without bound towards a sliver."""
    a, b, c = P[i], P[k], P[j]

    def angle(u, v, w):
        e1, e2 = v - u, w - u
        cr = np.abs(e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0])
        return np.arctan2(cr, (e1 * e2).sum(-1))
    m = np.minimum(np.minimum(angle(a, b, c), angle(b, c, a)), angle(c, a, b))
    return 1.0 / np.maximum(np.sin(m), 1e-9) - 1.0


def min_weight_triangulation(P, W, mu, valid=None, compiled=False):
    """Triangulation (m, 3), counter-clockwise, of the CCW polygon P minimising the sum of the
    chord weights ``W[i, j]`` (i < j) plus ``mu`` times the shape penalty of its triangles (see
    the module docstring), over the triangulations whose chords are diagonals of P.

    Dynamic programme over the sub-polygons i..j, all those of one index span d at once:
    C[i, j] = W[i, j] + min over k of (C[i, k] + C[k, j] + mu * penalty(i, k, j)), the
    triangle (i, k, j) allowed when its three sides are edges or diagonals of P.  None if the
    diagonal test admits no triangulation (a near-degenerate polygon).  ``valid``: the (n, n)
    matrix of edges and diagonals of P, if already computed.  ``compiled``: the programme by the
    compiled kernel (:mod:`.crossings_kernel`, one sub-polygon at a time; the same choices)."""
    n = len(P)
    V = _valid_matrix(P) if valid is None else valid
    C = np.full((n, n), np.inf)
    K = np.full((n, n), -1, dtype=np.int64)
    if compiled:
        jit.kernels("planar.crossings_kernel").min_weight_table(
            np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(W, dtype=float), float(mu),
            np.ascontiguousarray(V), C, K)
    else:
        _min_weight_table(P, W, mu, V, C, K)
    if K[0, n - 1] < 0:
        return None
    tris, stack = [], [(0, n - 1)]
    while stack:
        i, j = stack.pop()
        if j - i < 2:
            continue
        k = int(K[i, j])
        tris.append((i, k, j))
        stack += [(i, k), (k, j)]
    return np.asarray(tris, dtype=np.int64)


def _min_weight_table(P, W, mu, V, C, K):
    """The tables C and K of :func:`min_weight_triangulation`, all sub-polygons of one index
    span at once (numpy)."""
    n = len(P)
    idx = np.arange(n)
    C[idx[:-1], idx[1:]] = 0.0
    for d in range(2, n):
        i = idx[:n - d]
        j = i + d
        i = i[V[i, j]]
        if len(i) == 0:
            continue
        j = i + d
        k = i[:, None] + np.arange(1, d)[None, :]
        ii, jj = np.broadcast_to(i[:, None], k.shape), np.broadcast_to(j[:, None], k.shape)
        ok = V[ii, k] & V[k, jj]
        cost = np.where(ok, C[ii, k] + C[k, jj], np.inf)
        fin = np.isfinite(cost)
        cost[fin] += mu * _shape_penalty(P, ii[fin], k[fin], jj[fin])
        b = np.argmin(cost, axis=1)
        best = cost[np.arange(len(i)), b]
        good = np.isfinite(best)
        C[i[good], j[good]] = best[good] + W[i[good], j[good]]
        K[i[good], j[good]] = k[np.arange(len(i)), b][good]


def crossing_count(ta, tb, n):
    """Overlay Steiner points of two triangulations of matched n-gons: crossings of their chords
    (a chord in both counts once and is crossed by nothing)."""
    ca, cb = interior_chords(ta, n), interior_chords(tb, n)
    cb = cb[~np.isin(cb[:, 0] * n + cb[:, 1], ca[:, 0] * n + ca[:, 1])]
    return len(chord_crossings(ca, cb)[0])


def fewer_crossings(a, b, ta, tb, *, mu=0.1, rounds=2, compiled=False):
    """Re-triangulate the matched CCW polygons a and b in turn (b against ``ta``, then a against
    the new b, ``rounds`` times) by :func:`min_weight_triangulation`; returns the pair (ta, tb)
    with the fewest crossings (:func:`crossing_count`) seen, the given one if none has fewer.
    ``compiled``: see :func:`min_weight_triangulation`."""
    n = len(a)
    va, vb = _valid_matrix(a), _valid_matrix(b)
    best = (crossing_count(ta, tb, n), ta, tb)
    for _ in range(rounds):
        tb2 = min_weight_triangulation(b, _crossing_matrix(n, interior_chords(ta, n)), mu, vb, compiled)
        if tb2 is None:
            break
        ta2 = min_weight_triangulation(a, _crossing_matrix(n, interior_chords(tb2, n)), mu, va, compiled)
        if ta2 is None:
            break
        ta, tb = ta2, tb2
        c = crossing_count(ta, tb, n)
        if c < best[0]:
            best = (c, ta, tb)
    return best[1], best[2]
