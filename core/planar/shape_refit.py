"""Joint refit of all interior vertices of one shape towards its worst triangles (an addition to
the paper's smoothing, §3.1).

The compatible smoothing (:mod:`.smoothing`) moves one vertex at a time and takes a move only if
the smallest angle around that vertex rises: where two neighbouring vertices both hold the worst
angle, neither can move alone and the smoothing stops.  Here every interior vertex of one shape
moves at once, down the gradient of a smooth maximum of the triangles' condition numbers

    F(X) = (1 / p) log sum_t kappa_t^p,    kappa_t = (l_0^2 + l_1^2 + l_2^2) / (4 sqrt(3) A_t)

(kappa = 1 for an equilateral triangle, infinite for a degenerate one; for large p, F is close
to the largest kappa, the worst triangle).  The steps are preconditioned by the graph Laplacian
of the mesh, capped below the first step at which a triangle would degenerate (so none ever
inverts), with an Armijo backtracking line search.  The two shapes share only the connectivity,
so each is refitted on its own, boundary vertices fixed.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..engine import jit
from .angle_objective import cotangents_of_edges
from .distortion import _laplacian, step_before_root
from .triangulate import triangle_angles

__all__ = ["refit_shape", "soft_max_condition"]

_SQRT3_4 = 4.0 * np.sqrt(3.0)


def _edges(X, T):
    """The edges (m, 2) opposite each corner of the triangles: x1 - x2, x2 - x0, x0 - x1."""
    x0, x1, x2 = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    return x1 - x2, x2 - x0, x0 - x1


def _condition_of_edges(E, T, k, p):
    """F and its gradient (k, 2) from the edges ``E`` of :func:`_edges` (k vertices)."""
    e0, e1, e2 = E
    S = (e0 ** 2).sum(1) + (e1 ** 2).sum(1) + (e2 ** 2).sum(1)
    A2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]     # twice the area: (x1 - x0) x (x2 - x0)
    if A2.min() <= 0:
        return np.inf, None
    lk = np.log(S / (0.5 * _SQRT3_4 * A2))
    top = lk.max()
    w = np.exp(p * (lk - top))
    z = w.sum()
    w /= z
    F = top + np.log(z) / p
    # per corner: d log kappa = dS / S - dA2 / A2; dS / dx = 2 (e_in - e_out), dA2 / dx = perp(opp)
    c, a = 2.0 * w / S, w / A2
    wx = np.concatenate([c * (e2[:, 0] - e1[:, 0]) - a * e0[:, 1], c * (e0[:, 0] - e2[:, 0]) - a * e1[:, 1],
                         c * (e1[:, 0] - e0[:, 0]) - a * e2[:, 1]])
    wy = np.concatenate([c * (e2[:, 1] - e1[:, 1]) + a * e0[:, 0], c * (e0[:, 1] - e2[:, 1]) + a * e1[:, 0],
                         c * (e1[:, 1] - e0[:, 1]) + a * e2[:, 0]])
    idx = T.T.ravel()
    g = np.column_stack([np.bincount(idx, wx, minlength=k), np.bincount(idx, wy, minlength=k)])
    return float(F), g


def soft_max_condition(X, T, p):
    """F(X) of the module docstring and its gradient (k, 2); (inf, None) if a triangle is not
    positive."""
    return _condition_of_edges(_edges(X, T), T, len(X), p)


def _safe_step(E, dE, frac=0.8):
    """Largest step s <= 1 such that every triangle with edges ``E`` keeps a positive area along
    E + t dE for t in [0, s / frac] (the smallest positive root of the quadratic area(t); the
    edges move linearly with the positions)."""
    _, v, w = E
    _, dv, dw = dE
    a = dv[:, 0] * dw[:, 1] - dv[:, 1] * dw[:, 0]
    b = v[:, 0] * dw[:, 1] + dv[:, 0] * w[:, 1] - v[:, 1] * dw[:, 0] - dv[:, 1] * w[:, 0]
    c = v[:, 0] * w[:, 1] - v[:, 1] * w[:, 0]
    return step_before_root(a, b, c, frac)


_MEMORY = 8      # L-BFGS pairs kept
_STALL = np.radians(0.01)   # least rise of the smallest angle per check interval


def _lbfgs_direction(g, hist, lu):
    """H g by the L-BFGS two-loop recursion (flat vectors), the initial inverse Hessian being the
    inverse graph Laplacian ``lu`` (factored, on (k, 2) columns) scaled by the newest pair;
    ``hist`` holds (s, y, 1 / y.s, y.L^-1 y) per pair."""
    q = g.copy()
    alpha = []
    for sk, yk, rho, _ in reversed(hist):
        a = rho * float(sk @ q)
        alpha.append(a)
        q -= a * yk
    r = lu.solve(q.reshape(-1, 2)).ravel()
    if hist:
        _, _, rho, yHy = hist[-1]
        r *= (1.0 / rho) / max(yHy, 1e-300)
    for (sk, yk, rho, _), a in zip(hist, reversed(alpha)):
        b = rho * float(yk @ r)
        r += (a - b) * sk
    return r


def _lu_factors(lu):
    """The factors of a SuperLU object as the compiled solve takes them (Pr A Pc = L U):
    strictly lower L and strictly upper U (CSC arrays), their diagonals, perm_r, perm_c."""
    L, U = lu.L.tocsc(), lu.U.tocsc()
    out = []
    for M, part in ((L, sp.tril(L, -1)), (U, sp.triu(U, 1))):
        part = part.tocsc()
        out += [part.indptr.astype(np.int64), part.indices.astype(np.int64), part.data, M.diagonal()]
    return tuple(out) + (lu.perm_r.astype(np.int64), lu.perm_c.astype(np.int64))


#: what a refit may lower: name -> (F and its gradient from the edges, as _condition_of_edges)
_OBJECTIVES = {"condition": _condition_of_edges, "angle": cotangents_of_edges}


def _descend(Y, sub, mov, lu, p, iterations, tol, check, best, measure=_condition_of_edges):
    """The L-BFGS descent of :func:`refit_shape` from Y (k, 2) on the triangles ``sub``, the
    vertices flagged in ``mov`` moving, lowering ``measure`` (one of _OBJECTIVES).  Returns (Y,
    the positions at the checks where the smallest angle rose), or None if F is infinite at the
    start."""
    k = len(Y)
    E = _edges(Y, sub)
    F, g = measure(E, sub, k, p)
    if not np.isfinite(F):
        return None
    hist = []                                   # L-BFGS pairs of the free coordinates (flat)
    path = []
    for it in range(1, iterations + 1):
        gm = g[mov].ravel()
        d = -_lbfgs_direction(gm, hist, lu)
        slope = float(gm @ d)
        if slope >= 0:
            hist.clear()
            d = -lu.solve(g[mov]).ravel()
            slope = float(gm @ d)
            if slope >= 0:
                break
        D = np.zeros_like(Y)
        D[mov] = d.reshape(-1, 2)
        dE = _edges(D, sub)
        s = _safe_step(E, dE)
        while s > 1e-12:
            En = tuple(e + s * de for e, de in zip(E, dE))
            Fn, gn = measure(En, sub, k, p)
            if Fn <= F + 1e-4 * s * slope:
                break
            s *= 0.5
        else:
            break
        Yn = Y + s * D
        done = F - Fn < tol
        sk, yk = s * d, gn[mov].ravel() - gm
        ys = float(yk @ sk)
        if ys > 1e-300:
            hist.append((sk, yk, 1.0 / ys, float(yk @ lu.solve(yk.reshape(-1, 2)).ravel())))
            if len(hist) > _MEMORY:
                hist.pop(0)
        Y, E, F, g = Yn, En, Fn, gn
        if done:
            break
        if it % check == 0:
            now = float(triangle_angles(Y, sub).min())
            if now < best + _STALL:
                break
            best = now
            path.append(Y)
    return Y, path


def _descend_compiled(Y, sub, mov, lu, p, iterations, tol, check, best):
    """:func:`_descend` by the compiled kernel (:func:`.shape_refit_kernel.descend`; the same
    steps to round-off)."""
    kern = jit.kernels("planar.shape_refit_kernel")
    Y = np.array(Y, dtype=float)
    rows = np.empty((max(iterations // check, 0), len(Y), 2))
    n = kern.descend(Y, np.ascontiguousarray(sub, dtype=np.int64), np.nonzero(mov)[0].astype(np.int64),
                     float(p), int(iterations), float(tol), int(check), float(_STALL), _MEMORY, float(best),
                     _lu_factors(lu), rows)
    return None if n < 0 else (Y, list(rows[:n]))


def _place(X, verts, Y):
    out = X.copy()
    out[verts] = Y
    return out


def refit_shape(X, T, n_boundary, *, movable=None, p=60.0, iterations=1000, tol=1e-7, check=100, path=None,
                objective="condition", compiled=False):
    """Lower F (see the module docstring; with ``objective="angle"`` the smooth maximum of the
    corner cotangents of :mod:`.angle_objective` instead, which follows the smallest angle) over
    the interior vertices of X (index >=
    ``n_boundary``; only those flagged in ``movable``, a bool mask, if given) on the triangles
    around them; every triangle stays positive.  Stops after ``iterations`` L-BFGS steps, when F
    falls by less than ``tol`` in a step, or when the smallest angle of those triangles has not
    risen by 0.01 degrees over the last ``check`` steps.  Returns (X, smallest angle of the
    changed triangles before, after) in radians; X is returned unchanged unless that angle rose,
    so the smallest angle of the mesh never drops.  ``path`` (a list, optional) receives the
    positions (whole mesh) at every ``check`` steps where that angle was above its start, in
    order, the returned positions last.  ``compiled``: the descent of the "condition" objective
    by the compiled kernel (:mod:`.shape_refit_kernel`; the same steps to round-off; the "angle"
    objective always descends with numpy)."""
    free = np.zeros(len(X), dtype=bool)
    free[n_boundary:] = True
    if movable is not None:
        free &= movable
    tri = np.nonzero(free[T].any(axis=1))[0]
    if len(tri) == 0:
        return X, np.inf, np.inf
    verts, sub = np.unique(T[tri], return_inverse=True)
    sub = sub.reshape(-1, 3)
    Y, mov = X[verts].copy(), free[verts]
    before = float(triangle_angles(Y, sub).min())
    lu = _laplacian(Y, sub, mov)
    if compiled and objective == "condition":
        res = _descend_compiled(Y, sub, mov, lu, p, iterations, tol, check, before)
    else:
        res = _descend(Y, sub, mov, lu, p, iterations, tol, check, before, _OBJECTIVES[objective])
    if res is None:
        return X, before, before
    Y, snapshots = res
    if path is not None:
        path += [_place(X, verts, S) for S in snapshots]
    after = float(triangle_angles(Y, sub).min())
    if after > before:
        out = _place(X, verts, Y)
        if path is not None:
            path.append(out)
        return out, before, after
    return X, before, before
