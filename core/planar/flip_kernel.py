"""Compiled simultaneous edge flips of two compatible meshes (numba): the rounds of
:func:`.smoothing.flip_pass` in one call.

Import this module through ``core.engine.jit.kernels("planar.flip_kernel")`` (disk cache).
Same rounds as the vectorised path: the interior edges in the order of
:func:`.compatible_mesh.interior_edges`, the same test (the smallest angle of the two triangles
over both meshes rises by more than ``tol``, both new triangles above the area floors), the same
greedy choice of independent flips (:func:`.compatible_mesh.independent_edges`: every triangle
keeps its best candidate, ties to the later one) and the same re-judged edges; the angles are
computed as :func:`.triangulate.triangle_angles`, so the flips agree to round-off.
"""
import numba
import numpy as np

from ..engine.jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def _adjacency(T, nbr, nbr_edge):
    """The neighbour tables of :func:`.triangulate.edge_adjacency` (edge k of t runs from
    T[t, k] to T[t, (k + 1) % 3]; -1 on the boundary), written into nbr, nbr_edge (m, 3)."""
    m = T.shape[0]
    nv = 0
    for t in range(m):
        for k in range(3):
            nv = max(nv, T[t, k] + 1)
    key = np.empty(3 * m, dtype=np.int64)
    for t in range(m):
        for k in range(3):
            a, b = T[t, k], T[t, (k + 1) % 3]
            key[3 * t + k] = min(a, b) * nv + max(a, b)
    order = np.argsort(key, kind="mergesort")
    nbr[:, :] = -1
    nbr_edge[:, :] = -1
    for i in range(3 * m - 1):
        e1, e2 = order[i], order[i + 1]
        if key[e1] == key[e2]:
            nbr[e1 // 3, e1 % 3], nbr_edge[e1 // 3, e1 % 3] = e2 // 3, e2 % 3
            nbr[e2 // 3, e2 % 3], nbr_edge[e2 // 3, e2 % 3] = e1 // 3, e1 % 3


@_jit
def _area2(X, a, b, c):
    """Twice the signed area of the triangle (a, b, c) of X, as :func:`.triangulate.signed_areas`."""
    return (X[b, 0] - X[a, 0]) * (X[c, 1] - X[a, 1]) - (X[b, 1] - X[a, 1]) * (X[c, 0] - X[a, 0])


@_jit
def _corner(X, a, b, c):
    """The angle at a of the triangle (a, b, c) of X (b next, c previous)."""
    ux, uy = X[b, 0] - X[a, 0], X[b, 1] - X[a, 1]
    vx, vy = X[c, 0] - X[a, 0], X[c, 1] - X[a, 1]
    return np.arctan2(abs(ux * vy - uy * vx), ux * vx + uy * vy)


@_jit
def _quality(X, a, b, c):
    """The smallest angle of the triangle (a, b, c) of X, 0 if it is not positive
    (:func:`.compatible_mesh.min_angles`)."""
    if not 0.5 * _area2(X, a, b, c) > 0:
        return 0.0
    return min(_corner(X, a, b, c), _corner(X, b, c, a), _corner(X, c, a, b))


@_jit
def _both(P, Q, a, b, c):
    return min(_quality(P, a, b, c), _quality(Q, a, b, c))


@_jit
def flip_rounds(P, Q, T, max_rounds, tol, eps_p, eps_q, dirty):
    """Up to ``max_rounds`` rounds of :func:`.smoothing.flip_pass` on T (m, 3) in place, the
    edges of the triangles flagged in ``dirty`` (m,) judged in the first round (``dirty`` is
    overwritten).  Returns the number of flips."""
    m = T.shape[0]
    nbr, nbr_edge = np.empty((m, 3), dtype=np.int64), np.empty((m, 3), dtype=np.int64)
    cap = 3 * m
    c_t0, c_t1 = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    c_new = np.empty((cap, 6), dtype=np.int64)
    score = np.empty(cap)
    best0, best1 = np.empty(m, dtype=np.int64), np.empty(m, dtype=np.int64)
    claim = np.empty(m, dtype=np.int64)
    total = 0
    for _ in range(max_rounds):
        _adjacency(T, nbr, nbr_edge)
        looked = 0
        nc = 0
        for t0 in range(m):
            for k in range(3):
                t1 = nbr[t0, k]
                if t1 <= t0 or not (dirty[t0] or dirty[t1]):
                    continue
                looked += 1
                e1 = nbr_edge[t0, k]
                a, b, c = T[t0, k], T[t0, (k + 1) % 3], T[t0, (k + 2) % 3]
                d = T[t1, (e1 + 2) % 3]
                old = min(_both(P, Q, T[t0, 0], T[t0, 1], T[t0, 2]), _both(P, Q, T[t1, 0], T[t1, 1], T[t1, 2]))
                new = min(_both(P, Q, c, a, d), _both(P, Q, d, b, c))
                if not new > old + tol:
                    continue
                if not min(0.5 * _area2(P, c, a, d), 0.5 * _area2(P, d, b, c)) > eps_p:
                    continue
                if not min(0.5 * _area2(Q, c, a, d), 0.5 * _area2(Q, d, b, c)) > eps_q:
                    continue
                c_t0[nc], c_t1[nc], score[nc] = t0, t1, new - old
                c_new[nc, 0], c_new[nc, 1], c_new[nc, 2] = c, a, d
                c_new[nc, 3], c_new[nc, 4], c_new[nc, 5] = d, b, c
                nc += 1
        if looked == 0 or nc == 0:
            break
        # independent_edges: each triangle's best candidate as t0 and as t1 (ties: the later)
        best0[:] = -1
        best1[:] = -1
        for i in range(nc):
            x = c_t0[i]
            if best0[x] < 0 or score[i] >= score[best0[x]]:
                best0[x] = i
            x = c_t1[i]
            if best1[x] < 0 or score[i] >= score[best1[x]]:
                best1[x] = i
        for x in range(m):
            claim[x] = best0[x]
            if best1[x] >= 0 and (best0[x] < 0 or score[best1[x]] > score[best0[x]]):
                claim[x] = best1[x]
        dirty[:] = False
        for i in range(nc):
            t0, t1 = c_t0[i], c_t1[i]
            dirty[t0] = True
            dirty[t1] = True
            if claim[t0] == i and claim[t1] == i:
                T[t0, 0], T[t0, 1], T[t0, 2] = c_new[i, 0], c_new[i, 1], c_new[i, 2]
                T[t1, 0], T[t1, 1], T[t1, 2] = c_new[i, 3], c_new[i, 4], c_new[i, 5]
                total += 1
    return total
