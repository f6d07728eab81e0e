"""Small measures of polygons and triangle meshes used by the island pipeline (vectorised)."""
from __future__ import annotations

import numpy as np

__all__ = ["polygon_area", "triangle_areas", "min_triangle_angle", "boundary_edges"]


def polygon_area(p):
    """Signed area of a closed polygon (n, 2), positive when counter-clockwise (shoelace)."""
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def triangle_areas(P, T):
    """Signed area of every triangle T (m, 3) of points P (k, 2)."""
    a, b, c = P[T[:, 0]], P[T[:, 1]], P[T[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def min_triangle_angle(P, T):
    """Smallest interior angle (degrees) over the triangles T of points P."""
    X = P[T]
    u = np.roll(X, -1, axis=1) - X
    v = np.roll(X, 1, axis=1) - X
    ang = np.arctan2(np.abs(u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]), (u * v).sum(-1))
    return float(np.degrees(ang.min())) if len(T) else 180.0


def boundary_edges(T):
    """(b, 2) directed edges (u, v) of triangles T that no other triangle shares (in either
    direction); for counter-clockwise triangles the mesh lies on the left of each."""
    e = np.stack([T, np.roll(T, -1, axis=1)], axis=2).reshape(-1, 2)
    key = np.sort(e, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return e[cnt[inv.ravel()] == 1]
