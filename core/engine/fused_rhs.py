"""One compiled pass per frame from t to the right-hand side K^T W M(t) of eq. 10.

Loops over simplices compiled by numba; import this module through core.engine.jit.kernels()
(which sets the disk cache first). Each kernel compiles on its first call. The numpy path of
core.engine.interpolation computes the same numbers vectorised.

For every simplex f the pass builds A_f(t) = R_f(t) S_f(t) (eq. 5) in registers and adds
w_f G_f A_f(t)^T to the rows of its d + 1 vertices: out[v, col + k] = sum over simplices f at
v, as their i-th vertex, of sum_j wg[f, i, j] A_f(t)[k, j]. No per-simplex maps are stored
and there is no sparse product.

R_f(t): 2D the rotation by t gamma_f; 3D Rodrigues' formula exp(t theta_f [n_f]x) =
cos I + sin [n]x + (1 - cos) n n^T from the angle theta_f and unit axis n_f.
S_f(t) (core.engine.stretch): linear (1 - t) I + t S_f from the packed symmetric S_f, or on the
log path sum_k g(lambda_k, t) q_k q_k^T from its eigen-decomposition.

The *_factors kernels are the seam for callers that interpolate rotations and stretches
themselves (e.g. several key shapes): they take per-simplex R(t) as angles / rotation vectors
and S(t) as full matrices.
"""
import math

import numba

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def _power(lam, t, use_log):
    """g(lambda, t) of core.engine.stretch.eigen_powers, for one eigenvalue."""
    if use_log and lam > 0.0:
        return math.exp(t * math.log(lam))
    return (1.0 - t) + t * lam


@_jit
def rhs_polar_2d(t, use_log, simplices, wg, angle, sym, eig, out, col):
    """2D: out[:, col:col+2] = K^T W M(t); sym rows (s00, s01, s11), eig rows of eigen_stretch."""
    zero_columns(out, col, 2)
    omt = 1.0 - t
    for f in range(simplices.shape[0]):
        ang = t * angle[f]
        c = math.cos(ang)
        s = math.sin(ang)
        if use_log:
            g1 = _power(eig[f, 0], t, True)
            g2 = _power(eig[f, 1], t, True)
            mean = 0.5 * (g1 + g2)
            half = 0.5 * (g1 - g2)
            t00 = mean + half * eig[f, 2]
            t11 = mean - half * eig[f, 2]
            t01 = half * eig[f, 3]
        else:
            t00 = omt + t * sym[f, 0]
            t01 = t * sym[f, 1]
            t11 = omt + t * sym[f, 2]
        a00 = c * t00 - s * t01
        a01 = c * t01 - s * t11
        a10 = s * t00 + c * t01
        a11 = s * t01 + c * t11
        scatter_2d(f, a00, a01, a10, a11, simplices, wg, out, col)


@_jit
def zero_columns(out, col, d):
    """out[:, col:col+d] = 0."""
    for v in range(out.shape[0]):
        for k in range(d):
            out[v, col + k] = 0.0


@_jit
def scatter_2d(f, a00, a01, a10, a11, simplices, wg, out, col):
    """Add w_f G_f A_f^T of triangle f to the rows of its 3 vertices (A_f given entry by entry)."""
    for i in range(3):
        v = simplices[f, i]
        w0 = wg[f, i, 0]
        w1 = wg[f, i, 1]
        out[v, col] += w0 * a00 + w1 * a01
        out[v, col + 1] += w0 * a10 + w1 * a11


@_jit
def scatter_3d(f, a, simplices, wg, out, col):
    """Add w_f G_f A_f^T of tetrahedron f to the rows of its 4 vertices (a: A_f row-major, 9 numbers)."""
    for i in range(4):
        v = simplices[f, i]
        w0 = wg[f, i, 0]
        w1 = wg[f, i, 1]
        w2 = wg[f, i, 2]
        out[v, col] += w0 * a[0] + w1 * a[1] + w2 * a[2]
        out[v, col + 1] += w0 * a[3] + w1 * a[4] + w2 * a[5]
        out[v, col + 2] += w0 * a[6] + w1 * a[7] + w2 * a[8]


@_jit
def rodrigues(c, s, u, n0, n1, n2):
    """R = c I + s [n]x + u n n^T, row-major (9 numbers): Rodrigues' formula with c = cos,
    s = sin, u = 1 - cos for a unit axis n, or c = cos, s = sinc, u = (1 - cos) / theta^2 for a
    rotation vector n = theta axis. Tuples stay in registers: no 3 x 3 array per simplex."""
    return (c + u * n0 * n0, u * n0 * n1 - s * n2, u * n0 * n2 + s * n1,
            u * n0 * n1 + s * n2, c + u * n1 * n1, u * n1 * n2 - s * n0,
            u * n0 * n2 - s * n1, u * n1 * n2 + s * n0, c + u * n2 * n2)


@_jit
def symmetric(s00, s01, s02, s11, s12, s22):
    """The symmetric 3 x 3 matrix of the packed entries, row-major (9 numbers)."""
    return (s00, s01, s02, s01, s11, s12, s02, s12, s22)


@_jit
def product_3d(r, m):
    """r m for 3 x 3 matrices given row-major (9 numbers each)."""
    return (r[0] * m[0] + r[1] * m[3] + r[2] * m[6],
            r[0] * m[1] + r[1] * m[4] + r[2] * m[7],
            r[0] * m[2] + r[1] * m[5] + r[2] * m[8],
            r[3] * m[0] + r[4] * m[3] + r[5] * m[6],
            r[3] * m[1] + r[4] * m[4] + r[5] * m[7],
            r[3] * m[2] + r[4] * m[5] + r[5] * m[8],
            r[6] * m[0] + r[7] * m[3] + r[8] * m[6],
            r[6] * m[1] + r[7] * m[4] + r[8] * m[7],
            r[6] * m[2] + r[7] * m[5] + r[8] * m[8])


@_jit
def _eigen_power_entry(f, i, j, g0, g1, g2, vec):
    """Entry (i, j) of sum_k g_k q_k q_k^T, q_k = vec[f, :, k]."""
    return g0 * vec[f, i, 0] * vec[f, j, 0] + g1 * vec[f, i, 1] * vec[f, j, 1] + g2 * vec[f, i, 2] * vec[f, j, 2]


@_jit
def rhs_polar_3d(t, use_log, simplices, wg, theta, axis, sym, lam, vec, out, col):
    """3D: out[:, col:col+3] = K^T W M(t); sym rows (s00, s01, s02, s11, s12, s22), S = vec diag(lam) vec^T."""
    zero_columns(out, col, 3)
    omt = 1.0 - t
    for f in range(simplices.shape[0]):
        ang = t * theta[f]
        c = math.cos(ang)
        r = rodrigues(c, math.sin(ang), 1.0 - c, axis[f, 0], axis[f, 1], axis[f, 2])
        if use_log:
            g0 = _power(lam[f, 0], t, True)
            g1 = _power(lam[f, 1], t, True)
            g2 = _power(lam[f, 2], t, True)
            st = symmetric(_eigen_power_entry(f, 0, 0, g0, g1, g2, vec), _eigen_power_entry(f, 0, 1, g0, g1, g2, vec),
                           _eigen_power_entry(f, 0, 2, g0, g1, g2, vec), _eigen_power_entry(f, 1, 1, g0, g1, g2, vec),
                           _eigen_power_entry(f, 1, 2, g0, g1, g2, vec), _eigen_power_entry(f, 2, 2, g0, g1, g2, vec))
        else:
            st = symmetric(omt + t * sym[f, 0], t * sym[f, 1], t * sym[f, 2],
                           omt + t * sym[f, 3], t * sym[f, 4], omt + t * sym[f, 5])
        scatter_3d(f, product_3d(r, st), simplices, wg, out, col)


@_jit
def rhs_factors_2d(angle, stretch, simplices, wg, out, col):
    """2D seam: out[:, col:col+2] = K^T W M for A_f = R_{angle_f} stretch_f."""
    zero_columns(out, col, 2)
    for f in range(simplices.shape[0]):
        c = math.cos(angle[f])
        s = math.sin(angle[f])
        a00 = c * stretch[f, 0, 0] - s * stretch[f, 1, 0]
        a01 = c * stretch[f, 0, 1] - s * stretch[f, 1, 1]
        a10 = s * stretch[f, 0, 0] + c * stretch[f, 1, 0]
        a11 = s * stretch[f, 0, 1] + c * stretch[f, 1, 1]
        scatter_2d(f, a00, a01, a10, a11, simplices, wg, out, col)


@_jit
def rhs_factors_3d(rotvec, stretch, simplices, wg, out, col):
    """3D seam: out[:, col:col+3] = K^T W M for A_f = exp([rotvec_f]x) stretch_f."""
    zero_columns(out, col, 3)
    for f in range(simplices.shape[0]):
        x, y, z = rotvec[f, 0], rotvec[f, 1], rotvec[f, 2]
        th = math.sqrt(x * x + y * y + z * z)
        if th > 0.0:
            c = math.cos(th)
            r = rodrigues(c, math.sin(th), 1.0 - c, x / th, y / th, z / th)
        else:
            r = rodrigues(1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        m = stretch[f]
        st = (m[0, 0], m[0, 1], m[0, 2], m[1, 0], m[1, 1], m[1, 2], m[2, 0], m[2, 1], m[2, 2])
        scatter_3d(f, product_3d(r, st), simplices, wg, out, col)
