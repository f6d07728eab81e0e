"""Compiled pieces of the joint refit (numba): the soft maximum of the triangles' condition
numbers with its gradient, and the safe step along a move, as :mod:`.shape_refit` computes them
with numpy (same formulas, one pass over the triangles instead of a few dozen array operations;
the sums run in another order, so the results agree to round-off).

Import this module through ``core.engine.jit.kernels("planar.shape_refit_kernel")`` (disk cache).
"""
import numba
import numpy as np

from ..engine.jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)

_HALF_SQRT3_4 = 2.0 * np.sqrt(3.0)


@_jit
def condition_of_edges(e0, e1, e2, T, p, g):
    """F = (1 / p) log sum_t kappa_t^p of the triangles with edges e0, e1, e2 (m, 2) (opposite
    their corners T (m, 3)); its gradient is written to g (k, 2).  Returns inf (g undefined) if
    a triangle is not positive."""
    m = T.shape[0]
    S = np.empty(m)
    A2 = np.empty(m)
    lk = np.empty(m)
    top = -np.inf
    for t in range(m):
        s = (e0[t, 0] ** 2 + e0[t, 1] ** 2) + (e1[t, 0] ** 2 + e1[t, 1] ** 2) + (e2[t, 0] ** 2 + e2[t, 1] ** 2)
        a2 = e1[t, 0] * e2[t, 1] - e1[t, 1] * e2[t, 0]
        if a2 <= 0.0:
            return np.inf
        S[t], A2[t] = s, a2
        lk[t] = np.log(s / (_HALF_SQRT3_4 * a2))
        top = max(top, lk[t])
    z = 0.0
    for t in range(m):
        lk[t] = np.exp(p * (lk[t] - top))
        z += lk[t]
    g[:, :] = 0.0
    for t in range(m):
        w = lk[t] / z
        c, a = 2.0 * w / S[t], w / A2[t]
        i0, i1, i2 = T[t, 0], T[t, 1], T[t, 2]
        g[i0, 0] += c * (e2[t, 0] - e1[t, 0]) - a * e0[t, 1]
        g[i1, 0] += c * (e0[t, 0] - e2[t, 0]) - a * e1[t, 1]
        g[i2, 0] += c * (e1[t, 0] - e0[t, 0]) - a * e2[t, 1]
        g[i0, 1] += c * (e2[t, 1] - e1[t, 1]) + a * e0[t, 0]
        g[i1, 1] += c * (e0[t, 1] - e2[t, 1]) + a * e1[t, 0]
        g[i2, 1] += c * (e1[t, 1] - e0[t, 1]) + a * e2[t, 0]
    return top + np.log(z) / p


@_jit
def safe_step(v, w, dv, dw, frac):
    """min(1, frac * the smallest positive root over the triangles of their quadratic area
    along the move: edges v + t dv, w + t dw (m, 2)), as ``distortion.step_before_root``."""
    best = np.inf
    for t in range(v.shape[0]):
        a = dv[t, 0] * dw[t, 1] - dv[t, 1] * dw[t, 0]
        b = v[t, 0] * dw[t, 1] + dv[t, 0] * w[t, 1] - v[t, 1] * dw[t, 0] - dv[t, 1] * w[t, 0]
        c = v[t, 0] * w[t, 1] - v[t, 1] * w[t, 0]
        if abs(a) < 1e-300:
            if b < 0.0:
                best = min(best, -c / b)
            continue
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            continue
        sq = np.sqrt(disc)
        r1, r2 = (-b - sq) / (2.0 * a), (-b + sq) / (2.0 * a)
        if r1 > 0.0:
            best = min(best, r1)
        if r2 > 0.0:
            best = min(best, r2)
    return min(1.0, frac * best)
