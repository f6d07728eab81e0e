"""Boundary splitting of two matched polygons to the interior size bound.

Triangles on a boundary edge longer than the size bound can never meet it, so edge splitting
(paper §3.1, "split long edges to avoid long skinny triangles") would only ever split interior
edges around them and collapse their angles.  Each boundary edge is therefore cut into
``k = ceil(max(|a_i a_i+1| / h_P, |b_i b_i+1| / h_Q))`` equal parts in BOTH shapes at the same
fractions: the inserted points are collinear with the edge, so the outlines and the boundary
correspondence (linear along each edge) do not change.

An edge's split points depend only on its two endpoints in both shapes and the bounds, and are
computed from the same end whichever way the edge is traversed, so an edge shared by two pieces
(a cut between a hole and an outline) is split bit for bit identically in both.
"""
from __future__ import annotations

import numpy as np

__all__ = ["boundary_split_counts", "fan_split_boundary", "split_boundary"]


def boundary_split_counts(a, b, max_edge_p, max_edge_q):
    """Number of equal parts of each boundary edge i -> i+1 (>= 1)."""
    la = np.linalg.norm(np.roll(a, -1, axis=0) - a, axis=1) / max_edge_p
    lb = np.linalg.norm(np.roll(b, -1, axis=0) - b, axis=1) / max_edge_q
    return np.maximum(1, np.ceil(np.maximum(la, lb) * (1.0 - 1e-12))).astype(np.int64)


def split_boundary(a, b, max_edge_p, max_edge_q, counts=None):
    """Matched polygons ``a``, ``b`` (n, 2) with every edge split into
    :func:`boundary_split_counts` equal parts (or ``counts``, one per edge, if given).  Returns
    (a2, b2, corners): the refined polygons, still matched vertex by vertex, and the index in them
    of each input vertex (increasing, ``corners[0] = 0``)."""
    n = len(a)
    k = boundary_split_counts(a, b, max_edge_p, max_edge_q) if counts is None else np.asarray(counts)
    corners = np.concatenate([[0], np.cumsum(k)[:-1]])
    if np.all(k == 1):
        return a, b, corners
    edge = np.repeat(np.arange(n), k)
    j = np.arange(int(k.sum())) - corners[edge]
    nxt = (edge + 1) % n
    # canonical end of each edge: the lexicographically smaller (a, b) endpoint
    key0 = np.column_stack([a, b])[edge]
    key1 = np.column_stack([a, b])[nxt]
    diff = key0 != key1
    first = np.argmax(diff, axis=1)
    rows = np.arange(len(edge))
    flip = key0[rows, first] > key1[rows, first]
    lo = np.where(flip, nxt, edge)
    hi = np.where(flip, edge, nxt)
    m = np.where(flip, k[edge] - j, j)
    f = (m / k[edge])[:, None]
    out = []
    for p in (a, b):
        q = p[lo] + f * (p[hi] - p[lo])
        q[j == 0] = p[edge[j == 0]]
        out.append(q)
    return out[0], out[1], corners


def fan_split_boundary(P, Q, T, n, a2, b2, corners):
    """Insert the split points of :func:`split_boundary` into a compatible triangulation whose
    boundary is the unsplit polygon (vertices 0..n-1).  Every triangle with a split edge gets a
    new interior vertex at its centroid (the same barycentric point in both shapes, so inside in
    both) and becomes a fan from it onto its three edges, split edges in their pieces: the pieces
    are collinear with the edge, so every new triangle is positive wherever the old one was.
    Returns (P, Q, T) with the refined boundary first (vertices 0..len(a2)-1, in order), then the
    old interior vertices in their order, then the centroids."""
    m = len(a2)
    if m == n:
        return P, Q, T
    k = np.diff(np.append(corners, m))
    end = np.roll(corners, -1)
    # split boundary edges of each triangle corner r (directed edge T[r] -> T[r+1])
    u, v = T, np.roll(T, -1, axis=1)
    on_edge = (u < n) & (v == (u + 1) % n) & (k[np.minimum(u, n - 1)] > 1)
    hit = np.nonzero(on_edge.any(axis=1))[0]
    remap = np.concatenate([corners, m + np.arange(len(P) - n)])
    c = len(P) - n + m + np.arange(len(hit))           # centroid ids
    tri = T[hit]
    cen_p = P[tri].mean(axis=1)
    cen_q = Q[tri].mean(axis=1)
    T = remap[T]
    new = []
    for r in range(3):
        a_, b_ = remap[tri[:, r]], remap[tri[:, (r + 1) % 3]]
        split_r = on_edge[hit, r]
        plain = ~split_r
        new.append(np.column_stack([a_[plain], b_[plain], c[plain]]))
        e = tri[split_r, r]                             # boundary edge index = its start vertex
        if len(e) == 0:
            continue
        rep = np.repeat(np.arange(len(e)), k[e])
        j = np.arange(len(rep)) - np.repeat(np.cumsum(k[e]) - k[e], k[e])
        s0 = corners[e][rep] + j
        s1 = np.where(j == k[e][rep] - 1, end[e][rep], s0 + 1)
        new.append(np.column_stack([s0, s1, c[split_r][rep]]))
    keep = np.ones(len(T), dtype=bool)
    keep[hit] = False
    T = np.vstack([T[keep]] + new)
    return np.vstack([a2, P[n:], cen_p]), np.vstack([b2, Q[n:], cen_q]), T
