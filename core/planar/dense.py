"""Compatible triangulations of densely sampled outlines (hundreds to thousands of boundary
vertices): the interior is built from a coarse subsequence of the boundary, then the fine
boundary chains are fanned (or ear clipped) into the boundary triangle of their coarse edge.
The overlay of §3.1 on the coarse polygons has far fewer crossings than on the full ones."""
from __future__ import annotations

import numpy as np

from .compatible_mesh import min_angles
from .contours import find_self_intersection
from .triangulate import signed_areas, triangle_angles

__all__ = ["coarse_indices", "dense_triangulation", "refine_coarse", "resample_matched"]


def coarse_indices(a, b, target=100, max_dev=0.05, abs_dev=1.0, max_span=64):
    """Subsequence K of the boundary indices (K[0] = 0) for the interior of a densely sampled
    outline: greedily, each coarse edge K[j] -> K[j+1] is the longest (up to ``max_span``
    vertices) that is at most perimeter/target long in both shapes and whose fine chain stays
    within a band around the chord (in both shapes), so that the chain can be fanned (or ear
    clipped) from the interior apex of the coarse boundary triangle.  The band's half-width is
    ``max_dev`` times the chord length or ``abs_dev`` times the median fine edge length,
    whichever is larger: pixel staircases deviate by about one pixel whatever the chord length.
    Chains need not be monotone along the chord."""
    n = len(a)
    lims, tols = [], []
    for p in (a, b):
        seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        lims.append(seg.sum() / target)
        tols.append(abs_dev * float(np.median(seg)))
    K = [0]
    i = 0
    while i < n:
        best = i + 1
        for j in range(i + 2, min(i + max_span, n) + 1):
            ok = True
            too_long = False
            idx = np.arange(i, j + 1) % n
            for p, L, tol in zip((a, b), lims, tols):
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
                dev = max(max_dev * ln, tol)
                if np.abs(h).max() > dev or s.min() < -dev or s.max() > ln + dev:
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


def _compatible_ears(P, Q, poly, eps):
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
        for X in (P, Q):
            A, B, C = X[p], X[ring], X[q]
            ar = 0.5 * ((B[:, 0] - A[:, 0]) * (C[:, 1] - A[:, 1]) - (B[:, 1] - A[:, 1]) * (C[:, 0] - A[:, 0]))
            ok &= ar > eps
            # no other polygon vertex inside or on the ear
            W = X[ring]
            def side(U, V):
                return ((V[:, None, 0] - U[:, None, 0]) * (W[None, :, 1] - U[:, None, 1])
                        - (V[:, None, 1] - U[:, None, 1]) * (W[None, :, 0] - U[:, None, 0]))
            inside = (side(A, B) >= -eps) & (side(B, C) >= -eps) & (side(C, A) >= -eps)
            own = (ring[None, :] == p[:, None]) | (ring[None, :] == ring[:, None]) | (ring[None, :] == q[:, None])
            ok &= ~(inside & ~own).any(axis=1)
            qual = np.minimum(qual, min_angles(X, np.column_stack([p, ring, q])))
            if r == 4:   # the last triangle (the other three vertices) must be positive too
                R = np.column_stack([q, np.roll(ring, -2), p])
                ok &= signed_areas(X, R) > eps
        if not ok.any():
            return None
        k = int(np.argmax(np.where(ok, qual, -1.0)))
        tris.append((int(p[k]), int(ring[k]), int(q[k])))
        del idx[k]
    F = np.asarray(tris + [tuple(idx)], dtype=np.int64)
    if min(signed_areas(P, F).min(), signed_areas(Q, F).min()) <= eps:
        return None
    return F


def refine_coarse(a, b, K, cP, cQ, cT):
    """Insert the fine boundary chains into a compatible triangulation of the coarse polygons
    a[K], b[K]: the boundary triangle of every coarse edge becomes a fan from its apex onto the
    chain.  Returns (P, Q, T, bad) with bad the coarse edges whose fan is not positive in both
    shapes (then P, Q, T are None)."""
    n, m = len(a), len(K)
    k = len(cP) - m
    remap = np.concatenate([K, n + np.arange(k)])
    P = np.vstack([a, cP[m:]])
    Q = np.vstack([b, cQ[m:]])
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
    diag2 = float(np.sum(np.ptp(np.vstack([P, Q]), axis=0) ** 2))
    keep = np.ones(len(T), dtype=bool)
    new = []
    bad = []
    for j in range(m):
        i0, i1 = int(K[j]), int(nxt[j]) if j + 1 < m else n
        if i1 - i0 == 1:
            continue
        chain = np.arange(i0, i1 + 1) % n
        F = np.column_stack([chain[:-1], chain[1:], np.full(len(chain) - 1, apex[j])])
        if min(signed_areas(P, F).min(), signed_areas(Q, F).min()) <= 1e-10 * diag2:
            # not star-shaped from the apex (e.g. a pixel staircase): clip compatible ears of
            # the polygon chain + apex instead
            F = _compatible_ears(P, Q, np.append(chain, apex[j]), 1e-10 * diag2)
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
    wrong = np.zeros(len(P), dtype=bool)
    for X in (P, Q):
        ang = np.zeros(len(P))
        np.add.at(ang, T.ravel(), triangle_angles(X, T).ravel())
        want = np.full(len(P), 2 * np.pi)
        u = X[(np.arange(n) - 1) % n] - X[:n]
        w = X[(np.arange(n) + 1) % n] - X[:n]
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
    return P, Q, T, np.zeros(0, dtype=np.int64)


def _simple_coarse(a, b, K):
    """Subdivide coarse edges until both coarse polygons a[K], b[K] are simple (None if a
    crossing edge cannot be subdivided)."""
    n = len(a)
    for _ in range(200):
        hit = find_self_intersection(a[K])
        if hit is None:
            hit = find_self_intersection(b[K])
        if hit is None:
            return K
        K = _subdivide(K, hit, n)
        if K is None:
            return None
    return None


def _subdivide(K, edges, n):
    """K with the chains of the coarse edges ``edges`` cut at their middle fine vertex (None if
    none of them has an interior vertex)."""
    nxt = np.append(K[1:], n)
    add = [(K[j] + nxt[j]) // 2 for j in edges if nxt[j] - K[j] > 1]
    if not add:
        return None
    return np.unique(np.concatenate([K, add])).astype(np.int64)


def dense_triangulation(a, b, build, *, target=100, attempts=2, retry_share=0.02):
    """Compatible triangulation of densely sampled matched outlines: the interior is built from a
    coarse subsequence of the boundary (far fewer overlay crossings) by ``build(a_coarse,
    b_coarse)`` (a :class:`CompatibleTriangulation`), the fine boundary chains are fanned in.

    Every fan (or its compatible ear clipping) is checked, in both shapes, before anything else
    is done with the mesh; coarse edges whose chain cannot be fanned in are subdivided and the
    coarse mesh rebuilt, at most ``attempts`` times, and only while at most ``retry_share`` of the
    coarse edges fail.  Returns (P, Q, T, info) or None when the
    coarse route fails (typically pixel staircases whose chains no apex sees)."""
    n = len(a)
    K = coarse_indices(a, b, target=target)
    for _attempt in range(attempts):
        K = _simple_coarse(a, b, K)
        if K is None or len(K) < 4 or len(K) > n // 2:
            return None
        try:
            cc = build(a[K], b[K])
        except ValueError:
            return None
        P, Q, T, bad = refine_coarse(a, b, K, cc.source_points, cc.target_points, cc.triangles)
        if P is not None:
            return P, Q, T, {"coarse_boundary": len(K), "coarse_stats": cc.stats}
        if len(bad) > max(2, retry_share * len(K)):
            return None        # many chains no apex sees: a staircase, rebuilding will not help
        K = _subdivide(K, bad, n)
        if K is None:
            return None
    return None


def resample_matched(a, b, count):
    """``count`` matched pairs uniformly spaced along two matched outlines: at the same values of
    the mean of the two normalised arc lengths (the common parameter of the correspondence),
    each point on its own outline.  Doubles ``count`` (up to the input count) until both
    resampled outlines are simple; None if they never are."""
    n = len(a)
    arcs = []
    for p in (a, b):
        seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        arcs.append((np.concatenate([[0.0], np.cumsum(seg)]), float(seg.sum())))
    t = 0.5 * (arcs[0][0] / arcs[0][1] + arcs[1][0] / arcs[1][1])     # (n + 1,), 0 .. 1
    while count < n:
        tk = np.arange(count) / count
        out = []
        for p, (s, L) in zip((a, b), arcs):
            u = np.interp(tk, t, s)
            pc = np.vstack([p, p[:1]])
            out.append(np.column_stack([np.interp(u, s, pc[:, 0]), np.interp(u, s, pc[:, 1])]))
        if find_self_intersection(out[0]) is None and find_self_intersection(out[1]) is None:
            return out[0], out[1]
        count *= 2
    return None
