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

from .distortion import _laplacian, _max_step
from .triangulate import triangle_angles

__all__ = ["refit_shape", "soft_max_condition"]

_SQRT3_4 = 4.0 * np.sqrt(3.0)


def soft_max_condition(X, T, p):
    """F(X) of the module docstring and its gradient (k, 2); (inf, None) if a triangle is not
    positive."""
    x0, x1, x2 = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    e0, e1, e2 = x1 - x2, x2 - x0, x0 - x1            # the edge opposite each corner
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
    k = len(X)
    # per corner: d log kappa = dS / S - dA2 / A2; dS / dx = 2 (e_in - e_out), dA2 / dx = perp(opp)
    c, a = 2.0 * w / S, w / A2
    wx = np.concatenate([c * (e2[:, 0] - e1[:, 0]) - a * e0[:, 1], c * (e0[:, 0] - e2[:, 0]) - a * e1[:, 1],
                         c * (e1[:, 0] - e0[:, 0]) - a * e2[:, 1]])
    wy = np.concatenate([c * (e2[:, 1] - e1[:, 1]) + a * e0[:, 0], c * (e0[:, 1] - e2[:, 1]) + a * e1[:, 0],
                         c * (e1[:, 1] - e0[:, 1]) + a * e2[:, 0]])
    idx = T.T.ravel()
    g = np.column_stack([np.bincount(idx, wx, minlength=k), np.bincount(idx, wy, minlength=k)])
    return float(F), g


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


def _place(X, verts, Y):
    out = X.copy()
    out[verts] = Y
    return out


def refit_shape(X, T, n_boundary, *, movable=None, p=60.0, iterations=1000, tol=1e-7, check=100, path=None):
    """Lower F (see the module docstring) over the interior vertices of X (index >=
    ``n_boundary``; only those flagged in ``movable``, a bool mask, if given) on the triangles
    around them; every triangle stays positive.  Stops after ``iterations`` L-BFGS steps, when F
    falls by less than ``tol`` in a step, or when the smallest angle of those triangles has not
    risen by 0.01 degrees over the last ``check`` steps.  Returns (X, smallest angle of the
    changed triangles before, after) in radians; X is returned unchanged unless that angle rose,
    so the smallest angle of the mesh never drops.  ``path`` (a list, optional) receives the
    positions (whole mesh) at every ``check`` steps where that angle was above its start, in
    order, the returned positions last."""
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
    F, g = soft_max_condition(Y, sub, p)
    if not np.isfinite(F):
        return X, before, before
    lu = _laplacian(Y, sub, mov)
    hist = []                                   # L-BFGS pairs of the free coordinates (flat)
    best = before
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
        s = _max_step(Y, D, sub)
        while s > 1e-12:
            Yn = Y + s * D
            Fn, gn = soft_max_condition(Yn, sub, p)
            if Fn <= F + 1e-4 * s * slope:
                break
            s *= 0.5
        else:
            break
        done = F - Fn < tol
        sk, yk = s * d, gn[mov].ravel() - gm
        ys = float(yk @ sk)
        if ys > 1e-300:
            hist.append((sk, yk, 1.0 / ys, float(yk @ lu.solve(yk.reshape(-1, 2)).ravel())))
            if len(hist) > _MEMORY:
                hist.pop(0)
        Y, F, g = Yn, Fn, gn
        if done:
            break
        if it % check == 0:
            now = float(triangle_angles(Y, sub).min())
            if now < best + _STALL:
                break
            best = now
            if path is not None:
                path.append(_place(X, verts, Y))
    after = float(triangle_angles(Y, sub).min())
    if after > before:
        out = _place(X, verts, Y)
        if path is not None:
            path.append(out)
        return out, before, after
    return X, before, before
