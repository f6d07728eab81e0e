"""ARAP Morph core: as-rigid-as-possible shape interpolation (Alexa, Cohen-Or, Levin 2000).

Pure numpy/scipy; no Blender import anywhere in this package, so it is usable and
testable outside Blender. Four subpackages:

- ``engine``: the interpolation itself (paper §2), for triangles and tetrahedra;
- ``planar``: compatible triangulations of two outlines (paper §3.1);
- ``volume``: tetrahedral meshes for closed surfaces (paper §3.2);
- ``io``: OBJ meshes and PC2 point caches.

The public API is re-exported here, so ``from core import ARAPInterpolator`` works.
"""
from .engine import (
    ARAPInterpolator,
    ARAPSequence,
    count_flipped,
    flipped_simplices,
    rigidity_error,
    signed_volumes,
    volume_ratio,
)
from .engine.linear_blend import InBetweens, LinearBlend, even_inbetweens, measure_midpoints, place_inbetweens
from .io import PC2Writer, read_obj, read_pc2, write_obj, write_pc2
from .planar import (
    CompatibleTriangulation,
    PlanarMorph,
    PlaneFrame,
    check_compatible,
    clean_polygon,
    compatible_triangulation,
    compatible_triangulation_from_contours,
    constrained_delaunay,
    ear_clipping,
    find_self_intersection,
    match_contours,
    overlay_triangulations,
    plane_frame,
    resample_polygon,
    triangle_angles,
)
from .volume import MorphReport, TetMesh, VolumeMorph, VolumeSequence, tetrahedralize

#: Version of the numerics. Precompute caches are keyed on it, so a cache written by
#: another version of the engine or the pipelines is never reused.
__version__ = "0.2.0"

__all__ = [
    "ARAPInterpolator",
    "ARAPSequence",
    "CompatibleTriangulation",
    "InBetweens",
    "LinearBlend",
    "MorphReport",
    "PC2Writer",
    "PlanarMorph",
    "PlaneFrame",
    "TetMesh",
    "VolumeMorph",
    "VolumeSequence",
    "__version__",
    "check_compatible",
    "clean_polygon",
    "compatible_triangulation",
    "compatible_triangulation_from_contours",
    "constrained_delaunay",
    "count_flipped",
    "ear_clipping",
    "even_inbetweens",
    "find_self_intersection",
    "flipped_simplices",
    "match_contours",
    "measure_midpoints",
    "overlay_triangulations",
    "place_inbetweens",
    "plane_frame",
    "read_obj",
    "read_pc2",
    "resample_polygon",
    "rigidity_error",
    "signed_volumes",
    "tetrahedralize",
    "triangle_angles",
    "volume_ratio",
    "write_obj",
    "write_pc2",
]

# --- islands and holes: shapes made of several outlines (curve and text objects)
from .planar import CompatibleIslands, IslandInfo, compatible_islands  # noqa: E402

__all__ += ["CompatibleIslands", "IslandInfo", "compatible_islands"]

# --- the flip-free default of the 2D morph
from .planar import FlipFreeChoice, flip_free_interpolator  # noqa: E402

__all__ += ["FlipFreeChoice", "flip_free_interpolator"]
