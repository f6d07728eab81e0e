"""Overlay of two polygon triangulations on a common convex domain (Aronov-Seidel-Souvaine).

Paper §3.1: "The general scheme [2] is to first triangulate each polygon independently. Then,
both polygons are mapped to a regular n-gon so that corresponding boundary vertices coincide.
The compatible triangulation is established by overlaying the two edge sets in the convex n-gon.
The resulting new interior vertices are then mapped back into the original polygons, yielding
compatible triangulations of the source and target shapes."

Here the convex domain is the unit circle, boundary vertex i placed at the angle given by the mean
normalised arc length of the two matched outlines.  Because every vertex of both input
triangulations lies on the circle, the arrangement is decided combinatorially: chords (p, q) and
(r, s) cross iff their endpoints interleave.  Crossings become Steiner points; faces of the
arrangement (each the intersection of a triangle of A with a triangle of B, hence convex) are fan
triangulated; every vertex is mapped back by the barycentric (here: linear, along its chord)
coordinates of the triangle of A resp. B that contains it, so no triangle flips in either shape.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Overlay", "chord_crossings", "circle_embedding", "interior_chords", "overlay_triangulations"]


@dataclass
class Overlay:
    """Result of :func:`overlay_triangulations`.

    ``points_a`` / ``points_b`` (k, 2): vertex positions in polygon A and B; ``triangles`` (m, 3)
    counter-clockwise in both; the first n vertices are the boundary vertices in order, the
    remaining ``n_steiner`` are edge crossings; ``circle`` (k, 2) the positions in the convex
    domain."""
    points_a: np.ndarray
    points_b: np.ndarray
    triangles: np.ndarray
    circle: np.ndarray
    n_boundary: int
    n_steiner: int


def circle_embedding(a, b):
    """Unit-circle positions of the n matched boundary vertices: angle = 2*pi * mean of the
    normalised arc lengths of ``a`` and ``b`` (both counter-clockwise, vertex i <-> vertex i)."""
    def narc(p):
        seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
        return s / seg.sum()
    th = np.pi * (narc(np.asarray(a, float)) + narc(np.asarray(b, float)))
    return np.column_stack([np.cos(th), np.sin(th)])


def interior_chords(tris, n):
    """Unique interior edges (p < q) of a triangulation whose vertices are the n boundary vertices."""
    t = np.asarray(tris, dtype=np.int64)
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    e = np.sort(e, axis=1)
    e = np.unique(e, axis=0)
    bnd = (e[:, 1] - e[:, 0] == 1) | ((e[:, 0] == 0) & (e[:, 1] == n - 1))
    return e[~bnd]


def chord_crossings(ca, cb, block=2048):
    """All pairs (ia, ib) of chords of A and B whose endpoints interleave (vectorised blocks)."""
    out_a, out_b = [], []
    r, s = cb[:, 0][None, :], cb[:, 1][None, :]
    for k in range(0, len(ca), block):
        p = ca[k:k + block, 0][:, None]
        q = ca[k:k + block, 1][:, None]
        hit = ((p < r) & (r < q) & (q < s)) | ((r < p) & (p < s) & (s < q))
        ia, ib = np.nonzero(hit)
        out_a.append(ia + k)
        out_b.append(ib)
    if not out_a:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(out_a), np.concatenate(out_b)


def overlay_triangulations(a, b, tri_a, tri_b, circle=None):
    """Compatible triangulation of two matched polygons from independent triangulations.

    ``a``, ``b``: (n, 2) counter-clockwise, vertex i <-> vertex i.  ``tri_a``, ``tri_b``:
    triangulations of a and b using only the boundary vertices (e.g. from
    :func:`core.triangulate.constrained_delaunay`).  Returns an :class:`Overlay`."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    n = len(a)
    if len(b) != n:
        raise ValueError("overlay_triangulations: polygons must have the same vertex count")
    C = circle_embedding(a, b) if circle is None else np.asarray(circle, dtype=float)
    ea = interior_chords(tri_a, n)
    eb = interior_chords(tri_b, n)
    # shared chords are kept once (as A chords); they cannot be crossed by anything
    key_a = ea[:, 0] * n + ea[:, 1]
    key_b = eb[:, 0] * n + eb[:, 1]
    eb = eb[~np.isin(key_b, key_a)]
    ia, ib = chord_crossings(ea, eb)
    nx = len(ia)
    # crossing parameters in the circle: c0 + t (c1 - c0) = e0 + u (e1 - e0)
    c0, c1 = C[ea[ia, 0]], C[ea[ia, 1]]
    e0, e1 = C[eb[ib, 0]], C[eb[ib, 1]]
    d1, d2, w = c1 - c0, e1 - e0, e0 - c0
    den = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    t = (w[:, 0] * d2[:, 1] - w[:, 1] * d2[:, 0]) / den
    u = (w[:, 0] * d1[:, 1] - w[:, 1] * d1[:, 0]) / den
    t = np.clip(t, 1e-12, 1 - 1e-12)
    u = np.clip(u, 1e-12, 1 - 1e-12)
    X = c0 + t[:, None] * d1
    xid = n + np.arange(nx)

    # ---- planar graph: boundary edges + chords split at their crossings
    # every edge piece carries the chord (endpoints P->Q as circle indices) it lies on, so that
    # directions are taken from exact chord directions
    chord_all = np.concatenate([ea, eb])                       # chord c
    c_of_x_a = ia
    c_of_x_b = len(ea) + ib
    # (chord, param, vertex) for chord endpoints and crossings
    ch = np.concatenate([np.arange(len(chord_all)), np.arange(len(chord_all)), c_of_x_a, c_of_x_b])
    prm = np.concatenate([np.zeros(len(chord_all)), np.ones(len(chord_all)), t, u])
    vid = np.concatenate([chord_all[:, 0], chord_all[:, 1], xid, xid])
    o = np.lexsort((prm, ch))
    ch, vid = ch[o], vid[o]
    same = ch[1:] == ch[:-1]
    e_u = vid[:-1][same]
    e_v = vid[1:][same]
    e_c = ch[:-1][same]
    # direction of the piece u->v equals that of its chord P->Q
    dirv = C[chord_all[e_c, 1]] - C[chord_all[e_c, 0]]
    bu = np.arange(n)
    bv = (bu + 1) % n
    bdir = C[bv] - C[bu]
    hu = np.concatenate([e_u, e_v, bu, bv])        # half-edge origins
    hv = np.concatenate([e_v, e_u, bv, bu])        # half-edge destinations
    hd = np.concatenate([dirv, -dirv, bdir, -bdir])
    ang = np.arctan2(hd[:, 1], hd[:, 0])
    nh = len(hu)
    E = len(e_u)
    twin = np.concatenate([np.arange(E, 2 * E), np.arange(E), 2 * E + n + np.arange(n),
                           2 * E + np.arange(n)])
    order = np.lexsort((ang, hu))                  # grouped by origin, CCW by angle
    pos = np.empty(nh, dtype=np.int64)
    pos[order] = np.arange(nh)
    nv = n + nx
    start = np.searchsorted(hu[order], np.arange(nv))
    deg = np.bincount(hu, minlength=nv)
    # next(h) = outgoing edge at dest(h) just clockwise of twin(h)
    tw = twin
    v = hv
    ptw = pos[tw] - start[v]
    nxt = order[start[v] + (ptw - 1) % deg[v]]
    # ---- faces
    visited = np.zeros(nh, dtype=bool)
    nxt_l = nxt.tolist()
    hu_l = hu.tolist()
    tris = []
    # skip the outer face: it is the cycle of reversed boundary half-edges
    visited[2 * E + n:] = True
    for h0 in range(nh):
        if visited[h0]:
            continue
        face = []
        h = h0
        while not visited[h]:
            visited[h] = True
            face.append(hu_l[h])
            h = nxt_l[h]
        for k in range(1, len(face) - 1):
            tris.append((face[0], face[k], face[k + 1]))
    T = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    # ---- map back: along the A chord into A, along the B chord into B
    pa = np.empty((nv, 2))
    pb = np.empty((nv, 2))
    pa[:n], pb[:n] = a, b
    if nx:
        pa[n:] = a[ea[ia, 0]] + t[:, None] * (a[ea[ia, 1]] - a[ea[ia, 0]])
        pb[n:] = b[eb[ib, 0]] + u[:, None] * (b[eb[ib, 1]] - b[eb[ib, 0]])
    circ = np.vstack([C, X])
    return Overlay(points_a=pa, points_b=pb, triangles=T, circle=circ, n_boundary=n, n_steiner=nx)
