"""Distortion of the compatible maps, and a flip-free refit of the interior that lowers it.

The ARAP morph interpolates each triangle's map A_f = J_f (paper §2.1, eq. 1); the more the
compatible triangulation stretches triangles between the two shapes, the more the in-betweens
(and above all the extrapolations) have to shear.  The overlay places Steiner points by their
position on the circle, not by what keeps the maps close to rigid, so the interior of the target
is refitted here: the symmetric Dirichlet energy

    E(Q) = sum_f area_f (|J_f|^2 + |J_f^-1|^2),    J_f = D_f(Q) D_f(P)^-1,

(minimal, 4 per unit area, for rotations; infinite when a triangle degenerates) is lowered over
the interior vertices of Q with the boundary fixed, by Laplacian-preconditioned gradient steps
whose length is capped below the first step that would make a triangle's determinant vanish, so
no triangle ever inverts.  With an angle floor (``min_angle``) a step that would take a triangle of
Q below it is not taken; the free vertices of those triangles are held where they are and the step
is recomputed, so the smallest angle of Q never drops below the floor.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.linalg import splu

from .triangulate import signed_areas, triangle_angles

__all__ = ["refit_both", "refit_interior", "stretch", "symmetric_dirichlet"]


def _frames(X, T):
    """Edge matrices D_f = [x1 - x0, x2 - x0] (m, 2, 2), columns = edges."""
    return np.stack([X[T[:, 1]] - X[T[:, 0]], X[T[:, 2]] - X[T[:, 0]]], axis=2)


def _jacobians(P, Q, T):
    Dp = _frames(P, T)
    return _frames(Q, T) @ np.linalg.inv(Dp), Dp


def stretch(P, Q, T):
    """Per-triangle anisotropy of the map P -> Q: ratio of the singular values of J_f (>= 1),
    in closed form: the ratio is that of M = D_f(Q) adj(D_f(P)) (J_f times det D_f(P)), whose
    larger singular value is |(a + d, c - b)| / 2 + |(a - d, c + b)| / 2 for M = [[a, b], [c, d]]
    and whose smaller one is |det M| over the larger (no 2 x 2 inverse or SVD per triangle)."""
    Dp, Dq = _frames(P, T), _frames(Q, T)
    ux, uy, vx, vy = Dp[:, 0, 0], Dp[:, 1, 0], Dp[:, 0, 1], Dp[:, 1, 1]
    a = Dq[:, 0, 0] * vy - Dq[:, 0, 1] * uy
    b = Dq[:, 0, 1] * ux - Dq[:, 0, 0] * vx
    c = Dq[:, 1, 0] * vy - Dq[:, 1, 1] * uy
    d = Dq[:, 1, 1] * ux - Dq[:, 1, 0] * vx
    s1 = 0.5 * (np.hypot(a + d, c - b) + np.hypot(a - d, c + b))
    return s1 * s1 / np.maximum(np.abs(a * d - b * c), 1e-300)


def symmetric_dirichlet(P, Q, T, *, area=None):
    """Energy E(Q) (see the module docstring) per unit source area and its gradient (k, 2)
    with respect to the positions Q.  inf if a triangle is not positive in Q."""
    J, Dp = _jacobians(P, Q, T)
    A = 0.5 * np.abs(np.linalg.det(Dp)) if area is None else area
    d = np.linalg.det(J)
    if np.any(d <= 0):
        return np.inf, None
    f2 = (J ** 2).sum(axis=(1, 2))
    E = float((A * f2 * (1.0 + 1.0 / d ** 2)).sum() / A.sum())
    Jit = np.linalg.inv(J).transpose(0, 2, 1)
    dJ = 2.0 * J * (1.0 + 1.0 / d ** 2)[:, None, None] - (2.0 * f2 / d ** 2)[:, None, None] * Jit
    G = (A[:, None, None] * dJ) @ np.linalg.inv(Dp).transpose(0, 2, 1) / A.sum()   # dE/dD_f(Q)
    grad = np.zeros_like(Q)
    np.add.at(grad, T[:, 1], G[:, :, 0])
    np.add.at(grad, T[:, 2], G[:, :, 1])
    np.add.at(grad, T[:, 0], -G[:, :, 0] - G[:, :, 1])
    return E, grad


def _max_step(Q, dQ, T, frac=0.8):
    """Largest step s <= 1 such that every triangle keeps a positive determinant along Q + t dQ
    for t in [0, s / frac] (the smallest positive root of the quadratic det(t))."""
    q0, q1, q2 = Q[T[:, 0]], Q[T[:, 1]], Q[T[:, 2]]
    d0, d1, d2 = dQ[T[:, 0]], dQ[T[:, 1]], dQ[T[:, 2]]
    ux, uy, vx, vy = q1[:, 0] - q0[:, 0], q1[:, 1] - q0[:, 1], q2[:, 0] - q0[:, 0], q2[:, 1] - q0[:, 1]
    dux, duy, dvx, dvy = d1[:, 0] - d0[:, 0], d1[:, 1] - d0[:, 1], d2[:, 0] - d0[:, 0], d2[:, 1] - d0[:, 1]
    a = dux * dvy - dvx * duy
    b = ux * dvy + dux * vy - vx * duy - dvx * uy
    c = ux * vy - vx * uy
    return step_before_root(a, b, c, frac)


def step_before_root(a, b, c, frac):
    """min(1, frac * the smallest positive root over all triangles of a t^2 + b t + c), the
    quadratic area (or determinant) of each triangle along a linear move (inf: none)."""
    t = np.full(len(c), np.inf)
    lin = np.abs(a) < 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        tl = -c / b
        t[lin & (b < 0)] = tl[lin & (b < 0)]
        disc = b * b - 4 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        r1, r2 = (-b - sq) / (2 * a), (-b + sq) / (2 * a)
    quad = ~lin & (disc >= 0)
    for r in (r1, r2):
        ok = quad & (r > 0)
        t[ok] = np.minimum(t[ok], r[ok])
    return min(1.0, frac * float(t.min()))


def _laplacian(P, T, free):
    """Uniform graph Laplacian of the mesh restricted to the free vertices (SPD), factored."""
    e = np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    k = len(P)
    W = coo_matrix((np.ones(2 * len(e)), (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])),
                   shape=(k, k)).tocsr()
    W.data[:] = 1.0
    L = (coo_matrix((np.asarray(W.sum(axis=1)).ravel(), (np.arange(k), np.arange(k))), shape=(k, k))
         - W).tocsc()
    return splu(L[free][:, free].tocsc())


def refit_interior(P, Q, T, n_boundary, *, iterations=30, tol=1e-4, min_angle=None):
    """Lower the symmetric Dirichlet energy of the map P -> Q over the interior vertices of Q
    (index >= ``n_boundary``); every triangle stays positive in Q, and with ``min_angle``
    (radians) no triangle of Q goes below that angle.  Returns (Q, E_before, E_after)."""
    free = np.zeros(len(Q), dtype=bool)
    free[n_boundary:] = True
    Q = Q.copy()
    A = 0.5 * signed_areas(P, T)
    E, g = symmetric_dirichlet(P, Q, T, area=A)
    E0 = E
    if not free.any() or not np.isfinite(E):
        return Q, E0, E
    lu = _laplacian(P, T, free)
    scale = float(A.sum())
    for _ in range(iterations):
        d = np.zeros_like(Q)
        d[free] = -lu.solve(g[free]) * scale
        slope = float((g * d).sum())
        if slope >= 0:
            break
        s = _max_step(Q, d, T)
        while s > 1e-8:
            Qn = Q + s * d
            En, gn = symmetric_dirichlet(P, Qn, T, area=A)
            if En <= E + 1e-4 * s * slope:
                break
            s *= 0.5
        else:
            break
        if min_angle is not None:
            low = triangle_angles(Qn, T).min(axis=1) < min_angle
            if low.any():                       # hold the vertices of those triangles, recompute
                free[T[low].ravel()] = False
                if not free.any():
                    break
                lu = _laplacian(P, T, free)
                continue
        done = E - En < tol * E
        Q, E, g = Qn, En, gn
        if done:
            break
    return Q, E0, E


def refit_both(P, Q, T, n_boundary, *, iterations=30, keep_min_angle=True):
    """:func:`refit_interior` of Q for P -> Q, then of P for Q -> P.  ``keep_min_angle``: the
    floor is the smallest angle of the mesh in either shape before the refit, so it never drops.
    Returns (P, Q)."""
    floor = None
    if keep_min_angle:
        floor = min(triangle_angles(P, T).min(), triangle_angles(Q, T).min())
    Q, _, _ = refit_interior(P, Q, T, n_boundary, iterations=iterations, min_angle=floor)
    P, _, _ = refit_interior(Q, P, T, n_boundary, iterations=iterations, min_angle=floor)
    return P, Q
