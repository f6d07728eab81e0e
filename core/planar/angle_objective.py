"""A smooth stand-in for the smallest angle of a triangulation, for the joint refit of the
interior (:mod:`.shape_refit`; an addition to the paper's smoothing, §3.1, whose criterion is
"the overall minimum angle").

The cotangent of a corner falls monotonically from +inf to -inf as the angle opens from 0 to
180 deg, so the largest corner cotangent of a mesh is the cotangent of its smallest angle.  Its
smooth maximum over all 3m corners,

    G(X) = (1 / p) log sum_{t, k} exp(p cot theta_tk),    cot theta = (u . v) / (u x v)

(u, v the two edges leaving the corner), is minimised where the smallest angle is largest, up to
log(3m) / p.  The condition number of :func:`.shape_refit.soft_max_condition` is larger for a cap
(two small angles, one near 180 deg) than for a needle with a smaller angle (12-12-156 deg: 4.1,
85-85-9.5 deg: 3.5), so its descent keeps opening caps while the needles that hold the smallest
angle stay.  Measured on the final meshes of deer-4 -> deer-8 and lizzard-8 -> lizzard-9 (all
interior vertices free, at most 1000 steps), smallest angle of source / target: the condition
refit (p = 60) 8.3 / 10.0 and 9.2 / 8.7 deg, this one (p = 20) 9.4 / 11.4 and 10.7 / 9.6 deg.
"""
from __future__ import annotations

import numpy as np

__all__ = ["cotangents_of_edges", "soft_max_cotangent"]


def cotangents_of_edges(E, T, k, p):
    """G (see the module docstring) and its gradient (k, 2) over the k vertices, from the edges
    ``E`` = (x1 - x2, x2 - x0, x0 - x1) of the triangles ``T`` (the form of
    :func:`.shape_refit._edges`); (inf, None) if a triangle is not positive."""
    e0, e1, e2 = E
    A2 = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]      # twice the area, u x v at every corner
    if A2.min() <= 0:
        return np.inf, None
    U = -np.stack([e2, e0, e1])             # corner r: edge to the next vertex
    V = np.stack([e1, e2, e0])              # ... and to the previous one
    c = (U * V).sum(-1) / A2                # (3, m) cotangents
    top = c.max()
    w = np.exp(p * (c - top))
    z = w.sum()
    F = top + np.log(z) / p
    w = (w / z) / A2
    cc = c[..., None]
    # dc/du = (v - c dC/du) / C with dC/du = (v_y, -v_x); dc/dv = (u - c dC/dv) / C, dC/dv = (-u_y, u_x)
    du = (V + cc * np.stack([-V[..., 1], V[..., 0]], axis=-1)) * w[..., None]
    dv = (U + cc * np.stack([U[..., 1], -U[..., 0]], axis=-1)) * w[..., None]
    # vertex r of a triangle: its own corner moves both edges' start, corner r - 1 ends its u at
    # r, corner r + 1 ends its v at r
    G = -du - dv + np.roll(du, 1, axis=0) + np.roll(dv, -1, axis=0)
    idx = T.T.ravel()
    g = np.column_stack([np.bincount(idx, G[..., 0].ravel(), minlength=k),
                         np.bincount(idx, G[..., 1].ravel(), minlength=k)])
    return float(F), g


def soft_max_cotangent(X, T, p):
    """G(X) of the module docstring and its gradient (k, 2); (inf, None) if a triangle is not
    positive."""
    x0, x1, x2 = X[T[:, 0]], X[T[:, 1]], X[T[:, 2]]
    return cotangents_of_edges((x1 - x2, x2 - x0, x0 - x1), T, len(X), p)
