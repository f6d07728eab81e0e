"""Per-simplex affine maps and their factorisations (paper §2.1).

Everything here is batched over simplices: arrays of shape (m, d, d) with d = 2
(triangles) or d = 3 (tetrahedra). No Python loop runs over simplices.
"""
import numpy as np

from . import jit

__all__ = [
    "edge_matrices",
    "affine_maps",
    "polar_decomposition",
    "proper_svd",
    "batched_det",
    "batched_inv",
]


def edge_matrices(points, simplices):
    """Edge matrices E_f = [p_1 - p_0, ..., p_d - p_0] (columns), shape (m, d, d).

    The affine map of eq. 1 sends E_P to E_Q; the translation l drops out.
    """
    p = np.asarray(points, dtype=np.float64)[np.asarray(simplices)]
    return np.swapaxes(p[:, 1:, :] - p[:, :1, :], 1, 2)


def batched_det(a):
    """Determinants of a stack of 2x2 or 3x3 matrices by closed form."""
    if a.shape[-1] == 2:
        return a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
    c = _cofactor(a)
    return np.einsum("...j,...j->...", a[..., 0, :], c[..., 0, :])


def _cofactor(a):
    """Cofactor matrices cof(A) = det(A) A^{-T} of a stack of 2x2 or 3x3 matrices."""
    c = np.empty_like(a)
    if a.shape[-1] == 2:
        c[..., 0, 0] = a[..., 1, 1]
        c[..., 0, 1] = -a[..., 1, 0]
        c[..., 1, 0] = -a[..., 0, 1]
        c[..., 1, 1] = a[..., 0, 0]
        return c
    # entry (i, j) = the 2x2 minor of rows (i+1, i+2) and columns (j+1, j+2), cyclically
    for i in range(3):
        i1, i2 = (i + 1) % 3, (i + 2) % 3
        for j in range(3):
            j1, j2 = (j + 1) % 3, (j + 2) % 3
            c[..., i, j] = a[..., i1, j1] * a[..., i2, j2] - a[..., i1, j2] * a[..., i2, j1]
    return c


def batched_inv(a):
    """Inverses of a stack of 2x2 or 3x3 matrices by the adjugate formula."""
    det = batched_det(a)
    return np.swapaxes(_cofactor(a), -1, -2) / det[..., None, None]


def affine_maps(source, target, simplices):
    """Linear part A_f of the affine map taking source simplex f onto target simplex f (eq. 1).

    A_f = E_Q E_P^{-1}, shape (m, d, d); coefficients are linear in the target coordinates.
    """
    e_p = edge_matrices(source, simplices)
    e_q = edge_matrices(target, simplices)
    return e_q @ batched_inv(e_p)


def polar_decomposition(a, *, tol=1e-13, max_iter=60, compiled=None):
    """Factor A = R S with R a proper rotation and S symmetric (eq. 3).

    For det A > 0, S is positive definite and R is the closest rotation to A.
    2x2: closed form R = rotation by atan2(a10 - a01, a00 + a11).
    3x3: Higham's scaled Newton iteration X <- (g X + (g X)^{-T}) / 2 with
    g = |det X|^{-1/3}, vectorised with the cofactor formula for X^{-T}: no
    LAPACK call per simplex. Simplices with det A <= 0 (flipped maps) fall back
    to an SVD whose rotation is forced proper, so S then has a negative eigenvalue
    and no reflection is ever produced.
    compiled: 3x3 by the compiled kernel (core.engine.polar_kernels, each simplex iterating
    until it has converged); None: when compiled kernels pay for this many simplices.

    Returns (R, S), both of shape (m, d, d).
    """
    a = np.asarray(a, dtype=np.float64)
    d = a.shape[-1]
    if compiled is None:
        compiled = a.ndim == 3 and jit.worth_compiling(len(a))
    if d == 3 and compiled:
        r, s, good = jit.kernels("engine.polar_kernels").polar_3x3(np.ascontiguousarray(a), tol, max_iter)
        if not np.all(good):
            u, _, vt = proper_svd(a[~good])
            r[~good] = u @ vt
            bad = np.swapaxes(r[~good], -1, -2) @ a[~good]
            s[~good] = 0.5 * (bad + np.swapaxes(bad, -1, -2))
        return r, s
    if d == 2:
        ang = np.arctan2(a[..., 1, 0] - a[..., 0, 1], a[..., 0, 0] + a[..., 1, 1])
        r = rotation_2d(ang)
    else:
        det = batched_det(a)
        good = det > 0
        r = np.empty_like(a)
        x = a[good]
        for _ in range(max_iter):
            cof = _cofactor(x)
            det = np.einsum("kj,kj->k", x[:, 0, :], cof[:, 0, :])
            g = det ** (-1.0 / 3.0)  # det > 0 stays > 0 along the iteration
            # (g X + (g X)^{-T}) / 2 with (g X)^{-T} = cof(X) / (g det X)
            x_new = 0.5 * (x * g[:, None, None] + cof / (g * det)[:, None, None])
            delta = np.max(np.abs(x_new - x)) if len(x) else 0.0
            x = x_new
            if delta < tol:
                break
        r[good] = x
        if not np.all(good):
            u, _, vt = proper_svd(a[~good])
            r[~good] = u @ vt
    s = np.swapaxes(r, -1, -2) @ a
    s = 0.5 * (s + np.swapaxes(s, -1, -2))
    return r, s


def rotation_2d(angle):
    """Rotation matrices R_angle, shape angle.shape + (2, 2)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def proper_svd(a):
    """A = U diag(sigma) V^T with U, V proper rotations (eq. 2).

    sigma is sorted descending and its last entry carries the sign of det A, so
    for det A > 0 all singular values are positive (s_x, s_y > 0 in eq. 2).
    """
    u, sig, vt = np.linalg.svd(a)
    du = np.linalg.det(u) < 0
    dv = np.linalg.det(vt) < 0
    u[du, :, -1] *= -1
    sig[du, -1] *= -1
    vt[dv, -1, :] *= -1
    sig[dv, -1] *= -1
    return u, sig, vt
