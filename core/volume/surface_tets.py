"""Fast "surface" mode: one tetrahedron per surface triangle (beyond the paper).

Tetrahedralising the interior (paper §3.2) is the expensive part of the 3D pipeline.  For large
meshes we instead follow the construction of deformation transfer (Sumner & Popović, "Deformation
Transfer for Triangle Meshes", SIGGRAPH 2004, §3): every triangle ``(v1, v2, v3)`` gets a fourth
vertex offset along its normal,

    v4 = c + n / sqrt(|n|),   n = (v2 - v1) x (v3 - v1),  c = (v1 + v2 + v3) / 3,

so that ``|v4 - c| = sqrt(2 * area)`` scales like an edge length and the tetrahedron is positively
oriented.  :class:`core.VolumeMorph` uses by default the variant ``v4 = c + h n / |n|`` with one
height ``h`` = mean edge length of the source for every triangle of both meshes: the apex tets of
tiny triangles then keep a usable volume (the interpolator rejects near-zero volumes), the
energy weight (tet volume) is proportional to the triangle area, and the normal offset maps
rigidly from source to target.  The apex is built from the source triangle for the source tets and from the target
triangle for the target tets, and is an *extra unknown* of the ARAP interpolation (paper §2.2):
apex vertices are appended after the ``n`` surface vertices, and the morph returns the first ``n``
rows.  The interpolated local maps then carry the rotation of each triangle *and* of its normal.
"""
from __future__ import annotations

import numpy as np


def apex_points(points: np.ndarray, faces: np.ndarray, scale: float = 1.0,
                height: float | None = None) -> np.ndarray:
    """Apex of every triangle (zero offset for degenerate ones).

    ``height=None``: deformation-transfer apex ``c + scale * n / sqrt(|n|)`` (offset
    ``scale * sqrt(2 area)``).  Otherwise ``c + height * n / |n|``: a constant offset, so that the
    apex tets of tiny triangles do not become vanishingly small.
    """
    P = points[faces]
    n = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    ln = np.linalg.norm(n, axis=1)
    safe = np.where(ln > 0, ln, 1.0)
    if height is None:
        factor = np.where(ln > 0, scale / np.sqrt(safe), 0.0)
    else:
        factor = np.where(ln > 0, float(height) / safe, 0.0)
    return P.mean(axis=1) + n * factor[:, None]


def surface_tet_mesh(points: np.ndarray, faces: np.ndarray, keep: np.ndarray | None = None,
                     scale: float = 1.0, height: float | None = None):
    """Vertices ``(n + k, 3)`` (surface vertices then one apex per kept face) and tets ``(k, 4)``.

    ``keep`` selects the faces that get a tetrahedron (default: all).  Tet ``i`` is
    ``(f0, f1, f2, n + i)``, positively oriented for non-degenerate triangles.
    """
    F = np.asarray(faces, dtype=np.int64)
    if keep is not None:
        F = F[keep]
    n = points.shape[0]
    apex = apex_points(points, F, scale, height)
    tets = np.concatenate([F, (n + np.arange(F.shape[0]))[:, None]], axis=1)
    return np.concatenate([points, apex], axis=0), tets


def only_kept_tets(points: np.ndarray, tets: np.ndarray, keep: np.ndarray, n: int):
    """``surface_tet_mesh(..., keep)`` from the mesh of all faces (``points``, ``tets``, ``n`` surface
    vertices): the apexes of the kept faces, renumbered (an apex depends on its face only)."""
    if keep.all():
        return points, tets
    kept = tets[keep]
    return (np.concatenate([points[:n], points[kept[:, 3]]], axis=0),
            np.concatenate([kept[:, :3], (n + np.arange(kept.shape[0]))[:, None]], axis=1))
