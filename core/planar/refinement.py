"""Refinement of a compatible triangulation: edge splits and compatible edge collapses.

Paper §3.1 (Fig. 8, third row): "split long edges to avoid long skinny triangles ... After each
edge split, the triangulations are smoothed".  Splits are done in batches of independent edges,
against a bound graded from the boundary spacing by default; collapses merge the clusters of
near-coincident Steiner points the overlay leaves where chords are almost parallel.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .compatible_mesh import independent_edges, interior_edges, min_angles, near_vertices
from .smoothing import flip_pass, smooth_vertices
from .triangulate import signed_areas

__all__ = ["EdgeSizing", "collapse_bad_vertices", "split_edges", "split_long_edges"]


class EdgeSizing:
    """Graded edge-length bound of one shape: near the boundary the local boundary spacing h_b
    (mean length of the two boundary edges at the nearest boundary vertex) times ``gamma``,
    growing by ``alpha`` per unit distance from the boundary, capped by ``max_edge``."""

    def __init__(self, X, n_boundary, max_edge, gamma=2.0, alpha=0.5):
        B = X[:n_boundary]
        el = np.linalg.norm(np.roll(B, -1, axis=0) - B, axis=1)
        self.hb = 0.5 * (el + np.roll(el, 1))
        self.tree = cKDTree(B)
        self.max_edge, self.gamma, self.alpha = max_edge, gamma, alpha

    def __call__(self, X):
        d, k = self.tree.query(X)
        return np.minimum(self.max_edge, self.gamma * self.hb[k] + self.alpha * d)


def split_long_edges(P, Q, T, n_boundary, max_edge_p, max_edge_q, *, smooth=True,
                     min_angle=None, max_rounds=80, max_vertices=None, seed=0, graded=False,
                     patience=4, report=None, compiled=False):
    """Split interior edges at their midpoints in both meshes at once (paper §3.1, Fig. 8 third
    row): every edge longer than the bound (``max_edge_p`` in the source, ``max_edge_q`` in the
    target) and, if ``min_angle`` (degrees) is given, the longest interior edge of every triangle
    whose minimum angle is below it in either mesh.  Each round splits an independent batch (no
    triangle touched twice, longest first) and then smooths the meshes around the new vertices
    and flips compatibly - "after each edge split, the triangulations are smoothed".

    Stops when nothing is left to split, at ``max_vertices``, or when ``patience`` rounds in a row
    made no progress: neither fewer edges to split nor a lower worst length ratio (the bound
    cannot be met there, e.g. at a sharp boundary corner, and further splits only collapse
    angles).  ``report`` (a dict, optional) receives ``rounds`` and ``stop`` (``"done"``,
    ``"no progress"``, ``"max_vertices"`` or ``"max_rounds"``).  ``compiled``: the compiled
    smoothing kernel (:func:`.smoothing.smooth_vertices`)."""
    rng = np.random.default_rng(seed)
    stop = "max_rounds"
    rounds = 0
    best = (np.inf, np.inf)
    stale = 0
    lim = None if min_angle is None else np.radians(min_angle)
    if graded:
        size_p = EdgeSizing(P, n_boundary, max_edge_p)
        size_q = EdgeSizing(Q, n_boundary, max_edge_q)
    while rounds < max_rounds:
        rounds += 1
        t0, t1, a, b, c, d = interior_edges(T)
        if len(t0) == 0:
            stop = "done"
            break
        if graded:
            ls = np.linalg.norm(P[a] - P[b], axis=1) / size_p(0.5 * (P[a] + P[b]))
            lg = np.linalg.norm(Q[a] - Q[b], axis=1) / size_q(0.5 * (Q[a] + Q[b]))
        else:
            ls = np.linalg.norm(P[a] - P[b], axis=1) / max_edge_p
            lg = np.linalg.norm(Q[a] - Q[b], axis=1) / max_edge_q
        r = np.maximum(ls, lg)
        want = r > 1.0
        if lim is not None:
            qa = np.minimum(min_angles(P, T), min_angles(Q, T))
            bad = np.nonzero(qa < lim)[0]
            if len(bad):
                eid = _edge_ids(T, t0, t1, a, b)
                # longest edge of each bad triangle (lengths relative to the bounds); skip the
                # triangle if that is a boundary edge (splitting another edge does not help)
                Tb = T[bad]
                Pn = np.roll(Tb, -1, axis=1)
                le = np.maximum(np.linalg.norm(P[Tb] - P[Pn], axis=2) / max_edge_p,
                                np.linalg.norm(Q[Tb] - Q[Pn], axis=2) / max_edge_q)
                kk = np.argmax(le, axis=1)
                pick = eid[bad, kk]
                want[pick[pick >= 0]] = True
        cand = np.nonzero(want)[0]
        if len(cand) == 0:
            stop = "done"
            break
        worst = float(r[cand].max())
        if len(cand) < best[0] or worst < 0.99 * best[1]:
            best = (min(best[0], len(cand)), min(best[1], worst))
            stale = 0
        else:
            stale += 1
            if stale >= patience:
                stop = "no progress"
                break
        if max_vertices is not None and len(P) >= max_vertices:
            stop = "max_vertices"
            break
        sel = cand[independent_edges(t0[cand], t1[cand], r[cand], len(T))]
        if max_vertices is not None:
            sel = sel[np.argsort(-r[sel])][:max(1, max_vertices - len(P))]
        P, Q, T, mid = split_edges(P, Q, T, (t0[sel], t1[sel], a[sel], b[sel], c[sel], d[sel]))
        if smooth:
            mov = near_vertices(T, mid, len(P))
            mov[:n_boundary] = False
            P = smooth_vertices(P, T, mov, rng, sweeps=4, other=Q, compiled=compiled)
            Q = smooth_vertices(Q, T, mov, rng, sweeps=4, other=P, compiled=compiled)
            T, _ = flip_pass(P, Q, T, max_rounds=10, around=mov[T].any(axis=1), compiled=compiled)
    if report is not None:
        report.update(rounds=rounds, stop=stop)
    return P, Q, T


def split_edges(P, Q, T, edges):
    """Split independent interior edges at their midpoints in both meshes at once.  ``edges`` =
    (t0, t1, a, b, c, d) as from :func:`.compatible_mesh.interior_edges` (no triangle twice):
    t0 = (a, b, c) -> (a, m, c), (m, b, c); t1 = (b, a, d) -> (b, m, d), (m, a, d).  The midpoint
    lies on the edge in both shapes, so every new triangle is positive wherever the old ones were.
    Returns (P, Q, T, ids of the midpoints)."""
    t0, t1, A, B, C, D = edges
    mid = len(P) + np.arange(len(t0))
    P = np.vstack([P, 0.5 * (P[A] + P[B])])
    Q = np.vstack([Q, 0.5 * (Q[A] + Q[B])])
    T = T.copy()
    T[t0] = np.stack([A, mid, C], 1)
    T[t1] = np.stack([B, mid, D], 1)
    T = np.vstack([T, np.stack([mid, B, C], 1), np.stack([mid, A, D], 1)])
    return P, Q, T, mid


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


def collapse_bad_vertices(P, Q, T, n_boundary, *, angle=15.0, max_passes=3, min_area=None):
    """Compatible edge collapses (an addition to the paper's smoothing): an interior vertex v of a
    triangle with an angle below ``angle`` (degrees, either mesh) is merged into a neighbour u
    when every remaining triangle stays positive in BOTH meshes, the link condition holds, and the
    minimum angle around v (over both meshes) increases.  Removes the clusters of near-coincident
    Steiner points the overlay creates where chords of the two triangulations are almost parallel.
    With ``min_area`` (relative to the squared bounding-box diagonal of both shapes) the
    criterion is the triangle area instead: triangles below it are bad, and a collapse must raise
    the smallest area around v.
    Returns (P, Q, T) with the collapsed vertices removed (boundary vertices keep indices 0..n-1)."""
    lim = np.radians(angle)
    scale = max(float(np.max(np.ptp(P, axis=0))), 1e-300)
    scale_q = max(float(np.max(np.ptp(Q, axis=0))), 1e-300)
    eps_p, eps_q = 1e-12 * scale * scale, 1e-12 * scale_q * scale_q
    T = T.copy()
    if min_area is not None:
        diag2 = float(np.sum(np.ptp(np.vstack([P, Q]), axis=0) ** 2))

        def quality(R):   # per-triangle relative area (smaller of the two shapes)
            return np.minimum(signed_areas(P, R), signed_areas(Q, R)) / diag2
        lim = min_area
        gain = 1e-18
    else:
        gain = 1e-9

        def quality(R):
            return np.minimum(min_angles(P, R), min_angles(Q, R))
    for _ in range(max_passes):
        q = quality(T)
        bad = np.nonzero(q < lim)[0]
        if len(bad) == 0:
            break
        nv = len(P)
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
                if (signed_areas(P, R).min() <= eps_p) or (signed_areas(Q, R).min() <= eps_q):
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
        P, Q = P[keep_v], Q[keep_v]
    return P, Q, T
