"""Auto mode: the paper's tetrahedralised interior (§3.2) where the surface has one, Surface mode elsewhere.

§3.2 morphs the *interior* of a closed polyhedron.  An open sheet (a grid, a flag, cloth) has no
interior: fTetWild returns no tetrahedra, or a volume that misses thin parts (the elephant's ears),
whose surface vertices then hang far outside the tet mesh.  ``VolumeMorph(..., mode="auto")``
decides in two steps:

1. before tetrahedralising (:func:`first_choice`): an open surface, or no fTetWild on this
   platform, goes straight to Surface mode.  "Open" means that the holes are large: the caps that
   would close the boundary loops (their vector areas, :func:`hole_fraction`) cover more than
   :data:`MAX_HOLE_FRACTION` of the surface's area.  A sheet's single loop spans all of it; small
   holes (the open ends of a tube, a scan's gaps) are closed by fTetWild's winding-number filter,
   so such surfaces get Volume mode;
2. after tetrahedralising and embedding (:func:`outside_reason`): no tetrahedra, or more than
   :data:`MAX_OUTSIDE_FRACTION` of the surface vertices far outside the tet mesh, falls back to
   Surface mode.

:class:`ModeChoice` records the mode used and why, in one line for the user.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

#: Auto mode abandons Volume mode when more than this share of the surface vertices lie far
#: outside the tet mesh (fTetWild dropped a thin part; 5% of the elephant, 0 on closed solids).
MAX_OUTSIDE_FRACTION = 0.01
#: Auto mode tries Volume mode when the caps of the boundary loops cover at most this share of the
#: surface area (a tube with open ends of radius r and length h: about r / h).
MAX_HOLE_FRACTION = 0.25


class VolumeUnsuitable(ValueError):
    """Volume mode cannot morph this surface (no interior, or the tet mesh misses parts of it)."""


@dataclass
class ModeChoice:
    """The mode Auto picked ("volume" or "surface") and why."""

    mode: str
    reason: str

    def line(self) -> str:
        return f"Auto mode used {self.mode.capitalize()} mode: {self.reason}"

    def to_dict(self) -> dict:
        return {"mode": self.mode, "reason": self.reason}

    @classmethod
    def from_dict(cls, d: dict) -> "ModeChoice":
        return cls(str(d["mode"]), str(d["reason"]))


def boundary_edges(faces: np.ndarray) -> np.ndarray:
    """(b, 2) directed edges (as the faces run them) that belong to a single face."""
    half = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    _, inverse, counts = np.unique(np.sort(half, axis=1), axis=0, return_inverse=True, return_counts=True)
    return half[counts[inverse.ravel()] == 1]


def hole_fraction(vertices: np.ndarray, faces: np.ndarray) -> float:
    """Area of the caps that close the boundary loops / surface area.

    Each loop's cap is measured by its vector area ``|sum over its edges of a x b| / 2`` (exact for
    a planar loop, independent of the cap's apex); loops are the connected components of the
    boundary edges."""
    E = boundary_edges(faces)
    if len(E) == 0:
        return 0.0
    P = vertices
    area = 0.5 * float(np.linalg.norm(np.cross(P[faces[:, 1]] - P[faces[:, 0]], P[faces[:, 2]] - P[faces[:, 0]]),
                                      axis=1).sum())
    n = P.shape[0]
    graph = coo_matrix((np.ones(len(E)), (E[:, 0], E[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    loop = label[E[:, 0]]
    cross = 0.5 * np.cross(P[E[:, 0]], P[E[:, 1]])
    caps = np.stack([np.bincount(loop, cross[:, k], minlength=label.max() + 1) for k in range(3)], axis=1)
    return float(np.linalg.norm(caps, axis=1).sum() / area) if area > 0 else float("inf")


def first_choice(topology: dict, holes: float, volume_available: bool, unavailable_reason: str = "") -> ModeChoice:
    """The choice before any tetrahedralisation, from :func:`core.volume.mesh_checks.edge_topology`
    counts and :func:`hole_fraction`: Surface mode for an open surface or without fTetWild, else
    Volume mode (to be confirmed by :func:`outside_reason` once the tet mesh exists)."""
    n = topology["boundary_edges"]
    if n and holes > MAX_HOLE_FRACTION:
        return ModeChoice("surface", f"the surface is open ({n} boundary edges; closing it would take "
                                     f"{100 * holes:.0f}% of its area), so it has no interior to tetrahedralise")
    if not volume_available:
        why = f" ({unavailable_reason})" if unavailable_reason else ""
        return ModeChoice("surface", f"the tetrahedraliser (fTetWild) is not available here{why}")
    if n:
        return ModeChoice("volume", f"the surface is closed but for small holes ({n} boundary edges, "
                                    f"{100 * holes:.1f}% of its area), which the tetrahedraliser closes")
    return ModeChoice("volume", "the surface is closed")


def outside_reason(n_outside: int, n_vertices: int) -> str | None:
    """Why the tet mesh does not fit the surface (too many vertices far outside it), or None."""
    if n_outside > MAX_OUTSIDE_FRACTION * n_vertices:
        return (f"the tetrahedraliser left {n_outside} of {n_vertices} surface vertices far outside its "
                f"tet mesh (thin parts it dropped)")
    return None


def surface_mode_warnings(warnings: list[str]) -> list[str]:
    """The input warnings as they read in Surface mode, where nothing is tetrahedralised: an open
    surface is simply open (the tetrahedraliser's winding-number note applies to Volume mode only)."""
    return [w.split(" (the interior is closed by", 1)[0] if w.startswith("open surface:") else w
            for w in warnings]
