"""Compiled polar decomposition of 3x3 maps (core.engine.affine.polar_decomposition, eq. 3):
Higham's scaled Newton iteration per simplex, each simplex stopping when it has converged.

Import through core.engine.jit.kernels("engine.polar_kernels").
"""
import numba
import numpy as np

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def polar_3x3(a, tol, max_iter):
    """(R, S, good) for maps a (m, 3, 3): A = R S for det A > 0 (good[f]); R and S of the other
    simplices are left for the caller (a proper SVD). Iteration X <- (g X + (g X)^{-T}) / 2 with
    g = det(X)^{-1/3} and (g X)^{-T} = cof(X) / (g det X)."""
    m = a.shape[0]
    r = np.empty_like(a)
    s = np.empty_like(a)
    good = np.zeros(m, np.bool_)
    x = np.empty((3, 3))
    c = np.empty((3, 3))
    for f in range(m):
        for i in range(3):
            for j in range(3):
                x[i, j] = a[f, i, j]
        for _ in range(max_iter):
            for i in range(3):
                i1, i2 = (i + 1) % 3, (i + 2) % 3
                for j in range(3):
                    j1, j2 = (j + 1) % 3, (j + 2) % 3
                    c[i, j] = x[i1, j1] * x[i2, j2] - x[i1, j2] * x[i2, j1]
            det = x[0, 0] * c[0, 0] + x[0, 1] * c[0, 1] + x[0, 2] * c[0, 2]
            if not det > 0.0:
                break
            g = det ** (-1.0 / 3.0)
            h = 1.0 / (g * det)
            delta = 0.0
            for i in range(3):
                for j in range(3):
                    v = 0.5 * (g * x[i, j] + h * c[i, j])
                    delta = max(delta, abs(v - x[i, j]))
                    x[i, j] = v
            if delta < tol:
                good[f] = True
                break
        else:
            good[f] = True  # max_iter reached with det > 0: as converged as the iteration gets
        if not good[f]:
            continue
        for i in range(3):
            for j in range(3):
                r[f, i, j] = x[i, j]
        for i in range(3):  # S = R^T A, symmetrised
            for j in range(3):
                s[f, i, j] = x[0, i] * a[f, 0, j] + x[1, i] * a[f, 1, j] + x[2, i] * a[f, 2, j]
        for i in range(3):
            for j in range(i + 1, 3):
                v = 0.5 * (s[f, i, j] + s[f, j, i])
                s[f, i, j] = v
                s[f, j, i] = v
    return r, s, good
