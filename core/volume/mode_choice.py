"""Auto mode: the paper's tetrahedralised interior (§3.2) where the surface has one, Surface mode elsewhere.

§3.2 morphs the *interior* of a closed polyhedron.  An open sheet (a grid, a flag, cloth) has no
interior: fTetWild returns no tetrahedra, or a volume that misses thin parts (the elephant's ears),
whose surface vertices then hang far outside the tet mesh.  ``VolumeMorph(..., mode="auto")``
decides in two steps:

1. before tetrahedralising (:func:`first_choice`): an open or non-manifold surface, or no fTetWild
   on this platform, goes straight to Surface mode;
2. after tetrahedralising and embedding (:func:`outside_reason`): no tetrahedra, or more than
   :data:`MAX_OUTSIDE_FRACTION` of the surface vertices far outside the tet mesh, falls back to
   Surface mode.

:class:`ModeChoice` records the mode used and why, in one line for the user.
"""
from __future__ import annotations

from dataclasses import dataclass

#: Auto mode abandons Volume mode when more than this share of the surface vertices lie far
#: outside the tet mesh (fTetWild dropped a thin part; 5% of the elephant, 0 on closed solids).
MAX_OUTSIDE_FRACTION = 0.01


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


def first_choice(topology: dict, volume_available: bool, unavailable_reason: str = "") -> ModeChoice:
    """The choice before any tetrahedralisation, from :func:`core.volume.mesh_checks.edge_topology`
    counts: Volume for a closed manifold surface, Surface for an open or non-manifold one."""
    if topology["boundary_edges"]:
        return ModeChoice("surface", f"the surface is open ({topology['boundary_edges']} boundary edges), "
                                     "so it has no interior to tetrahedralise")
    if topology["nonmanifold_edges"]:
        return ModeChoice("surface", f"the surface is non-manifold ({topology['nonmanifold_edges']} edges "
                                     "shared by more than two faces)")
    if not volume_available:
        why = f" ({unavailable_reason})" if unavailable_reason else ""
        return ModeChoice("surface", f"the tetrahedraliser (fTetWild) is not available here{why}")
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
