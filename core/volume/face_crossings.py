"""Compiled pair test of the self-intersection check (core.volume.mesh_checks), for numba.

Import through core.engine.jit.kernels("volume.face_crossings"). The kernel walks the grid
look-ups that mesh_checks builds (one entry per face and cell) and tests every candidate pair
on the spot, without materialising the candidate list; mesh_checks' numpy path computes the
same pairs.
"""
import math

import numba
import numpy as np

from ..engine.jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def _orient(t, i, j, k, x, y, z):
    """Signed volume (x6) of (t[i], t[j], t[k], (x, y, z)) with t a (3, 3) or (6, 3) point table."""
    ax, ay, az = t[i, 0], t[i, 1], t[i, 2]
    bx, by, bz = t[j, 0] - ax, t[j, 1] - ay, t[j, 2] - az
    cx, cy, cz = t[k, 0] - ax, t[k, 1] - ay, t[k, 2] - az
    dx, dy, dz = x - ax, y - ay, z - az
    return (by * cz - bz * cy) * dx + (bz * cx - bx * cz) * dy + (bx * cy - by * cx) * dz


@_jit
def _segment_crosses(p, a, e0, e1, tol):
    """Segment p[e0]-p[e1] properly through triangle p[a], p[a+1], p[a+2] (p: (6, 3))."""
    s1 = _orient(p, a, a + 1, a + 2, p[e0, 0], p[e0, 1], p[e0, 2])
    s2 = _orient(p, a, a + 1, a + 2, p[e1, 0], p[e1, 1], p[e1, 2])
    if not ((s1 > tol and s2 < -tol) or (s1 < -tol and s2 > tol)):
        return False
    pos = 0
    neg = 0
    for k in range(3):
        v, w = a + k, a + (k + 1) % 3
        o = _orient(p, e0, e1, v, p[w, 0], p[w, 1], p[w, 2])
        if o > tol:
            pos += 1
        elif o < -tol:
            neg += 1
    return pos == 3 or neg == 3


@_jit
def crossing_pairs(q_face, q_key, q_level, q_h, start, count, o_face, level, lo, hi, origin, tri, weld, edge, diag):
    """Pairs (a < b) of crossing faces among the grid candidates; see mesh_checks._candidate_pairs."""
    out = []
    p = np.empty((6, 3))
    for e in range(q_face.shape[0]):
        a = q_face[e]
        lev, h = q_level[e], q_h[e]
        for r in range(start[e], start[e] + count[e]):
            b = o_face[r]
            if level[a] == lev and a >= b:
                continue
            corner = 0
            overlap = True
            for k in range(3):
                if lo[a, k] > hi[b, k] or lo[b, k] > hi[a, k]:
                    overlap = False
            if not overlap:
                continue
            cx = int(math.floor((max(lo[a, 0], lo[b, 0]) - origin[0]) / h))
            cy = int(math.floor((max(lo[a, 1], lo[b, 1]) - origin[1]) / h))
            cz = int(math.floor((max(lo[a, 2], lo[b, 2]) - origin[2]) / h))
            corner = cx + (cy << 21) + (cz << 42)
            if corner != q_key[e]:
                continue
            shared = False
            for i in range(3):
                for j in range(3):
                    if weld[a, i] == weld[b, j]:
                        shared = True
            if shared:
                continue
            size = max(edge[a], edge[b])
            tol = size * size * (1e-10 * size + 1e-14 * diag)
            for i in range(3):
                for k in range(3):
                    p[i, k] = tri[a, i, k]
                    p[3 + i, k] = tri[b, i, k]
            hit = False
            for i in range(3):
                if _segment_crosses(p, 0, 3 + i, 3 + (i + 1) % 3, tol) or _segment_crosses(p, 3, i, (i + 1) % 3, tol):
                    hit = True
                    break
            if hit:
                out.append((min(a, b), max(a, b)))
    res = np.empty((len(out), 2), dtype=np.int64)
    for i in range(len(out)):
        res[i, 0] = out[i][0]
        res[i, 1] = out[i][1]
    return res
