"""Common diagonals of two matched polygons: chords valid in both, shared by both initial
triangulations so that the overlay (paper §3.1) never cuts them."""
from __future__ import annotations

import heapq

import numpy as np

from .overlay import chord_crossings
from .triangulate import constrained_delaunay, ear_clipping, lawson_flip

__all__ = ["common_diagonals", "triangulate_with_chords", "valid_diagonals"]


def _segments_cross_polygon(P, s0, s1, block=512):
    """For segments s0[k]-s1[k] (index pairs into polygon P), True if the open segment touches or
    crosses a polygon edge not incident to its endpoints."""
    n = len(P)
    Q = np.roll(P, -1, axis=0)
    out = np.zeros(len(s0), dtype=bool)
    scale = float(np.max(np.ptp(P, axis=0)))
    eps = 1e-12 * scale * scale
    lo = np.minimum(P, Q)
    hi = np.maximum(P, Q)
    for k in range(0, len(s0), block):
        i0 = s0[k:k + block]
        i1 = s1[k:k + block]
        A, B = P[i0], P[i1]
        slo, shi = np.minimum(A, B), np.maximum(A, B)
        bb = ((slo[:, None, 0] <= hi[None, :, 0]) & (lo[None, :, 0] <= shi[:, None, 0])
              & (slo[:, None, 1] <= hi[None, :, 1]) & (lo[None, :, 1] <= shi[:, None, 1]))
        e = np.arange(n)[None, :]
        inc = (e == i0[:, None]) | (e == i1[:, None]) | ((e + 1) % n == i0[:, None]) | \
              ((e + 1) % n == i1[:, None])
        bb &= ~inc
        r, c = np.nonzero(bb)
        if len(r) == 0:
            continue
        a, b, p, q = A[r], B[r], P[c], Q[c]

        def o(u, v, w):
            return (v[:, 0] - u[:, 0]) * (w[:, 1] - u[:, 1]) - (v[:, 1] - u[:, 1]) * (w[:, 0] - u[:, 0])
        o1, o2, o3, o4 = o(a, b, p), o(a, b, q), o(p, q, a), o(p, q, b)
        hit = (np.where(np.abs(o1) <= eps, 0, np.sign(o1)) * np.where(np.abs(o2) <= eps, 0, np.sign(o2)) <= 0) & \
              (np.where(np.abs(o3) <= eps, 0, np.sign(o3)) * np.where(np.abs(o4) <= eps, 0, np.sign(o4)) <= 0)
        out[k + np.unique(r[hit])] = True
    return out


def _in_cone(P, i, j):
    """Segment from vertex i towards vertex j starts into the polygon interior (CCW polygon;
    O'Rourke's InCone test), vectorised over index arrays."""
    n = len(P)
    a0, a, a1 = P[(i - 1) % n], P[i], P[(i + 1) % n]
    b = P[j]

    def o(u, v, w):
        return (v[..., 0] - u[..., 0]) * (w[..., 1] - u[..., 1]) - (v[..., 1] - u[..., 1]) * (w[..., 0] - u[..., 0])
    convex = o(a, a1, a0) >= 0
    conv_ok = (o(a, b, a0) > 0) & (o(b, a, a1) > 0)
    refl_ok = ~((o(a, b, a1) >= 0) & (o(b, a, a0) >= 0))
    return np.where(convex, conv_ok, refl_ok)


def valid_diagonals(P, e):
    """Which index pairs e (k, 2) are diagonals of the simple CCW polygon P."""
    if len(e) == 0:
        return np.zeros(0, dtype=bool)
    i, j = e[:, 0], e[:, 1]
    ok = _in_cone(P, i, j) & _in_cone(P, j, i)
    ok[ok] = ~_segments_cross_polygon(P, i[ok], j[ok])
    return ok


def _chord_angle(P, e):
    """Smallest angle between each chord e (k, 2) and the boundary edges at its endpoints."""
    n = len(P)
    out = np.full(len(e), np.pi)
    for s, t in ((e[:, 0], e[:, 1]), (e[:, 1], e[:, 0])):
        d = P[t] - P[s]
        for nb in (P[(s + 1) % n], P[(s - 1) % n]):
            f = nb - P[s]
            cr = np.abs(d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0])
            out = np.minimum(out, np.arctan2(cr, (d * f).sum(1)))
    return out


def common_diagonals(a, b, tri_a, tri_b, min_chord_angle=20.0):
    """Non-crossing set of chords that are diagonals of both polygons, taken from the chords of
    ``tri_a`` and ``tri_b``.  Sharing them in both initial triangulations removes every overlay
    crossing on them (an enhancement in the spirit of §3.1: "similar regions in the shapes will
    result in similar triangulations").  Chords making an angle below ``min_chord_angle``
    (degrees) with a boundary edge at an endpoint, in either polygon, are not shared: they would
    force slivers."""
    n = len(a)

    def chords(T):
        e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
        e = np.unique(e, axis=0)
        bnd = (e[:, 1] - e[:, 0] == 1) | ((e[:, 0] == 0) & (e[:, 1] == n - 1))
        return e[~bnd]
    ca, cb = chords(np.asarray(tri_a)), chords(np.asarray(tri_b))
    ka, kb = ca[:, 0] * n + ca[:, 1], cb[:, 0] * n + cb[:, 1]
    both = ca[np.isin(ka, kb)]
    ca_only = ca[~np.isin(ka, kb)]
    cb_only = cb[~np.isin(kb, ka)]
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    ga = ca_only[valid_diagonals(b, ca_only)]
    gb = cb_only[valid_diagonals(a, cb_only)]
    if min_chord_angle:
        lim = np.radians(min_chord_angle)
        ga = ga[(_chord_angle(a, ga) >= lim) & (_chord_angle(b, ga) >= lim)]
        gb = gb[(_chord_angle(a, gb) >= lim) & (_chord_angle(b, gb) >= lim)]
    # A chords never cross each other, nor B chords; resolve A/B conflicts greedily: repeatedly
    # drop the chord with the most remaining conflicts (lazy max-heap over conflict degrees)
    if len(ga) and len(gb):
        ia, ib = chord_crossings(ga, gb)
        na_ = len(ga)
        nbrs = [[] for _ in range(na_ + len(gb))]
        for x, y in zip(ia.tolist(), (ib + na_).tolist()):
            nbrs[x].append(y)
            nbrs[y].append(x)
        deg = [len(v) for v in nbrs]
        alive = [True] * len(nbrs)
        heap = [(-d, k) for k, d in enumerate(deg) if d > 0]
        heapq.heapify(heap)
        while heap:
            d, k = heapq.heappop(heap)
            if not alive[k] or -d != deg[k] or deg[k] == 0:
                continue
            alive[k] = False
            for w in nbrs[k]:
                if alive[w]:
                    deg[w] -= 1
                    if deg[w] > 0:
                        heapq.heappush(heap, (-deg[w], w))
        alive = np.asarray(alive)
        ga, gb = ga[alive[:na_]], gb[alive[na_:]]
    return np.concatenate([both, ga, gb]).astype(np.int64)


def _split_by_chords(n, chords):
    """Sub-polygons (lists of boundary indices, CCW) of an n-gon cut by non-crossing chords."""
    # walk: each region boundary alternates polygon edges and chords
    adj = {}
    for p, q in chords:
        adj.setdefault(int(p), []).append(int(q))
        adj.setdefault(int(q), []).append(int(p))
    # directed edges: polygon edges i->i+1 and both directions of chords; next edge after arriving
    # at v from u: the outgoing edge from v that is the first clockwise from v->u, which for points
    # in convex position is the candidate with the smallest ccw offset after u... use indices
    regions = []
    used = set()
    edges = [(i, (i + 1) % n) for i in range(n)]
    for p, q in chords:
        edges += [(int(p), int(q)), (int(q), int(p))]
    for e0 in edges:
        if e0 in used:
            continue
        poly = []
        e = e0
        while e not in used:
            used.add(e)
            u, v = e
            poly.append(u)
            # candidates leaving v: v+1 and chord partners; in convex position, the face to the
            # left of u->v continues with the partner w closest (in ccw order from v) to u going
            # backwards, i.e. maximise (w - v) mod n below (u - v) mod n
            du = (u - v) % n
            best, bd = (v + 1) % n, 1
            for w in adj.get(v, ()):
                dw = (w - v) % n
                if bd < dw < du:
                    best, bd = w, dw
            e = (v, best)
        regions.append(poly)
    return regions


def triangulate_with_chords(P, chords, method):
    """Triangulation of polygon P containing the given chords; each piece ear clipped, then
    Lawson flips with the chords fixed (constrained Delaunay) when method='delaunay'."""
    n = len(P)
    if len(chords) == 0:
        return constrained_delaunay(P) if method == "delaunay" else ear_clipping(P)
    tris = []
    for reg in _split_by_chords(n, chords):
        reg = np.asarray(reg)
        if len(reg) == 3:
            tris.append(reg[None, :])
        else:
            tris.append(reg[ear_clipping(P[reg])])
    T = np.concatenate(tris)
    if method == "delaunay":
        T = lawson_flip(P, T, fixed_edges=[tuple(c) for c in chords])
    return T
