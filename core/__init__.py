"""ARAP Morph core: as-rigid-as-possible shape interpolation (Alexa, Cohen-Or, Levin 2000).

Pure numpy/scipy; no Blender import anywhere in this package, so it is usable and
testable outside Blender. The public API is re-exported here.
"""
# --- engine (paper §2) ---
from .interpolation import ARAPInterpolator  # noqa: F401
from .quality import (  # noqa: F401
    signed_volumes,
    flipped_simplices,
    count_flipped,
    rigidity_error,
    volume_ratio,
)

# --- 2D pipeline (paper §3.1) ---
from .contours import clean_polygon, find_self_intersection, match_contours, resample_polygon  # noqa: F401
from .triangulate import constrained_delaunay, ear_clipping, triangle_angles  # noqa: F401
from .overlay import overlay_triangulations  # noqa: F401
from .compatible import (  # noqa: F401
    CompatibleTriangulation,
    check_compatible,
    compatible_triangulation,
    compatible_triangulation_from_contours,
)

# --- 3D pipeline (paper §3.2) ---
from .volume_morph import VolumeMorph  # noqa: F401
from .tetra import TetMesh, tetrahedralize  # noqa: F401
from .mesh_checks import MorphReport  # noqa: F401
from .obj_io import read_obj, write_obj  # noqa: F401

# --- point-cache files (Blender extension, issue 5) ---
from .cache_formats import PC2Writer, read_pc2, write_pc2  # noqa: F401,E402
