"""The planar pipeline (paper §3.1): contour correspondence and compatible triangulations
of two simple polygons, so that the engine can morph the triangles.

Modules, in pipeline order: ``contours`` (validation, :class:`Outline`, ``match_contours``) with
``alignment`` (its dynamic programming); ``triangulate`` (ear clipping, constrained Delaunay);
``diagonals`` (chords shared by both polygons); ``overlay`` (the common refinement on the circle);
``boundary`` (boundary splitting); ``smoothing`` and ``refinement`` (compatible smoothing, splits,
collapses); ``distortion`` (stretch of the maps, symmetric Dirichlet refit); ``dense`` (densely
sampled outlines); ``compatible`` (the entry point and :class:`CompatibleOptions`);
``compatible_mesh`` (the result record and its validity check).  The default 2D morph:
``flip_free`` (in between) and ``extrapolation`` (outside [0, 1], rotations refitted).
"""
from .compatible import (
    CompatibleOptions,
    CompatibleTriangulation,
    TriangulationDefect,
    check_compatible,
    compatible_triangulation,
    compatible_triangulation_from_contours,
)
from .contours import (
    Outline,
    clean_polygon,
    find_self_intersection,
    match_contours,
    mirror_outline,
    resample_polygon,
)
from .extrapolation import ExtrapolatedMorph
from .flip_free import FlipFreeChoice, flip_free_interpolator
from .islands import CompatibleIslands, IslandInfo, compatible_islands
from .overlay import overlay_triangulations
from .planar_morph import PlanarMorph, PlaneFrame, plane_frame
from .triangulate import constrained_delaunay, ear_clipping, triangle_angles

__all__ = [
    "CompatibleIslands",
    "ExtrapolatedMorph",
    "FlipFreeChoice",
    "flip_free_interpolator",
    "IslandInfo",
    "compatible_islands",
    "CompatibleOptions",
    "CompatibleTriangulation",
    "Outline",
    "PlanarMorph",
    "PlaneFrame",
    "TriangulationDefect",
    "check_compatible",
    "clean_polygon",
    "compatible_triangulation",
    "compatible_triangulation_from_contours",
    "constrained_delaunay",
    "ear_clipping",
    "find_self_intersection",
    "match_contours",
    "mirror_outline",
    "overlay_triangulations",
    "plane_frame",
    "resample_polygon",
    "triangle_angles",
]
