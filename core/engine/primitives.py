"""Structured simplicial meshes for tests, benchmarks and demos: triangle grids and tetrahedral boxes.

Every simplex is positively oriented (signed area/volume > 0).
"""
import numpy as np

__all__ = ["triangle_grid", "tetra_box", "bend", "twist"]


def triangle_grid(nx, ny, width=1.0, height=1.0):
    """Rectangle [0, width] x [0, height] with nx x ny vertices, two CCW triangles per cell.

    Returns (points (nx*ny, 2), triangles (2 (nx-1)(ny-1), 3)).
    """
    if nx < 2 or ny < 2:
        raise ValueError(f"triangle_grid needs at least 2 x 2 vertices, got {nx} x {ny}")
    x, y = np.meshgrid(np.linspace(0, width, nx), np.linspace(0, height, ny), indexing="ij")
    pts = np.c_[x.ravel(), y.ravel()]
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    tris = np.concatenate([np.c_[a, b, c], np.c_[a, c, d]])
    return pts, tris


# Kuhn subdivision of the unit cube into 6 tetrahedra along the main diagonal 0-7;
# corner k has offset ((k >> 0) & 1, (k >> 1) & 1, (k >> 2) & 1).
_KUHN = np.array([[0, 1, 3, 7], [0, 3, 2, 7], [0, 2, 6, 7], [0, 6, 4, 7], [0, 4, 5, 7], [0, 5, 1, 7]])


def tetra_box(nx, ny, nz, size=(1.0, 1.0, 1.0)):
    """Box [0, sx] x [0, sy] x [0, sz] with nx x ny x nz vertices, 6 tetrahedra per cell (conforming).

    Returns (points (nx*ny*nz, 3), tets (6 (nx-1)(ny-1)(nz-1), 4)), all positively oriented.
    """
    if min(nx, ny, nz) < 2:
        raise ValueError(f"tetra_box needs at least 2 vertices per axis, got {nx} x {ny} x {nz}")
    g = np.meshgrid(*(np.linspace(0, s, k) for s, k in zip(size, (nx, ny, nz))), indexing="ij")
    pts = np.stack([c.ravel() for c in g], axis=1)
    idx = np.arange(nx * ny * nz).reshape(nx, ny, nz)
    corners = np.stack(
        [idx[(k & 1) : nx - 1 + (k & 1),
             (k >> 1 & 1) : ny - 1 + (k >> 1 & 1),
             (k >> 2 & 1) : nz - 1 + (k >> 2 & 1)].ravel()
         for k in range(8)],
        axis=1,
    )
    tets = corners[:, _KUHN].reshape(-1, 4)
    # orient positively
    e = pts[tets[:, 1:]] - pts[tets[:, :1]]
    neg = np.einsum("ij,ij->i", e[:, 0], np.cross(e[:, 1], e[:, 2])) < 0
    tets[neg] = tets[neg][:, [0, 2, 1, 3]]
    return pts, tets


def bend(points, angle, length=None):
    """Bend a shape lying along +x (from x = 0 to x = length) around a circle by `angle` radians.

    The line y = 0 (2D) or the x axis (3D) keeps its length; 2D bends towards +y,
    3D bends in the x-y plane. Returns new points.
    """
    p = np.asarray(points, dtype=np.float64)
    length = float(np.ptp(p[:, 0])) if length is None else float(length)
    if angle == 0:
        return p.copy()
    rad = length / angle
    phi = p[:, 0] / length * angle
    out = p.copy()
    out[:, 0] = (rad - p[:, 1]) * np.sin(phi)
    out[:, 1] = rad - (rad - p[:, 1]) * np.cos(phi)
    return out


def twist(points, angle, length=None):
    """Twist a 3D shape lying along +x about the x axis, linearly from 0 to `angle` radians."""
    p = np.asarray(points, dtype=np.float64)
    length = float(np.ptp(p[:, 0])) if length is None else float(length)
    phi = p[:, 0] / length * angle
    c, s = np.cos(phi), np.sin(phi)
    out = p.copy()
    out[:, 1] = c * p[:, 1] - s * p[:, 2]
    out[:, 2] = s * p[:, 1] + c * p[:, 2]
    return out
