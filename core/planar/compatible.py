"""Compatible triangulations of two matched polygons, with compatible mesh smoothing and edge
splitting (paper §3.1).

Pipeline (:func:`compatible_triangulation`):

1. initial triangulation of each polygon, constrained Delaunay by default ("we apply Delaunay
   triangulations as the initial triangulation"), ear clipping for the Fig. 7 comparison;
   by default with common diagonals (chords of the two CDTs valid in both polygons) used as
   constraints in both, which removes their crossings from the overlay (an addition in the
   spirit of "similar regions in the shapes will result in similar triangulations");
2. overlay on the unit circle (Aronov-Seidel-Souvaine), see :mod:`core.overlay`;
3. compatible mesh smoothing: "1. Moving interior vertices ... 2. Flipping interior edges
   simultaneously in both triangulations ... Given that an edge flip is legal in both
   triangulations, it is performed if the operation increases the overall minimum angle.  The
   above two operations are applied in turn until no valid flips are necessary";
4. edge splitting: "split long edges to avoid long skinny triangles ... After each edge split, the
   triangulations are smoothed" (Fig. 8, third row), done here in batches of independent edges,
   with a bound graded from the boundary spacing by default.

Every operation keeps every triangle positively oriented in both shapes and only moves interior
vertices, so the boundary (vertices 0..n-1, in order) and the polygon areas are preserved exactly.
"""
from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from .contours import find_self_intersection, match_contours, signed_area
from .overlay import _crossings, overlay_triangulations
from .triangulate import constrained_delaunay, ear_clipping, edge_adjacency, lawson_flip, signed_areas, triangle_angles

__all__ = [
    "CompatibleTriangulation",
    "compatible_triangulation",
    "compatible_triangulation_from_contours",
    "common_diagonals",
    "smooth_compatible",
    "split_long_edges",
    "collapse_bad_vertices",
    "check_compatible",
]


@dataclass
class CompatibleTriangulation:
    """Two triangulations with the same connectivity.

    ``source_points`` (k, 2), ``target_points`` (k, 2), ``triangles`` (m, 3) counter-clockwise in
    both shapes; ``boundary`` = ``arange(n_boundary)``: the boundary vertices come first, in
    counter-clockwise order, vertex i of the source corresponding to vertex i of the target.
    ``n_steiner`` counts the interior vertices; ``stats`` holds timings and angle figures."""
    source_points: np.ndarray
    target_points: np.ndarray
    triangles: np.ndarray
    boundary: np.ndarray
    n_steiner: int = 0
    stats: dict = field(default_factory=dict)

    @property
    def n_boundary(self):
        return len(self.boundary)

    def min_angle(self):
        """Smallest angle (degrees) over both shapes."""
        return float(np.degrees(min(triangle_angles(self.source_points, self.triangles).min(),
                                    triangle_angles(self.target_points, self.triangles).min())))


# --------------------------------------------------------------------------- quality helpers
def _min_angles(P, T):
    """Per-triangle minimum angle (radians); 0 for non-positive triangles."""
    ang = triangle_angles(P, T).min(axis=1)
    return np.where(signed_areas(P, T) > 0, ang, 0.0)


def _angles3(v, a, b):
    """Angles of triangles (v, a, b) (..., 2) arrays -> (min angle, signed double area)."""
    def ang(p, q, r):  # angle at p in triangle p q r
        u = q - p
        w = r - p
        cr = np.abs(u[..., 0] * w[..., 1] - u[..., 1] * w[..., 0])
        return np.arctan2(cr, (u * w).sum(-1))
    e1 = a - v
    e2 = b - v
    area2 = e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0]
    m = np.minimum(np.minimum(ang(v, a, b), ang(a, b, v)), ang(b, v, a))
    return m, area2


def check_compatible(ct_or_src, target=None, triangles=None, n_boundary=None):
    """Raise ``AssertionError`` unless the triangulation is valid in both shapes: every triangle
    positive (area above 1e-12 * diagonal^2, the threshold of ARAPInterpolator), triangle areas
    summing to the polygon area, boundary edges exactly the polygon edges.  Returns the minimum angle in degrees."""
    if target is None:
        ct = ct_or_src
        S, Tg, T, nb = ct.source_points, ct.target_points, ct.triangles, ct.n_boundary
    else:
        S, Tg, T, nb = ct_or_src, target, triangles, n_boundary
    diag2 = float(np.sum(np.ptp(np.vstack([S, Tg]), axis=0) ** 2))
    for P in (S, Tg):
        ar = signed_areas(P, T)
        # same degeneracy threshold as ARAPInterpolator (1e-12 * diagonal^2)
        assert ar.min() > 1e-12 * diag2, "a triangle is flipped or degenerate"
        A = signed_area(P[:nb])
        assert abs(ar.sum() - A) <= 1e-9 * abs(A), "triangle areas do not sum to the polygon area"
    nt, _ = edge_adjacency(T)
    tt, kk = np.nonzero(nt < 0)
    u = T[tt, kk]
    v = T[tt, (kk + 1) % 3]
    assert len(u) == nb, "boundary edge count differs from the polygon"
    assert np.all(u < nb) and np.all(v == (u + 1) % nb), "boundary edges are not the polygon edges"
    return float(np.degrees(min(_min_angles(S, T).min(), _min_angles(Tg, T).min())))


# --------------------------------------------------------------------------- common diagonals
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


def _valid_diagonals(P, e):
    """Which index pairs e (k, 2) are diagonals of the simple CCW polygon P."""
    if len(e) == 0:
        return np.zeros(0, dtype=bool)
    i, j = e[:, 0], e[:, 1]
    ok = _in_cone(P, i, j) & _in_cone(P, j, i)
    ok[ok] = ~_segments_cross_polygon(P, i[ok], j[ok])
    return ok


def _interleave(c, d):
    """Boolean matrix: chord c[k] crosses chord d[l] (endpoint indices interleave)."""
    p, q = c[:, 0][:, None], c[:, 1][:, None]
    r, s = d[:, 0][None, :], d[:, 1][None, :]
    return ((p < r) & (r < q) & (q < s)) | ((r < p) & (p < s) & (s < q))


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
    ga = ca_only[_valid_diagonals(b, ca_only)]
    gb = cb_only[_valid_diagonals(a, cb_only)]
    if min_chord_angle:
        lim = np.radians(min_chord_angle)
        ga = ga[(_chord_angle(a, ga) >= lim) & (_chord_angle(b, ga) >= lim)]
        gb = gb[(_chord_angle(a, gb) >= lim) & (_chord_angle(b, gb) >= lim)]
    # A chords never cross each other, nor B chords; resolve A/B conflicts greedily: repeatedly
    # drop the chord with the most remaining conflicts (lazy max-heap over conflict degrees)
    if len(ga) and len(gb):
        import heapq
        ia, ib = _crossings(ga, gb)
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


def _triangulate_with_chords(P, chords, method):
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


# --------------------------------------------------------------------------- smoothing
def _colour_classes(nv, T, movable, rng):
    """Independent sets of movable vertices (no two share a triangle), Luby style, vectorised."""
    e = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    e = e[movable[e[:, 0]] & movable[e[:, 1]]]
    left = movable.copy()
    classes = []
    while left.any():
        pr = rng.random(nv)
        pr[~left] = -1.0
        mx = np.full(nv, -1.0)
        if len(e):
            np.maximum.at(mx, e[:, 0], pr[e[:, 1]])
            np.maximum.at(mx, e[:, 1], pr[e[:, 0]])
        sel = left & (pr > mx)
        classes.append(np.nonzero(sel)[0])
        left &= ~sel
        if len(e):
            e = e[left[e[:, 0]] & left[e[:, 1]]]
    return classes


def _ring_table(T):
    """Triangle corners sorted by vertex: (a, b, start, deg) for :func:`_rings`."""
    vv = T.ravel()
    aa = np.roll(T, -1, axis=1).ravel()
    bb = np.roll(T, -2, axis=1).ravel()
    order = np.argsort(vv, kind="stable")
    vs, as_, bs = vv[order], aa[order], bb[order]
    nv = int(T.max()) + 1
    start = np.searchsorted(vs, np.arange(nv))
    deg = np.bincount(vv, minlength=nv)
    return as_, bs, start, deg


def _rings(T, verts, table=None):
    """Padded ring edges (a, b) of triangles (v, a, b) around each vertex in ``verts``."""
    as_, bs, start, deg = _ring_table(T) if table is None else table
    D = int(deg[verts].max()) if len(verts) else 0
    k = np.arange(D)[None, :]
    valid = k < deg[verts][:, None]
    idx = np.where(valid, start[verts][:, None] + k, 0)
    return as_[idx], bs[idx], valid


def _ring_quality(pos, A, B, valid, lim):
    """Local quality of candidate positions ``pos`` (..., c, 2) of vertices with padded rings
    A, B (c, D, 2): minus the largest angle cosine over the incident triangles (monotone in the
    minimum angle); -inf if a triangle would not be positive."""
    v = pos[..., None, :]
    e1 = A - v
    e2 = B - v
    e3 = B - A
    area2 = e1[..., 0] * e2[..., 1] - e1[..., 1] * e2[..., 0]
    l1 = (e1 * e1).sum(-1)
    l2 = (e2 * e2).sum(-1)
    l3 = (e3 * e3).sum(-1)
    # cosines at v, A, B (law of cosines)
    c_v = (l1 + l2 - l3) / np.sqrt(l1 * l2 + 1e-300)
    c_a = (l1 + l3 - l2) / np.sqrt(l1 * l3 + 1e-300)
    c_b = (l2 + l3 - l1) / np.sqrt(l2 * l3 + 1e-300)
    cmax = 0.5 * np.maximum(np.maximum(c_v, c_a), c_b)
    cmax = np.where(valid, cmax, -np.inf).max(axis=-1)
    bad = ((area2 <= lim) & valid).any(axis=-1)
    return np.where(bad, -np.inf, -cmax)


def _smooth_vertices(P, T, movable, rng, sweeps=6, tol=1e-4, other=None, laplace=False,
                     active=None, return_active=False):
    """Move interior vertices of ONE mesh to raise the minimum angle of their incident triangles
    (never creating a non-positive triangle; paper §3.1 "moving interior vertices", after Freitag
    et al.).  Candidates per vertex: ring centroid, mean of the equilateral apexes over the ring
    edges, and a numerical ascent step on the local minimum angle, each at several step lengths;
    the best is accepted if it raises the local minimum angle.  Vertices are processed in
    independent sets (no two share a triangle), all candidates of a set evaluated at once.
    Only vertices whose ring (or, with ``other``, whose ring in the other shape) changed since
    their last evaluation are re-evaluated: ``active`` (bool mask) seeds that set (default all);
    ``return_active`` also returns the vertices still to be re-evaluated plus those moved."""
    P_in = P
    P = P.copy()
    classes = _colour_classes(len(P), T, movable, rng)
    # bucket every independent set by vertex degree so the padded ring arrays stay small
    deg = np.bincount(T.ravel(), minlength=len(P))
    buckets = []
    for c in classes:
        if len(c) == 0:
            continue
        dc = deg[c]
        for lo, hi in ((0, 7), (7, 1 << 30)):
            sub = c[(dc > lo) & (dc <= hi)]
            if len(sub):
                buckets.append(sub)
    classes = buckets
    table = _ring_table(T)
    rings = [_rings(T, c, table) for c in classes]
    steps = np.array([1.0, 0.5, 0.2, 0.05])[:, None, None]
    scale = float(np.max(np.ptp(P, axis=0)))
    lim = 1e-10 * scale * scale
    # active: vertices whose ring changed since their last evaluation (exact: an unchanged ring
    # gives the same candidates and the same rejection); updated as soon as a set moves
    from scipy.sparse import coo_matrix
    eu = np.concatenate([T[:, 0], T[:, 1], T[:, 2]])
    ev = np.concatenate([T[:, 1], T[:, 2], T[:, 0]])
    adj = coo_matrix((np.ones(len(eu)), (eu, ev)), shape=(len(P), len(P))).tocsr()
    adj = adj + adj.T
    nxt_active = np.ones(len(P), dtype=bool) if active is None else active.copy()

    def touch(vs):
        x = np.zeros(len(P))
        x[vs] = 1.0
        hit = (adj @ x) > 0
        hit[vs] = True
        active[hit] = True
        nxt_active[hit] = True

    for _ in range(sweeps):
        moved = 0.0
        active = nxt_active
        nxt_active = np.zeros(len(P), dtype=bool)
        for cls, (RA, RB, valid) in zip(classes, rings):
            # only vertices whose ring changed since their last evaluation
            sel = active[cls]
            if not sel.any():
                continue
            if not sel.all():
                cls, RA, RB, valid = cls[sel], RA[sel], RB[sel], valid[sel]
            A, B = P[RA], P[RB]                                   # (c, D, 2)
            v = P[cls]
            q0 = _ring_quality(v, A, B, valid, lim)
            w = valid[..., None]
            cnt = valid.sum(1)[:, None]
            cen = (A * w).sum(1) / cnt
            if laplace:
                # untangling pre-pass: towards the ring centroid whenever the ring stays valid
                cand = v + np.array([1.0, 0.5, 0.25])[:, None, None] * (cen - v)
                q = _ring_quality(cand, A, B, valid, lim)
                ok = np.isfinite(q)
                first = np.argmax(ok, axis=0)
                acc = ok.any(axis=0)
                if acc.any():
                    newp = cand[first[acc], np.nonzero(acc)[0]]
                    moved = max(moved, float(np.abs(newp - v[acc]).max()) / scale)
                    P[cls[acc]] = newp
                    touch(cls[acc])
                continue
            e = B - A
            apex = 0.5 * (A + B) + (np.sqrt(3) / 2) * np.stack([-e[..., 1], e[..., 0]], -1)
            ideal = (apex * w).sum(1) / cnt
            elen = np.sqrt(((e ** 2).sum(-1) * valid).sum(1) / cnt[:, 0])
            h = 1e-4 * elen[:, None]
            qd = _ring_quality(np.stack([v + h * [1.0, 0.0], v + h * [0.0, 1.0]]), A, B, valid, lim)
            with np.errstate(invalid="ignore"):
                g = (qd - q0[None]).T / h
            g = np.where(np.isfinite(g), g, 0.0)
            gn = np.linalg.norm(g, axis=1, keepdims=True)
            gdir = np.where(gn > 0, g / np.maximum(gn, 1e-300), 0.0) * elen[:, None] * 0.25
            parts = [v + steps * (cen - v), v + steps * (ideal - v), v + steps * gdir]
            if other is not None:
                # where the other shape's ring, fitted to this ring by a similarity, puts v:
                # lowers the distortion between the two triangulations
                Ao = other[RA]
                vo = other[cls]
                zs = (A[..., 0] + 1j * A[..., 1])
                zo = (Ao[..., 0] + 1j * Ao[..., 1])
                ms = (zs * valid).sum(1) / cnt[:, 0]
                mo = (zo * valid).sum(1) / cnt[:, 0]
                ds, do = (zs - ms[:, None]) * valid, (zo - mo[:, None]) * valid
                rot = (ds * np.conj(do)).sum(1) / np.maximum((np.abs(do) ** 2).sum(1), 1e-300)
                zv = ms + rot * ((vo[:, 0] + 1j * vo[:, 1]) - mo)
                sim = np.stack([zv.real, zv.imag], 1)
                parts.append(v + steps * (sim - v))
            cand = np.concatenate(parts)                          # (K, c, 2)
            q = _ring_quality(cand, A, B, valid, lim)             # (K, c)
            k = np.argmax(q, axis=0)
            qb = q[k, np.arange(len(cls))]
            acc = qb > q0 + tol
            if acc.any():
                P[cls[acc]] = cand[k[acc], np.nonzero(acc)[0]]
                moved = max(moved, float((qb[acc] - q0[acc]).max()))
                touch(cls[acc])
        if moved < tol:
            break
    if return_active:
        return P, nxt_active | np.any(P != P_in, axis=1)
    return P


def _edge_table(T):
    nt, ne = edge_adjacency(T)
    t0, k = np.nonzero(nt >= 0)
    t1 = nt[t0, k]
    keep = t0 < t1
    t0, k, t1 = t0[keep], k[keep], t1[keep]
    e1 = ne[t0, k]
    a = T[t0, k]
    b = T[t0, (k + 1) % 3]
    c = T[t0, (k + 2) % 3]
    d = T[t1, (e1 + 2) % 3]
    return t0, t1, a, b, c, d


def _independent(t0, t1, score, m):
    """Subset of candidate edges (triangle pairs t0, t1) with no triangle used twice, greedy by
    score (vectorised claim: every triangle keeps its best candidate)."""
    if len(score) == 0:
        return np.zeros(0, dtype=bool)
    order = np.argsort(score, kind="stable")
    best = np.full(m, -1)
    idx = np.arange(len(score))
    best[t0[order]] = idx[order]   # later (higher score) assignments win
    best2 = np.full(m, -1)
    best2[t1[order]] = idx[order]
    # a triangle may appear as t0 of one candidate and t1 of another: merge the two claims
    claim = np.full(m, -1)
    sc = np.full(m, -np.inf)
    for arr in (best, best2):
        has = arr >= 0
        s = np.where(has, score[np.maximum(arr, 0)], -np.inf)
        up = s > sc
        claim[up] = arr[up]
        sc[up] = s[up]
    return (claim[t0] == idx) & (claim[t1] == idx)


def _flip_pass(S, G, T, max_rounds=50, tol=1e-6):
    """Flip interior edges simultaneously in both meshes when legal in both and raising the
    minimum angle of the two triangles (over both meshes).  Returns (T, number of flips)."""
    T = T.copy()
    total = 0
    eps_s = 1e-10 * float(np.max(np.ptp(S, axis=0))) ** 2
    eps_g = 1e-10 * float(np.max(np.ptp(G, axis=0))) ** 2
    for _ in range(max_rounds):
        t0, t1, a, b, c, d = _edge_table(T)
        if len(t0) == 0:
            break
        old = np.minimum.reduce([_min_angles(S, T[t0]), _min_angles(S, T[t1]),
                                 _min_angles(G, T[t0]), _min_angles(G, T[t1])])
        n0 = np.stack([c, a, d], 1)
        n1 = np.stack([d, b, c], 1)
        new = np.minimum.reduce([_min_angles(S, n0), _min_angles(S, n1),
                                 _min_angles(G, n0), _min_angles(G, n1)])
        cand = new > old + tol
        cand &= np.minimum(signed_areas(S, n0), signed_areas(S, n1)) > eps_s
        cand &= np.minimum(signed_areas(G, n0), signed_areas(G, n1)) > eps_g
        if not cand.any():
            break
        ci = np.nonzero(cand)[0]
        sel = _independent(t0[ci], t1[ci], (new - old)[ci], len(T))
        ci = ci[sel]
        T[t0[ci]] = n0[ci]
        T[t1[ci]] = n1[ci]
        total += len(ci)
    return T, total


def smooth_compatible(S, G, T, n_boundary, *, max_iter=6, seed=0, laplace=0):
    """Compatible mesh smoothing (§3.1): vertex moves in each shape and simultaneous flips, "applied
    in turn until no valid flips are necessary" (at most ``max_iter`` rounds).  Every accepted
    move/flip raises the local minimum angle, so the minimum angle never decreases.
    ``laplace`` > 0 first runs that many sweeps of plain validity-preserving centroid moves (not
    monotone in the angle; off by default).  Returns (S, G, T)."""
    rng = np.random.default_rng(seed)
    movable = np.zeros(len(S), dtype=bool)
    movable[n_boundary:] = True
    if laplace and movable.any():
        S = _smooth_vertices(S, T, movable, rng, sweeps=laplace, laplace=True)
        G = _smooth_vertices(G, T, movable, rng, sweeps=laplace, laplace=True)
    act_s = act_g = None
    nv = len(S)
    for _ in range(max_iter):
        if movable.any():
            # exact incremental re-evaluation: a vertex is revisited only if its ring changed
            # (moves, flips) in either shape since it was last evaluated, or it was still active
            S0 = S
            S, left_s = _smooth_vertices(S, T, movable, rng, other=G, active=act_s,
                                         return_active=True)
            mv = np.nonzero(np.any(S != S0, axis=1))[0]
            if act_g is not None:
                act_g = act_g | _near(T, mv, nv, rings=1)
            G0 = G
            G, left_g = _smooth_vertices(G, T, movable, rng, other=S, active=act_g,
                                         return_active=True)
            mv_g = np.nonzero(np.any(G != G0, axis=1))[0]
        T0 = T
        T, nf = _flip_pass(S, G, T)
        if nf == 0:
            break
        if movable.any():
            changed = np.nonzero(np.any(T != T0, axis=1))[0]
            chg = _near(T, np.unique(T0[changed]), nv, rings=1) | \
                _near(T, np.unique(T[changed]), nv, rings=1)
            act_s = left_s | chg | _near(T, mv_g, nv, rings=1)
            act_g = left_g | chg
    return S, G, T


def _near(T, verts, nv, rings=2):
    """Boolean mask of the vertices within ``rings`` triangle rings of ``verts``."""
    mark = np.zeros(nv, dtype=bool)
    mark[verts] = True
    for _ in range(rings):
        tm = mark[T].any(axis=1)
        mark[T[tm].ravel()] = True
    return mark


class _Sizing:
    """Graded edge-length bound of one shape: near the boundary the local boundary spacing h_b
    (mean length of the two boundary edges at the nearest boundary vertex) times ``gamma``,
    growing by ``alpha`` per unit distance from the boundary, capped by ``max_edge``."""

    def __init__(self, P, n_boundary, max_edge, gamma=2.0, alpha=0.5):
        from scipy.spatial import cKDTree
        B = P[:n_boundary]
        el = np.linalg.norm(np.roll(B, -1, axis=0) - B, axis=1)
        self.hb = 0.5 * (el + np.roll(el, 1))
        self.tree = cKDTree(B)
        self.max_edge, self.gamma, self.alpha = max_edge, gamma, alpha

    def __call__(self, X):
        d, k = self.tree.query(X)
        return np.minimum(self.max_edge, self.gamma * self.hb[k] + self.alpha * d)


def split_long_edges(S, G, T, n_boundary, max_edge_s, max_edge_g, *, smooth=True,
                     min_angle=None, max_rounds=80, max_vertices=None, seed=0, graded=False):
    """Split interior edges at their midpoints in both meshes at once (paper §3.1, Fig. 8 third
    row): every edge longer than the bound (``max_edge_s`` in the source, ``max_edge_g`` in the
    target) and, if ``min_angle`` (degrees) is given, the longest interior edge of every triangle
    whose minimum angle is below it in either mesh.  Each round splits an independent batch (no
    triangle touched twice, longest first) and then smooths the meshes around the new vertices
    and flips compatibly - "after each edge split, the triangulations are smoothed"."""
    rng = np.random.default_rng(seed)
    rounds = 0
    lim = None if min_angle is None else np.radians(min_angle)
    if graded:
        size_s = _Sizing(S, n_boundary, max_edge_s)
        size_g = _Sizing(G, n_boundary, max_edge_g)
    while rounds < max_rounds:
        rounds += 1
        t0, t1, a, b, c, d = _edge_table(T)
        if len(t0) == 0:
            break
        if graded:
            ls = np.linalg.norm(S[a] - S[b], axis=1) / size_s(0.5 * (S[a] + S[b]))
            lg = np.linalg.norm(G[a] - G[b], axis=1) / size_g(0.5 * (G[a] + G[b]))
        else:
            ls = np.linalg.norm(S[a] - S[b], axis=1) / max_edge_s
            lg = np.linalg.norm(G[a] - G[b], axis=1) / max_edge_g
        r = np.maximum(ls, lg)
        want = r > 1.0
        if lim is not None:
            qa = np.minimum(_min_angles(S, T), _min_angles(G, T))
            bad = np.nonzero(qa < lim)[0]
            if len(bad):
                eid = _edge_ids(T, t0, t1, a, b)
                # longest edge of each bad triangle (lengths relative to the bounds); skip the
                # triangle if that is a boundary edge (splitting another edge does not help)
                Tb = T[bad]
                Pn = np.roll(Tb, -1, axis=1)
                le = np.maximum(np.linalg.norm(S[Tb] - S[Pn], axis=2) / max_edge_s,
                                np.linalg.norm(G[Tb] - G[Pn], axis=2) / max_edge_g)
                kk = np.argmax(le, axis=1)
                pick = eid[bad, kk]
                want[pick[pick >= 0]] = True
        cand = np.nonzero(want)[0]
        if len(cand) == 0:
            break
        if max_vertices is not None and len(S) >= max_vertices:
            break
        sel = cand[_independent(t0[cand], t1[cand], r[cand], len(T))]
        if max_vertices is not None:
            sel = sel[np.argsort(-r[sel])][:max(1, max_vertices - len(S))]
        k = len(sel)
        mid = len(S) + np.arange(k)
        S = np.vstack([S, 0.5 * (S[a[sel]] + S[b[sel]])])
        G = np.vstack([G, 0.5 * (G[a[sel]] + G[b[sel]])])
        # t0 = (a, b, c) -> (a, m, c), (m, b, c); t1 = (b, a, d) -> (b, m, d), (m, a, d)
        A, B, C, D = a[sel], b[sel], c[sel], d[sel]
        T = T.copy()
        T[t0[sel]] = np.stack([A, mid, C], 1)
        T[t1[sel]] = np.stack([B, mid, D], 1)
        T = np.vstack([T, np.stack([mid, B, C], 1), np.stack([mid, A, D], 1)])
        if smooth:
            mov = _near(T, mid, len(S))
            mov[:n_boundary] = False
            S = _smooth_vertices(S, T, mov, rng, sweeps=4, other=G)
            G = _smooth_vertices(G, T, mov, rng, sweeps=4, other=S)
            T, _ = _flip_pass(S, G, T, max_rounds=10)
    return S, G, T


def _edge_ids(T, t0, t1, a, b):
    """(m, 3) interior-edge index of each triangle edge (edge k: T[:, k] -> T[:, k+1]), -1 on the
    boundary."""
    eid = np.full(T.shape, -1, dtype=np.int64)
    idx = np.arange(len(t0))
    for tt in (t0, t1):
        for k in range(3):
            u, v = T[tt, k], T[tt, (k + 1) % 3]
            hit = ((u == a) & (v == b)) | ((u == b) & (v == a))
            eid[tt[hit], k] = idx[hit]
    return eid


def collapse_bad_vertices(S, G, T, n_boundary, *, angle=15.0, max_passes=3, min_area=None):
    """Compatible edge collapses (an addition to the paper's smoothing): an interior vertex v of a
    triangle with an angle below ``angle`` (degrees, either mesh) is merged into a neighbour u
    when every remaining triangle stays positive in BOTH meshes, the link condition holds, and the
    minimum angle around v (over both meshes) increases.  Removes the clusters of near-coincident
    Steiner points the overlay creates where chords of the two triangulations are almost parallel.
    With ``min_area`` (relative to the squared bounding-box diagonal of both shapes) the
    criterion is the triangle area instead: triangles below it are bad, and a collapse must raise
    the smallest area around v.
    Returns (S, G, T) with the collapsed vertices removed (boundary vertices keep indices 0..n-1)."""
    lim = np.radians(angle)
    scale = max(float(np.max(np.ptp(S, axis=0))), 1e-300)
    scale_g = max(float(np.max(np.ptp(G, axis=0))), 1e-300)
    eps_s, eps_g = 1e-12 * scale * scale, 1e-12 * scale_g * scale_g
    T = T.copy()
    if min_area is not None:
        diag2 = float(np.sum(np.ptp(np.vstack([S, G]), axis=0) ** 2))

        def quality(R):   # per-triangle relative area (smaller of the two shapes)
            return np.minimum(signed_areas(S, R), signed_areas(G, R)) / diag2
        lim = min_area
        gain = 1e-18
    else:
        gain = 1e-9

        def quality(R):
            return np.minimum(_min_angles(S, R), _min_angles(G, R))
    for _ in range(max_passes):
        q = quality(T)
        bad = np.nonzero(q < lim)[0]
        if len(bad) == 0:
            break
        nv = len(S)
        alive_t = np.ones(len(T), dtype=bool)
        inc = [[] for _ in range(nv)]
        for t, (i, j, k) in enumerate(T.tolist()):
            inc[i].append(t)
            inc[j].append(t)
            inc[k].append(t)
        inc = [set(x) for x in inc]
        dead_v = np.zeros(nv, dtype=bool)
        cand_v = np.unique(T[bad].ravel())
        cand_v = cand_v[cand_v >= n_boundary]
        # worst first
        vq = np.full(nv, np.inf)
        np.minimum.at(vq, T[bad].ravel(), np.repeat(q[bad], 3))
        cand_v = cand_v[np.argsort(vq[cand_v])]
        done = 0
        for v in cand_v.tolist():
            if dead_v[v]:
                continue
            tv = [t for t in inc[v] if alive_t[t]]
            Tv = T[tv]
            old = quality(Tv).min()
            if old >= lim:
                continue
            nbrs = set(Tv.ravel().tolist()) - {v}
            best = None
            for u in nbrs:
                if dead_v[u]:
                    continue
                shared = [t for t in tv if u in T[t]]
                if len(shared) != 2:
                    continue
                opp = set(T[shared].ravel().tolist()) - {u, v}
                nu = set(T[[t for t in inc[u] if alive_t[t]]].ravel().tolist()) - {u}
                if (nu & nbrs) != opp:
                    continue
                rest = [t for t in tv if t not in shared]
                R = T[rest].copy()
                R[R == v] = u
                if (signed_areas(S, R).min() <= eps_s) or (signed_areas(G, R).min() <= eps_g):
                    continue
                new = quality(R).min()
                # the triangles of u outside v's star are unchanged
                if new > old + gain and (best is None or new > best[0]):
                    best = (new, u, shared, rest, R)
            if best is None:
                continue
            _, u, shared, rest, R = best
            for t in shared:
                alive_t[t] = False
                for w in T[t].tolist():
                    inc[w].discard(t)
            for t, row in zip(rest, R):
                T[t] = row
                inc[u].add(t)
            inc[v] = set()
            dead_v[v] = True
            done += 1
        if done == 0:
            break
        # compact
        keep_v = ~dead_v
        new_id = np.cumsum(keep_v) - 1
        T = new_id[T[alive_t]]
        S, G = S[keep_v], G[keep_v]
    return S, G, T


# --------------------------------------------------------------------------- main entry
def _prepare_matched(a, b, names):
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    for p, nm in ((a, names[0]), (b, names[1])):
        if p.ndim != 2 or p.shape[1] != 2:
            raise ValueError(f"{nm}: expected an (N, 2) array of points, got shape {p.shape}")
    if len(a) != len(b):
        raise ValueError(
            f"compatible_triangulation needs matched polygons with the same vertex count "
            f"({names[0]} has {len(a)}, {names[1]} has {len(b)}); run match_contours first or "
            f"use compatible_triangulation_from_contours")
    for p, nm in ((a, names[0]), (b, names[1])):
        if len(p) < 3:
            raise ValueError(f"{nm}: fewer than 3 distinct points (got {len(p)})")
        scale = float(np.max(np.ptp(p, axis=0)))
        seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        if np.any(seg <= 1e-12 * max(scale, 1e-300)):
            k = int(np.nonzero(seg <= 1e-12 * max(scale, 1e-300))[0][0])
            raise ValueError(f"{nm}: repeated consecutive point at index {k} (matched polygons "
                             f"must have distinct consecutive vertices)")
        if abs(signed_area(p)) <= 1e-12 * scale * scale:
            raise ValueError(f"{nm}: zero area (all points collinear?)")
    sa, sb = signed_area(a), signed_area(b)
    if (sa > 0) != (sb > 0):
        raise ValueError(f"{names[0]} and {names[1]} have opposite orientations under the given "
                         f"correspondence (one is a mirror image); reverse one and re-match")
    if sa < 0:
        a, b = a[::-1].copy(), b[::-1].copy()
        flipped = True
    else:
        flipped = False
    for p, nm in ((a, names[0]), (b, names[1])):
        hit = find_self_intersection(p)
        if hit is not None:
            raise ValueError(f"{nm}: self-intersecting outline: segment {hit[0]} and segment "
                             f"{hit[1]} cross")
    return a, b, flipped


def _initial_overlay(a, b, n, stats, *, method, share_diagonals, smooth, collapse, seed, t0):
    """Initial triangulations, overlay and first smoothing of :func:`compatible_triangulation`."""
    if share_diagonals:
        ta0 = constrained_delaunay(a) if method == "delaunay" else ear_clipping(a)
        tb0 = constrained_delaunay(b) if method == "delaunay" else ear_clipping(b)
        common = common_diagonals(a, b, ta0, tb0)
        ta = _triangulate_with_chords(a, common, method)
        tb = _triangulate_with_chords(b, common, method)
        stats["shared_diagonals"] = len(common)
    else:
        ta = constrained_delaunay(a) if method == "delaunay" else ear_clipping(a)
        tb = constrained_delaunay(b) if method == "delaunay" else ear_clipping(b)
    t1 = time.perf_counter()
    ov = overlay_triangulations(a, b, ta, tb)
    S, G, T = ov.points_a, ov.points_b, ov.triangles
    t2 = time.perf_counter()
    stats["time_triangulate"] = t1 - t0
    stats["time_overlay"] = t2 - t1
    stats["steiner_overlay"] = ov.n_steiner
    stats["triangles_overlay"] = len(T)
    stats["min_angle_initial"] = float(np.degrees(min(_min_angles(a, ta).min(), _min_angles(b, tb).min())))
    stats["min_angle_overlay"] = float(np.degrees(min(_min_angles(S, T).min(), _min_angles(G, T).min())))
    if smooth:
        S, G, T = smooth_compatible(S, G, T, n, seed=seed)
        if collapse:
            S, G, T = collapse_bad_vertices(S, G, T, n)
            S, G, T = smooth_compatible(S, G, T, n, seed=seed)
    stats["steiner_smoothed"] = len(S) - n
    stats["min_angle_smoothed"] = float(np.degrees(min(_min_angles(S, T).min(), _min_angles(G, T).min())))
    t3 = time.perf_counter()
    stats["time_smooth"] = t3 - t2
    return S, G, T, t3


_DENSE_N = 300      # boundary vertex count above which the interior is built from a coarse boundary
_DENSE_VERTS = 8    # vertex cap relative to the boundary count for dense outlines


def compatible_triangulation(a, b, *, max_edge=None, smooth=True, method="delaunay",
                             share_diagonals=True, min_angle=None, max_vertices=None,
                             collapse=False, quality_rounds=20, graded=True,
                             names=("source", "target"),
                             seed=0, coarsen=None):
    """Compatible triangulations of two MATCHED polygons (paper §3.1).

    Parameters
    ----------
    a, b : (n, 2) array_like
        Source and target outlines with the same vertex count, vertex i of ``a`` corresponding to
        vertex i of ``b`` (e.g. from :func:`core.contours.match_contours`).  Both clockwise or
        both counter-clockwise; if clockwise both are reversed (the result is always
        counter-clockwise and ``stats['reversed']`` is True).  Use
        :func:`compatible_triangulation_from_contours` for unmatched outlines.
    max_edge : float, optional
        Interior edges longer than ``max_edge`` (source units; the target bound is scaled by
        sqrt(area_target / area_source)) are split.  Default ``0.1 * sqrt(area_source)``;
        ``float('inf')`` or 0 disables splitting.  Boundary edges are never split (the
        boundary stays exactly the input polygon).
    graded : bool
        Default True: the bound is also graded from the boundary,
        ``min(max_edge, 2 * h_b + 0.5 * d)`` with h_b the local boundary edge length at the
        nearest boundary vertex and d the distance to it (in each shape), so fans onto short
        boundary edges get refined.  False: the uniform bound of Fig. 8.
    smooth : bool
        Compatible mesh smoothing (vertex moves + simultaneous flips) after the overlay and after
        every split batch.
    method : "delaunay" | "ear"
        Initial triangulation (Fig. 7).
    min_angle : float or None
        Quality target (degrees) of an extra splitting stage after the length splits: the
        longest edge of a triangle with a smaller angle in either shape is split (if interior),
        up to ``quality_rounds`` rounds, each followed by smoothing; the stage is kept only if it
        raises the overall minimum angle.  None: length criterion only.
    max_vertices : int, optional
        Cap on the vertex count during splitting (default max(30 n, 3000)).
    collapse : bool
        After smoothing, merge interior vertices of bad triangles into a neighbour when that is
        valid in both shapes and raises the minimum angle (:func:`collapse_bad_vertices`).
    share_diagonals : bool
        Default True: chords of either Delaunay triangulation that are diagonals of both
        polygons (and not at a sliver angle to the boundary) become common constraints of both
        initial triangulations, so the overlay does not cut them (far fewer Steiner points, see
        :func:`common_diagonals`).  False = the paper's plain scheme (independent constrained
        Delaunay triangulations).

    Returns
    -------
    CompatibleTriangulation
        ``stats`` holds ``time_triangulate``, ``time_overlay``, ``time_smooth``, ``time_split``,
        ``time_total`` (s), ``steiner_overlay``, ``triangles_overlay``, ``shared_diagonals``,
        ``min_angle_initial`` (the two initial triangulations), ``min_angle_overlay``,
        ``min_angle_smoothed`` (before splitting), ``min_angle_final`` (degrees) and
        ``min_area_relative`` (smallest triangle area / bounding-box diagonal^2 of both shapes;
        ARAPInterpolator rejects <= 1e-12).
    """
    t_start = time.perf_counter()
    a, b, rev = _prepare_matched(a, b, names)
    n = len(a)
    stats = {"reversed": rev, "n_boundary": n}
    t0 = time.perf_counter()
    if method not in ("delaunay", "ear"):
        raise ValueError(f"unknown method {method!r}")
    if max_edge is None:
        max_edge = 0.1 * np.sqrt(abs(signed_area(a)))
    if coarsen is None:
        coarsen = n > _DENSE_N
    dense = None
    if coarsen:
        dense = _dense_triangulation(
            a, b, max_edge=max_edge, smooth=smooth, seed=seed,
            kwargs=dict(method=method, share_diagonals=share_diagonals, min_angle=min_angle,
                        collapse=collapse, quality_rounds=quality_rounds, graded=graded))
    if dense is not None:
        S, G, T, info = dense
        cs = info["coarse_stats"]
        stats["coarse_boundary"] = info["coarse_boundary"]
        for key in ("shared_diagonals", "steiner_overlay", "triangles_overlay",
                    "min_angle_initial", "min_angle_overlay"):
            if key in cs:
                stats[key] = cs[key]
        t3 = time.perf_counter()
        stats["time_triangulate"] = cs["time_triangulate"]
        stats["time_overlay"] = cs["time_overlay"]
        stats["time_smooth"] = t3 - t0 - cs["time_triangulate"] - cs["time_overlay"]
        stats["steiner_smoothed"] = len(S) - n
        stats["min_angle_smoothed"] = float(np.degrees(min(_min_angles(S, T).min(),
                                                           _min_angles(G, T).min())))
    else:
        S, G, T, t3 = _initial_overlay(a, b, n, stats, method=method,
                                       share_diagonals=share_diagonals, smooth=smooth,
                                       collapse=collapse, seed=seed, t0=t0)
    if max_edge and np.isfinite(max_edge):
        ratio = np.sqrt(abs(signed_area(b)) / abs(signed_area(a)))
        if max_vertices is None:
            max_vertices = max(30 * n, 3000) if dense is None else _DENSE_VERTS * n
        S, G, T = split_long_edges(S, G, T, n, float(max_edge), float(max_edge) * ratio,
                                   smooth=smooth, max_vertices=max_vertices, seed=seed,
                                   graded=graded)
        if smooth:
            if collapse:
                S, G, T = collapse_bad_vertices(S, G, T, n)
            S, G, T = smooth_compatible(S, G, T, n, seed=seed + 1)
        stats["min_angle_length_split"] = float(np.degrees(min(_min_angles(S, T).min(),
                                                               _min_angles(G, T).min())))
        if smooth and min_angle:
            # quality phase: split the longest edge of triangles below min_angle; kept only if
            # it raises the overall minimum angle
            S2, G2, T2 = split_long_edges(S, G, T, n, float(max_edge), float(max_edge) * ratio,
                                          smooth=True, min_angle=min_angle,
                                          max_vertices=max_vertices, seed=seed + 2,
                                          max_rounds=quality_rounds)
            S2, G2, T2 = smooth_compatible(S2, G2, T2, n, seed=seed + 3)
            q_new = min(_min_angles(S2, T2).min(), _min_angles(G2, T2).min())
            if np.degrees(q_new) > stats["min_angle_length_split"]:
                S, G, T = S2, G2, T2
                stats["quality_split"] = True
            else:
                stats["quality_split"] = False
    diag2 = float(np.sum(np.ptp(np.vstack([S, G]), axis=0) ** 2))
    amin = min(signed_areas(S, T).min(), signed_areas(G, T).min()) / diag2
    if amin <= 1e-11:
        # near-degenerate overlay slivers that smoothing could not open: merge them away
        S, G, T = collapse_bad_vertices(S, G, T, n, max_passes=5, min_area=1e-10)
        amin = min(signed_areas(S, T).min(), signed_areas(G, T).min()) / diag2
    stats["min_area_relative"] = float(amin)
    if amin <= 1e-12:
        warnings.warn(f"compatible_triangulation: smallest triangle area is {amin:.2e} of the "
                      f"squared diagonal (ARAPInterpolator rejects <= 1e-12); resample the "
                      f"outlines to fewer vertices (match_contours(count=...))", RuntimeWarning)
    t4 = time.perf_counter()
    stats["time_split"] = t4 - t3
    stats["max_edge"] = float(max_edge) if max_edge else float("inf")
    stats["min_angle_final"] = float(np.degrees(min(_min_angles(S, T).min(), _min_angles(G, T).min())))
    stats["time_total"] = t4 - t_start
    return CompatibleTriangulation(source_points=S, target_points=G, triangles=T,
                                   boundary=np.arange(n), n_steiner=len(S) - n, stats=stats)


def compatible_triangulation_from_contours(a, b, *, anchors=None, count=None, **kwargs):
    """Convenience: :func:`core.contours.match_contours` (any vertex counts, orientations and
    starts) followed by :func:`compatible_triangulation`.  ``stats['time_match']`` is added."""
    t0 = time.perf_counter()
    names = kwargs.get("names", ("source", "target"))
    a2, b2 = match_contours(a, b, anchors=anchors, count=count, names=names)
    t1 = time.perf_counter()
    ct = compatible_triangulation(a2, b2, **kwargs)
    ct.stats["time_match"] = t1 - t0
    ct.stats["time_total"] += t1 - t0
    return ct


# --------------------------------------------------------------------------- dense outlines
def _coarse_indices(a, b, target=100, max_dev=0.05, max_span=64):
    """Subsequence K of the boundary indices (K[0] = 0) for the interior of a densely sampled
    outline: greedily, each coarse edge K[j] -> K[j+1] is the longest (up to ``max_span``
    vertices) that is at most perimeter/target long in both shapes and whose fine chain stays
    within a band of ``max_dev`` times its length around the chord (in both shapes), so that the
    chain can be fanned (or ear clipped) from the interior apex of the coarse boundary triangle.
    Chains need not be monotone along the chord (pixel staircases)."""
    n = len(a)
    lims = []
    for p in (a, b):
        seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        lims.append(seg.sum() / target)
    K = [0]
    i = 0
    while i < n:
        best = i + 1
        for j in range(i + 2, min(i + max_span, n) + 1):
            ok = True
            too_long = False
            idx = np.arange(i, j + 1) % n
            for p, L in zip((a, b), lims):
                c = p[idx]
                d = c[-1] - c[0]
                ln = float(np.hypot(d[0], d[1]))
                if ln > L:
                    too_long = True
                    break
                if ln <= 0.0:
                    ok = False
                    break
                u = d / ln
                rel = c - c[0]
                s = rel @ u
                h = rel[:, 0] * u[1] - rel[:, 1] * u[0]
                if np.abs(h).max() > max_dev * ln or s.min() < -max_dev * ln or \
                        s.max() > (1 + max_dev) * ln:
                    ok = False
                    break
            if too_long:
                break
            if ok:
                best = j
        if best >= n:
            break
        K.append(best)
        i = best
    return np.asarray(K, dtype=np.int64)


def _compatible_ears(S, G, poly, eps):
    """Triangulation of the small polygon ``poly`` (vertex ids, counter-clockwise in both shapes)
    without Steiner points, valid in both shapes: greedy ear clipping, best minimum angle (over
    both shapes) first.  None if it gets stuck."""
    idx = list(int(v) for v in poly)
    tris = []
    while len(idx) > 3:
        r = len(idx)
        ring = np.asarray(idx)
        p, q = np.roll(ring, 1), np.roll(ring, -1)
        ok = np.ones(r, dtype=bool)
        qual = np.full(r, np.inf)
        for P in (S, G):
            A, B, C = P[p], P[ring], P[q]
            ar = 0.5 * ((B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (B[:, 1] - A[:, 1]) * (C[:, 0] - A[:, 0]))
            ok &= ar > eps
            # no other polygon vertex inside or on the ear
            X = P[ring]
            def side(U, V):
                return ((V[:, None, 0] - U[:, None, 0]) * (X[None, :, 1] - U[:, None, 1])
                        - (V[:, None, 1] - U[:, None, 1]) * (X[None, :, 0] - U[:, None, 0]))
            inside = (side(A, B) >= -eps) & (side(B, C) >= -eps) & (side(C, A) >= -eps)
            own = (ring[None, :] == p[:, None]) | (ring[None, :] == ring[:, None]) | (ring[None, :] == q[:, None])
            ok &= ~(inside & ~own).any(axis=1)
            qual = np.minimum(qual, _min_angles(P, np.column_stack([p, ring, q])))
            if r == 4:   # the last triangle (the other three vertices) must be positive too
                R = np.column_stack([q, np.roll(ring, -2), p])
                ok &= signed_areas(P, R) > eps
        if not ok.any():
            return None
        k = int(np.argmax(np.where(ok, qual, -1.0)))
        tris.append((int(p[k]), int(ring[k]), int(q[k])))
        del idx[k]
    F = np.asarray(tris + [tuple(idx)], dtype=np.int64)
    if min(signed_areas(S, F).min(), signed_areas(G, F).min()) <= eps:
        return None
    return F


def _refine_coarse(a, b, K, cS, cG, cT):
    """Insert the fine boundary chains into a compatible triangulation of the coarse polygons
    a[K], b[K]: the boundary triangle of every coarse edge becomes a fan from its apex onto the
    chain.  Returns (S, G, T, bad) with bad the coarse edges whose fan is not positive in both
    shapes (then S, G, T are None)."""
    n, m = len(a), len(K)
    k = len(cS) - m
    remap = np.concatenate([K, n + np.arange(k)])
    S = np.vstack([a, cS[m:]])
    G = np.vstack([b, cG[m:]])
    T = remap[cT]
    # boundary triangle of each coarse edge: directed edge K[j] -> K[j+1]
    nxt = np.roll(K, -1)
    pos = {int(v): j for j, v in enumerate(K)}
    owner = np.full(m, -1)
    apex = np.full(m, -1)
    for r in range(3):
        u, v, w = T[:, r], T[:, (r + 1) % 3], T[:, (r + 2) % 3]
        ju = np.array([pos.get(int(x), -1) for x in u])
        hit = (ju >= 0) & (v == nxt[np.maximum(ju, 0)]) & (u < n) & (v < n)
        owner[ju[hit]] = np.nonzero(hit)[0]
        apex[ju[hit]] = w[hit]
    if np.any(owner < 0):
        return None, None, None, np.nonzero(owner < 0)[0]
    diag2 = float(np.sum(np.ptp(np.vstack([S, G]), axis=0) ** 2))
    keep = np.ones(len(T), dtype=bool)
    new = []
    bad = []
    for j in range(m):
        i0, i1 = int(K[j]), int(nxt[j]) if j + 1 < m else n
        if i1 - i0 == 1:
            continue
        chain = np.arange(i0, i1 + 1) % n
        F = np.column_stack([chain[:-1], chain[1:], np.full(len(chain) - 1, apex[j])])
        if min(signed_areas(S, F).min(), signed_areas(G, F).min()) <= 1e-10 * diag2:
            # not star-shaped from the apex (e.g. a pixel staircase): clip compatible ears of
            # the polygon chain + apex instead
            F = _compatible_ears(S, G, np.append(chain, apex[j]), 1e-10 * diag2)
            if F is None:
                bad.append(j)
                continue
        keep[owner[j]] = False
        new.append(F)
    if bad:
        return None, None, None, np.asarray(bad)
    T = np.vstack([T[keep]] + new)
    # all triangles positive is not enough when a chain reaches past its apex: the mesh would
    # wrap twice somewhere; the angle sum at every vertex must be 2 pi (interior) or the polygon
    # angle (boundary) in both shapes
    wrong = np.zeros(len(S), dtype=bool)
    for P in (S, G):
        ang = np.zeros(len(S))
        np.add.at(ang, T.ravel(), triangle_angles(P, T).ravel())
        want = np.full(len(S), 2 * np.pi)
        u = P[(np.arange(n) - 1) % n] - P[:n]
        w = P[(np.arange(n) + 1) % n] - P[:n]
        want[:n] = np.mod(np.arctan2(w[:, 0] * u[:, 1] - w[:, 1] * u[:, 0], (u * w).sum(1)),
                          2 * np.pi)
        wrong |= np.abs(ang - want) > 1e-6
    if wrong.any():
        # coarse edges whose new triangles touch a wrongly wound vertex
        tri_edge = np.concatenate([np.full(len(F), j) for j, F in zip(
            [j for j in range(m) if (int(nxt[j]) if j + 1 < m else n) - int(K[j]) > 1], new)])
        hit = wrong[np.vstack(new)].any(axis=1)
        bad = np.unique(tri_edge[hit])
        if len(bad) == 0:
            bad = np.arange(m)
        return None, None, None, bad
    return S, G, T, np.zeros(0, dtype=np.int64)


def _dense_triangulation(a, b, *, max_edge, smooth, seed, kwargs, target=100):
    """Compatible triangulation of densely sampled matched outlines: the interior is built from a
    coarse subsequence of the boundary (far fewer overlay crossings), the fine boundary chains are
    fanned in, then edges are split against a graded size field (bounded below) with compatible
    smoothing.  Returns (S, G, T, info) or None when the coarse route fails."""
    n = len(a)
    K = _coarse_indices(a, b, target=target)
    for _attempt in range(6):
        for _ in range(200):
            # the coarse polygons must be simple: subdivide crossing coarse edges
            hit = find_self_intersection(a[K])
            if hit is None:
                hit = find_self_intersection(b[K])
            if hit is None:
                break
            nxt = np.append(K[1:], n)
            add = [(K[j] + nxt[j]) // 2 for j in hit if nxt[j] - K[j] > 1]
            if not add:
                return None
            K = np.unique(np.concatenate([K, add])).astype(np.int64)
        else:
            return None
        if len(K) < 4 or len(K) > n // 2:
            return None
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                cc = compatible_triangulation(a[K], b[K], max_edge=max_edge, smooth=smooth,
                                              seed=seed, coarsen=False, **kwargs)
        except ValueError:
            return None
        S, G, T, bad = _refine_coarse(a, b, K, cc.source_points, cc.target_points, cc.triangles)
        if S is not None:
            return S, G, T, {"coarse_boundary": len(K), "coarse_stats": cc.stats}
        # subdivide the failing coarse edges at their chain midpoints and retry
        nxt = np.append(K[1:], n)
        add = [(K[j] + nxt[j]) // 2 for j in bad if nxt[j] - K[j] > 1]
        if not add:
            return None
        K = np.unique(np.concatenate([K, add])).astype(np.int64)
    return None
