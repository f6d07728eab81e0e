"""The planar pipeline (paper §3.1): contour correspondence and compatible triangulations
of two simple polygons, so that the engine can morph the triangles."""
from .compatible import (
    CompatibleTriangulation,
    check_compatible,
    compatible_triangulation,
    compatible_triangulation_from_contours,
)
from .contours import clean_polygon, find_self_intersection, match_contours, resample_polygon
from .overlay import overlay_triangulations
from .triangulate import constrained_delaunay, ear_clipping, triangle_angles

__all__ = [
    "CompatibleTriangulation",
    "check_compatible",
    "clean_polygon",
    "compatible_triangulation",
    "compatible_triangulation_from_contours",
    "constrained_delaunay",
    "ear_clipping",
    "find_self_intersection",
    "match_contours",
    "overlay_triangulations",
    "resample_polygon",
    "triangle_angles",
]

# --- islands and holes: several outlines per shape (new modules; imported last, they use the names above)
from .islands import CompatibleIslands, IslandInfo, compatible_islands  # noqa: E402

__all__ += ["CompatibleIslands", "IslandInfo", "compatible_islands"]
