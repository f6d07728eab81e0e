"""Compiled joint refit (numba): the soft maximum of the triangles' condition numbers with its
gradient, the safe step along a move, and the whole L-BFGS descent of :mod:`.shape_refit` with
its Laplacian solves (same formulas and steps as the numpy path; the sums run in another order,
so the results agree to round-off).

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


@_jit
def _edges(Y, T, e0, e1, e2):
    """The edges opposite each corner (m, 2): x1 - x2, x2 - x0, x0 - x1, as ``shape_refit._edges``."""
    for t in range(T.shape[0]):
        i0, i1, i2 = T[t, 0], T[t, 1], T[t, 2]
        for c in range(2):
            e0[t, c] = Y[i1, c] - Y[i2, c]
            e1[t, c] = Y[i2, c] - Y[i0, c]
            e2[t, c] = Y[i0, c] - Y[i1, c]


@_jit
def min_angle(Y, T):
    """Smallest interior angle (radians) of the triangles T of Y, as ``triangulate.triangle_angles``."""
    best = np.inf
    for t in range(T.shape[0]):
        for j in range(3):
            a, b, c = T[t, j], T[t, (j + 1) % 3], T[t, (j + 2) % 3]
            ux, uy = Y[b, 0] - Y[a, 0], Y[b, 1] - Y[a, 1]
            vx, vy = Y[c, 0] - Y[a, 0], Y[c, 1] - Y[a, 1]
            best = min(best, np.arctan2(abs(ux * vy - uy * vx), ux * vx + uy * vy))
    return best


@_jit
def _solve(q, out, lap, z):
    """out = A^-1 q for the two columns of q (flat, (x, y) per free vertex) with the sparse LU
    factors ``lap`` of A (Pr A Pc = L U, as SuperLU gives them: strictly lower L and strictly
    upper U in CSC, their diagonals, perm_r, perm_c), by forward and back substitution, both
    columns in one pass over the factors (z: (n, 2) scratch)."""
    Lp, Li, Lx, Ld, Up, Ui, Ux, Ud, perm_r, perm_c = lap
    nm = perm_r.shape[0]
    for i in range(nm):
        z[perm_r[i], 0], z[perm_r[i], 1] = q[2 * i], q[2 * i + 1]
    for j in range(nm):
        zx, zy = z[j, 0] / Ld[j], z[j, 1] / Ld[j]
        z[j, 0], z[j, 1] = zx, zy
        for t in range(Lp[j], Lp[j + 1]):
            r = Li[t]
            z[r, 0] -= Lx[t] * zx
            z[r, 1] -= Lx[t] * zy
    for j in range(nm - 1, -1, -1):
        zx, zy = z[j, 0] / Ud[j], z[j, 1] / Ud[j]
        z[j, 0], z[j, 1] = zx, zy
        for t in range(Up[j], Up[j + 1]):
            r = Ui[t]
            z[r, 0] -= Ux[t] * zx
            z[r, 1] -= Ux[t] * zy
    for i in range(nm):
        out[2 * i], out[2 * i + 1] = z[perm_c[i], 0], z[perm_c[i], 1]


@_jit
def _lbfgs_direction(g, Sh, Yh, rho, yHy, nh, lap, r, q, alpha, z):
    """r = H g by the two-loop recursion of ``shape_refit._lbfgs_direction`` (the first nh
    pairs of Sh, Yh, oldest first; initial inverse Hessian: the Laplacian solve, scaled)."""
    q[:] = g
    for i in range(nh - 1, -1, -1):
        alpha[i] = rho[i] * np.dot(Sh[i], q)
        q -= alpha[i] * Yh[i]
    _solve(q, r, lap, z)
    if nh:
        r *= (1.0 / rho[nh - 1]) / max(yHy[nh - 1], 1e-300)
    for i in range(nh):
        b = rho[i] * np.dot(Yh[i], r)
        r += (alpha[i] - b) * Sh[i]


@_jit
def descend(Y, T, mov, p, iterations, tol, check, stall, memory, best, lap, path):
    """The L-BFGS descent of ``shape_refit.refit_shape`` (same steps: Laplacian-preconditioned
    two-loop direction, safe step, Armijo halving, stops on tol / stall / a failed search) on
    the positions Y (k, 2) in place, only the vertices ``mov`` moving; the positions at every
    ``check`` steps where the smallest angle rose by ``stall`` over ``best`` go to ``path``
    (rows in order).  Returns the number of rows written (-1: F infinite at the start)."""
    k, m, nm = Y.shape[0], T.shape[0], mov.shape[0]
    nf = 2 * nm
    e0, e1, e2 = np.empty((m, 2)), np.empty((m, 2)), np.empty((m, 2))
    d0, d1, d2 = np.empty((m, 2)), np.empty((m, 2)), np.empty((m, 2))
    n0, n1, n2 = np.empty((m, 2)), np.empty((m, 2)), np.empty((m, 2))
    g, gn, D = np.empty((k, 2)), np.empty((k, 2)), np.zeros((k, 2))
    _edges(Y, T, e0, e1, e2)
    F = condition_of_edges(e0, e1, e2, T, p, g)
    if not np.isfinite(F):
        return -1
    Sh, Yh = np.zeros((memory, nf)), np.zeros((memory, nf))
    rho, yHy, alpha = np.zeros(memory), np.zeros(memory), np.zeros(memory)
    gm, d, r, q, yk, sk = np.empty(nf), np.empty(nf), np.empty(nf), np.empty(nf), np.empty(nf), np.empty(nf)
    z = np.empty((nm, 2))
    nh, npath = 0, 0
    for it in range(1, iterations + 1):
        for j in range(nm):
            gm[2 * j], gm[2 * j + 1] = g[mov[j], 0], g[mov[j], 1]
        _lbfgs_direction(gm, Sh, Yh, rho, yHy, nh, lap, r, q, alpha, z)
        d[:] = -r
        slope = np.dot(gm, d)
        if slope >= 0:
            nh = 0
            _solve(gm, r, lap, z)
            d[:] = -r
            slope = np.dot(gm, d)
            if slope >= 0:
                break
        for j in range(nm):
            D[mov[j], 0], D[mov[j], 1] = d[2 * j], d[2 * j + 1]
        _edges(D, T, d0, d1, d2)
        s = safe_step(e1, e2, d1, d2, 0.8)
        found = False
        Fn = np.inf
        while s > 1e-12:
            n0[:] = e0 + s * d0
            n1[:] = e1 + s * d1
            n2[:] = e2 + s * d2
            Fn = condition_of_edges(n0, n1, n2, T, p, gn)
            if Fn <= F + 1e-4 * s * slope:
                found = True
                break
            s *= 0.5
        if not found:
            break
        Y += s * D
        done = F - Fn < tol
        for j in range(nm):
            yk[2 * j], yk[2 * j + 1] = gn[mov[j], 0] - gm[2 * j], gn[mov[j], 1] - gm[2 * j + 1]
        sk[:] = s * d
        ys = np.dot(yk, sk)
        if ys > 1e-300:
            if nh == memory:
                for i in range(memory - 1):
                    Sh[i] = Sh[i + 1]
                    Yh[i] = Yh[i + 1]
                    rho[i] = rho[i + 1]
                    yHy[i] = yHy[i + 1]
                nh -= 1
            Sh[nh] = sk
            Yh[nh] = yk
            rho[nh] = 1.0 / ys
            _solve(yk, r, lap, z)
            yHy[nh] = np.dot(yk, r)
            nh += 1
        e0, n0 = n0, e0
        e1, n1 = n1, e1
        e2, n2 = n2, e2
        g, gn = gn, g
        F = Fn
        if done:
            break
        if it % check == 0:
            now = min_angle(Y, T)
            if now < best + stall:
                break
            best = now
            path[npath] = Y
            npath += 1
    return npath
