"""Compiled vertex smoothing of one mesh (numba): the moves of :func:`.smoothing.smooth_vertices`,
one vertex at a time.

Import this module through ``core.engine.jit.kernels("planar.smoothing_kernel")`` (disk cache).
Same candidates and the same acceptance as the vectorised path (ring centroid, mean of the
equilateral apexes over the ring edges, a numerical ascent step on the local minimum angle, the
other shape's ring fitted by a similarity, each at several step lengths; a candidate is taken if
it raises the local minimum angle), but Gauss-Seidel: every vertex sees its neighbours' latest
positions, so no independent sets are needed and a sweep costs one pass over the rings.
"""
import numba
import numpy as np

from ..engine.jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)

_STEPS = (1.0, 0.5, 0.2, 0.05)


@_jit
def _quality(x, y, X, ra, rb, s, d, lim):
    """Minus the largest angle cosine over the triangles (v, a, b) of the ring rows s..s+d with v
    at (x, y); -inf if one would not be positive (area2 <= lim)."""
    cmax = -np.inf
    for k in range(s, s + d):
        ax, ay = X[ra[k], 0], X[ra[k], 1]
        bx, by = X[rb[k], 0], X[rb[k], 1]
        e1x, e1y, e2x, e2y = ax - x, ay - y, bx - x, by - y
        if e1x * e2y - e1y * e2x <= lim:
            return -np.inf
        l1 = e1x * e1x + e1y * e1y
        l2 = e2x * e2x + e2y * e2y
        l3 = (bx - ax) ** 2 + (by - ay) ** 2
        c = max((l1 + l2 - l3) / np.sqrt(l1 * l2 + 1e-300),
                (l1 + l3 - l2) / np.sqrt(l1 * l3 + 1e-300),
                (l2 + l3 - l1) / np.sqrt(l2 * l3 + 1e-300))
        cmax = max(cmax, 0.5 * c)
    return -cmax


@_jit
def smooth_sweeps(X, other, has_other, ra, rb, start, deg, order, active, sweeps, tol, lim):
    """Smooth the vertices ``order`` of X in place, at most ``sweeps`` sweeps, each visiting the
    vertices flagged ``active`` (their ring changed since their last evaluation); a moved vertex
    flags its ring.  Returns the flags left for a next call (as :func:`.smoothing.smooth_vertices`
    with ``return_active``)."""
    nxt = active.copy()
    cand = np.empty((4, 2))
    for _ in range(sweeps):
        moved = 0.0
        cur = nxt
        nxt = np.zeros(len(X), dtype=np.bool_)
        for v in order:
            if not cur[v]:
                continue
            s, d = start[v], deg[v]
            vx, vy = X[v, 0], X[v, 1]
            q0 = _quality(vx, vy, X, ra, rb, s, d, lim)
            cx = cy = ix = iy = el = 0.0
            for k in range(s, s + d):
                ax, ay = X[ra[k], 0], X[ra[k], 1]
                ex, ey = X[rb[k], 0] - ax, X[rb[k], 1] - ay
                cx += ax
                cy += ay
                ix += 0.5 * (2.0 * ax + ex) - 0.8660254037844386 * ey
                iy += 0.5 * (2.0 * ay + ey) + 0.8660254037844386 * ex
                el += ex * ex + ey * ey
            cx, cy, ix, iy, el = cx / d, cy / d, ix / d, iy / d, np.sqrt(el / d)
            h = 1e-4 * el
            gx = (_quality(vx + h, vy, X, ra, rb, s, d, lim) - q0) / h
            gy = (_quality(vx, vy + h, X, ra, rb, s, d, lim) - q0) / h
            if not np.isfinite(gx):
                gx = 0.0
            if not np.isfinite(gy):
                gy = 0.0
            gn = np.sqrt(gx * gx + gy * gy)
            if gn > 0:
                gx, gy = gx / gn * el * 0.25, gy / gn * el * 0.25
            cand[0, 0], cand[0, 1] = cx - vx, cy - vy
            cand[1, 0], cand[1, 1] = ix - vx, iy - vy
            cand[2, 0], cand[2, 1] = gx, gy
            nc = 3
            if has_other:
                # the other shape's ring fitted to this ring by a similarity (complex least squares)
                msr = msi = mor = moi = 0.0
                for k in range(s, s + d):
                    msr += X[ra[k], 0]
                    msi += X[ra[k], 1]
                    mor += other[ra[k], 0]
                    moi += other[ra[k], 1]
                msr, msi, mor, moi = msr / d, msi / d, mor / d, moi / d
                nr = ni = den = 0.0
                for k in range(s, s + d):
                    dsr, dsi = X[ra[k], 0] - msr, X[ra[k], 1] - msi
                    dor, doi = other[ra[k], 0] - mor, other[ra[k], 1] - moi
                    nr += dsr * dor + dsi * doi
                    ni += dsi * dor - dsr * doi
                    den += dor * dor + doi * doi
                den = max(den, 1e-300)
                rr, ri = nr / den, ni / den
                wr, wi = other[v, 0] - mor, other[v, 1] - moi
                cand[3, 0] = msr + rr * wr - ri * wi - vx
                cand[3, 1] = msi + rr * wi + ri * wr - vy
                nc = 4
            best, bx, by = -np.inf, vx, vy
            for c in range(nc):
                for st in _STEPS:
                    px, py = vx + st * cand[c, 0], vy + st * cand[c, 1]
                    q = _quality(px, py, X, ra, rb, s, d, lim)
                    if q > best:
                        best, bx, by = q, px, py
            if best > q0 + tol:
                X[v, 0], X[v, 1] = bx, by
                moved = max(moved, best - q0)
                nxt[v] = True
                for k in range(s, s + d):
                    cur[ra[k]] = True
                    cur[rb[k]] = True
                    nxt[ra[k]] = True
                    nxt[rb[k]] = True
        if moved < tol:
            break
    return nxt
