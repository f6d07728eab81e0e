"""Compatible mesh smoothing (paper §3.1): "1. Moving interior vertices ... 2. Flipping interior
edges simultaneously in both triangulations ... Given that an edge flip is legal in both
triangulations, it is performed if the operation increases the overall minimum angle.  The above
two operations are applied in turn until no valid flips are necessary."

Every accepted move or flip keeps every triangle positive in both shapes and raises the local
minimum angle; boundary vertices never move.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix

from ..engine import jit
from .compatible_mesh import independent_edges, interior_edges, min_angles, near_vertices
from .triangulate import signed_areas

__all__ = ["flip_pass", "smooth_compatible", "smooth_vertices"]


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


def _ring_table(T, nv=None):
    """Triangle corners sorted by vertex: (a, b, start, deg) for :func:`_rings` (``nv`` vertices,
    default all referenced by T)."""
    vv = T.ravel()
    aa = np.roll(T, -1, axis=1).ravel()
    bb = np.roll(T, -2, axis=1).ravel()
    order = np.argsort(vv, kind="stable")
    vs, as_, bs = vv[order], aa[order], bb[order]
    nv = int(T.max()) + 1 if nv is None else nv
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
    vx, vy = pos[..., None, 0], pos[..., None, 1]
    ax, ay, bx, by = A[..., 0], A[..., 1], B[..., 0], B[..., 1]
    e1x, e1y, e2x, e2y = ax - vx, ay - vy, bx - vx, by - vy
    area2 = e1x * e2y - e1y * e2x
    l1 = e1x * e1x + e1y * e1y
    l2 = e2x * e2x + e2y * e2y
    l3 = (bx - ax) ** 2 + (by - ay) ** 2
    # cosines at v, A, B (law of cosines)
    c_v = (l1 + l2 - l3) / np.sqrt(l1 * l2 + 1e-300)
    c_a = (l1 + l3 - l2) / np.sqrt(l1 * l3 + 1e-300)
    c_b = (l2 + l3 - l1) / np.sqrt(l2 * l3 + 1e-300)
    cmax = 0.5 * np.maximum(np.maximum(c_v, c_a), c_b)
    cmax = np.where(valid, cmax, -np.inf).max(axis=-1)
    bad = ((area2 <= lim) & valid).any(axis=-1)
    return np.where(bad, -np.inf, -cmax)


def _smooth_compiled(X, T, movable, rng, sweeps, tol, other, active, return_active):
    """:func:`smooth_vertices` by the compiled kernel (:mod:`.smoothing_kernel`): one vertex at a
    time in a random order, same candidates and acceptance."""
    k = jit.kernels("planar.smoothing_kernel")
    X_in = X
    X = np.ascontiguousarray(X, dtype=float).copy()
    nv = len(X)
    as_, bs, start, deg = _ring_table(T, nv)
    order = rng.permutation(np.nonzero(movable)[0]).astype(np.int64)
    scale = float(np.max(np.ptp(X, axis=0)))
    act = np.ones(nv, dtype=bool) if active is None else active.copy()
    has_other = other is not None
    oth = np.ascontiguousarray(other, dtype=float) if has_other else X
    left = k.smooth_sweeps(X, oth, has_other, as_.astype(np.int64), bs.astype(np.int64),
                           start.astype(np.int64), deg.astype(np.int64), order, act, sweeps, tol,
                           1e-10 * scale * scale)
    if return_active:
        return X, left | np.any(X != X_in, axis=1)
    return X


def smooth_vertices(X, T, movable, rng, sweeps=6, tol=1e-4, other=None, laplace=False,
                     active=None, return_active=False, compiled=False):
    """Move interior vertices of ONE mesh to raise the minimum angle of their incident triangles
    (never creating a non-positive triangle; paper §3.1 "moving interior vertices", after Freitag
    et al.).  Candidates per vertex: ring centroid, mean of the equilateral apexes over the ring
    edges, and a numerical ascent step on the local minimum angle, each at several step lengths;
    the best is accepted if it raises the local minimum angle.  Vertices are processed in
    independent sets (no two share a triangle), all candidates of a set evaluated at once.
    Only vertices whose ring (or, with ``other``, whose ring in the other shape) changed since
    their last evaluation are re-evaluated: ``active`` (bool mask) seeds that set (default all);
    ``return_active`` also returns the vertices still to be re-evaluated plus those moved.
    ``compiled``: the compiled kernel (one vertex at a time, see :mod:`.smoothing_kernel`)."""
    if compiled and not laplace:
        return _smooth_compiled(X, T, movable, rng, sweeps, tol, other, active, return_active)
    X_in = X
    X = X.copy()
    classes = _colour_classes(len(X), T, movable, rng)
    # bucket every large independent set by vertex degree so the padded ring arrays stay small
    # (small sets: one call each, the per-call overhead dominates)
    deg = np.bincount(T.ravel(), minlength=len(X))
    buckets = []
    for c in classes:
        if len(c) == 0:
            continue
        dc = deg[c]
        for lo, hi in (((0, 7), (7, 1 << 30)) if len(c) > 256 else ((0, 1 << 30),)):
            sub = c[(dc > lo) & (dc <= hi)]
            if len(sub):
                buckets.append(sub)
    classes = buckets
    table = _ring_table(T)
    rings = [_rings(T, c, table) for c in classes]
    steps = np.array([1.0, 0.5, 0.2, 0.05])[:, None, None]
    scale = float(np.max(np.ptp(X, axis=0)))
    lim = 1e-10 * scale * scale
    # active: vertices whose ring changed since their last evaluation (exact: an unchanged ring
    # gives the same candidates and the same rejection); updated as soon as a set moves
    eu = np.concatenate([T[:, 0], T[:, 1], T[:, 2]])
    ev = np.concatenate([T[:, 1], T[:, 2], T[:, 0]])
    adj = coo_matrix((np.ones(len(eu)), (eu, ev)), shape=(len(X), len(X))).tocsr()
    adj = adj + adj.T
    nxt_active = np.ones(len(X), dtype=bool) if active is None else active.copy()

    def touch(vs):
        x = np.zeros(len(X))
        x[vs] = 1.0
        hit = (adj @ x) > 0
        hit[vs] = True
        active[hit] = True
        nxt_active[hit] = True

    for _ in range(sweeps):
        moved = 0.0
        active = nxt_active
        nxt_active = np.zeros(len(X), dtype=bool)
        for cls, (RA, RB, valid) in zip(classes, rings):
            # only vertices whose ring changed since their last evaluation
            sel = active[cls]
            if not sel.any():
                continue
            if not sel.all():
                cls, RA, RB, valid = cls[sel], RA[sel], RB[sel], valid[sel]
            A, B = X[RA], X[RB]                                   # (c, D, 2)
            v = X[cls]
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
                    X[cls[acc]] = newp
                    touch(cls[acc])
                continue
            e = B - A
            apex = 0.5 * (A + B) + (np.sqrt(3) / 2) * np.stack([-e[..., 1], e[..., 0]], -1)
            ideal = (apex * w).sum(1) / cnt
            elen = np.sqrt(((e ** 2).sum(-1) * valid).sum(1) / cnt[:, 0])
            h = 1e-4 * elen[:, None]
            # the current positions and the two difference steps in one evaluation
            q3 = _ring_quality(np.stack([v, v + h * [1.0, 0.0], v + h * [0.0, 1.0]]), A, B, valid, lim)
            q0, qd = q3[0], q3[1:]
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
                X[cls[acc]] = cand[k[acc], np.nonzero(acc)[0]]
                moved = max(moved, float((qb[acc] - q0[acc]).max()))
                touch(cls[acc])
        if moved < tol:
            break
    if return_active:
        return X, nxt_active | np.any(X != X_in, axis=1)
    return X


def flip_pass(P, Q, T, max_rounds=50, tol=1e-6, around=None, compiled=False):
    """Flip interior edges simultaneously in both meshes when legal in both and raising the
    minimum angle of the two triangles (over both meshes).  After the first round only the edges
    of triangles that changed, or that were held back by a neighbouring flip, are re-judged (the
    test depends on the two triangles only).  ``around`` (bool mask of triangles, optional):
    judge only the edges of these in the first round (where vertices moved or triangles were
    split since the last flip pass).  ``compiled``: the rounds by the compiled kernel
    (:mod:`.flip_kernel`; the same flips to round-off).  Returns (T, number of flips)."""
    T = T.copy()
    total = 0
    eps_p = 1e-10 * float(np.max(np.ptp(P, axis=0))) ** 2
    eps_q = 1e-10 * float(np.max(np.ptp(Q, axis=0))) ** 2
    dirty = np.ones(len(T), dtype=bool) if around is None else around.copy()
    if compiled:
        T = np.ascontiguousarray(T, dtype=np.int64)
        total = jit.kernels("planar.flip_kernel").flip_rounds(
            np.ascontiguousarray(P, dtype=float), np.ascontiguousarray(Q, dtype=float), T, int(max_rounds),
            float(tol), eps_p, eps_q, dirty)
        return T, int(total)
    for _ in range(max_rounds):
        t0, t1, a, b, c, d = interior_edges(T)
        look = np.nonzero(dirty[t0] | dirty[t1])[0]
        if len(look) == 0:
            break
        t0, t1, a, b, c, d = t0[look], t1[look], a[look], b[look], c[look], d[look]
        old = np.minimum.reduce([min_angles(P, T[t0]), min_angles(P, T[t1]),
                                 min_angles(Q, T[t0]), min_angles(Q, T[t1])])
        n0 = np.stack([c, a, d], 1)
        n1 = np.stack([d, b, c], 1)
        new = np.minimum.reduce([min_angles(P, n0), min_angles(P, n1),
                                 min_angles(Q, n0), min_angles(Q, n1)])
        cand = new > old + tol
        cand &= np.minimum(signed_areas(P, n0), signed_areas(P, n1)) > eps_p
        cand &= np.minimum(signed_areas(Q, n0), signed_areas(Q, n1)) > eps_q
        if not cand.any():
            break
        ci = np.nonzero(cand)[0]
        sel = independent_edges(t0[ci], t1[ci], (new - old)[ci], len(T))
        dirty[:] = False
        dirty[t0[ci[~sel]]] = True       # held back: judge again next round
        dirty[t1[ci[~sel]]] = True
        ci = ci[sel]
        T[t0[ci]] = n0[ci]
        T[t1[ci]] = n1[ci]
        dirty[t0[ci]] = True
        dirty[t1[ci]] = True
        total += len(ci)
    return T, total


def smooth_compatible(P, Q, T, n_boundary, *, max_iter=6, seed=0, laplace=0, compiled=False):
    """Compatible mesh smoothing (§3.1): vertex moves in each shape and simultaneous flips, "applied
    in turn until no valid flips are necessary" (at most ``max_iter`` rounds).  Every accepted
    move/flip raises the local minimum angle, so the minimum angle never decreases.
    ``laplace`` > 0 first runs that many sweeps of plain validity-preserving centroid moves (not
    monotone in the angle; off by default).  ``compiled``: see :func:`smooth_vertices`.
    Returns (P, Q, T)."""
    rng = np.random.default_rng(seed)
    movable = np.zeros(len(P), dtype=bool)
    movable[n_boundary:] = True
    if laplace and movable.any():
        P = smooth_vertices(P, T, movable, rng, sweeps=laplace, laplace=True)
        Q = smooth_vertices(Q, T, movable, rng, sweeps=laplace, laplace=True)
    act_p = act_q = None
    nv = len(P)
    for _ in range(max_iter):
        if movable.any():
            # exact incremental re-evaluation: a vertex is revisited only if its ring changed
            # (moves, flips) in either shape since it was last evaluated, or it was still active
            P0 = P
            P, left_p = smooth_vertices(P, T, movable, rng, other=Q, active=act_p,
                                         return_active=True, compiled=compiled)
            mv = np.nonzero(np.any(P != P0, axis=1))[0]
            if act_q is not None:
                act_q = act_q | near_vertices(T, mv, nv, rings=1)
            Q0 = Q
            Q, left_q = smooth_vertices(Q, T, movable, rng, other=P, active=act_q,
                                         return_active=True, compiled=compiled)
            mv_q = np.nonzero(np.any(Q != Q0, axis=1))[0]
        T0 = T
        T, nf = flip_pass(P, Q, T, compiled=compiled)
        if nf == 0:
            break
        if movable.any():
            changed = np.nonzero(np.any(T != T0, axis=1))[0]
            chg = near_vertices(T, np.unique(T0[changed]), nv, rings=1) | \
                near_vertices(T, np.unique(T[changed]), nv, rings=1)
            act_p = left_p | chg | near_vertices(T, mv_q, nv, rings=1)
            act_q = left_q | chg
    return P, Q, T
