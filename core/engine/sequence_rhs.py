"""One compiled pass per frame of a pose sequence, from the key table to the right-hand side of eq. 10.

Loops over simplices compiled by numba (optional: without it ARAPSequence runs its numpy path,
which gives the same numbers to round-off); import this module through core.engine.jit.kernels()
(which sets the disk cache first). Each kernel compiles on its first call (or loads from the disk
cache); ARAPSequence makes that call in its constructor, on a one-simplex slice, so that no frame
pays for it.

For every simplex f the pass reads its parameters at t from the spline table,
p_f(t) = sum_j w_j table[start + j, :, f] (key_splines.KeySpline.weights), builds
A_f(t) = R(p_f) S(p_f) in registers (2D: the rotation by gamma; 3D: Rodrigues' formula for the
rotation vector r, half-angle form) and adds w_f G_f A_f(t)^T to the rows of its d + 1 vertices:
out[v, col + k] = sum over simplices f at v, as their i-th vertex, of sum_j wg[f, i, j] A_f(t)[k, j].
No per-simplex parameters or maps are stored and there is no sparse product.
"""
import math

import numba
import numpy as np

from .fused_rhs import product_3d, rodrigues, scatter_2d, scatter_3d, symmetric, zero_columns
from .jit import cache_enabled

__all__ = ["sequence_rhs_2d", "sequence_rhs_3d"]

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def _parameter(table, start, w, k, f):
    acc = 0.0
    for j in range(w.shape[0]):
        acc += w[j] * table[start + j, k, f]
    return acc


@_jit
def sequence_rhs_2d(table, start, w, simplices, wg, out, col):
    """2D: out[:, col:col+2] = K^T W M(t); table rows (gamma, s00, s01, s11) per key (and slope)."""
    zero_columns(out, col, 2)
    for f in range(simplices.shape[0]):
        g = _parameter(table, start, w, 0, f)
        s00 = _parameter(table, start, w, 1, f)
        s01 = _parameter(table, start, w, 2, f)
        s11 = _parameter(table, start, w, 3, f)
        c = math.cos(g)
        s = math.sin(g)
        a00 = c * s00 - s * s01
        a01 = c * s01 - s * s11
        a10 = s * s00 + c * s01
        a11 = s * s01 + c * s11
        scatter_2d(f, a00, a01, a10, a11, simplices, wg, out, col)


@_jit
def sequence_rhs_3d(table, start, w, simplices, wg, out, col):
    """3D: out[:, col:col+3] = K^T W M(t); table rows (r_x, r_y, r_z, s00, s01, s02, s11, s12, s22)."""
    zero_columns(out, col, 3)
    p = np.empty(9)
    for f in range(simplices.shape[0]):
        for k in range(9):
            p[k] = _parameter(table, start, w, k, f)
        x, y, z = p[0], p[1], p[2]
        theta = math.sqrt(x * x + y * y + z * z)
        sh = math.sin(0.5 * theta)
        ch = math.cos(0.5 * theta)
        h = sh / max(theta, 1e-150)
        cos = 1.0 - 2.0 * sh * sh
        sinc = 2.0 * h * ch
        vers = 2.0 * h * h
        r = rodrigues(cos, sinc, vers, x, y, z)  # R = cos I + sinc [r]x + vers r r^T
        st = symmetric(p[3], p[4], p[5], p[6], p[7], p[8])
        scatter_3d(f, product_3d(r, st), simplices, wg, out, col)
