"""Compiling the 2D kernels before the first Morph Curves needs them.

The compiled kernels of the 2D pipeline (vertex smoothing, compatible flips, the joint refit's
descent, the few-crossing triangulation, the contour alignment), of the morph itself and of the
symmetric variant's per-frame factor (core.engine.blended_factor) go to the disk cache the first
time they run: with an empty cache (a first use after installing or updating) that is about 35 s
of CPU here, all inside the first Morph Curves.  The add-on runs
:func:`compile_kernels` in a background thread when it is enabled in a Blender session with a
window and :func:`needed` says the cache lacks them, so the first morph starts at once; later
sessions load the kernels from the cache (about 1.5 s) when a morph first needs them.
"""
from __future__ import annotations

import time

from ..engine import ARAPInterpolator, jit
from ..engine.blended_factor import SUPERNODAL_KERNEL
from .compatible import CompatibleOptions, compatible_triangulation
from .contours import match_contours
from .crossings import fewer_crossings
from .flip_free import flip_free_interpolator
from .shape_refit import refit_shape
from .triangulate import constrained_delaunay

__all__ = ["compile_kernels", "needed"]

#: a pair of small outlines ("U" -> "T") whose pipeline runs every kernel but the refit's and the
#: few-crossing triangulation's, which :func:`compile_kernels` calls on its result
_SOURCE = [[0, 0], [3, 0], [3, 4], [2, 4], [2, 1], [1, 1], [1, 4], [0, 4]]
_TARGET = [[1, 0], [2, 0], [2, 3], [3.5, 3], [3.5, 4], [-0.5, 4], [-0.5, 3], [1, 3]]


#: kernels that compile_kernels() compiles last of their modules: all in the cache, all there
_LAST = (("planar.shape_refit_kernel", "descend"), SUPERNODAL_KERNEL,
         ("engine.supernodal_kernels", "_make_passes.locals.back"))


def needed():
    """Does the disk cache lack the 2D kernels (no cache: nothing to prepare)?"""
    return jit.available() and jit.cache_enabled() and not all(jit.cached(*kernel) for kernel in _LAST)


def compile_kernels():
    """Compile (or load from the disk cache) every kernel Morph Curves runs, by the pipeline's
    own calls on small shapes, so with the same argument types as a real morph (nothing is
    compiled again then).  Returns the seconds spent."""
    t0 = time.perf_counter()
    a, b = match_contours(_SOURCE, _TARGET, compiled=True)
    ct = compatible_triangulation(a, b, options=CompatibleOptions(kernel="compiled"))
    refit_shape(ct.source_points, ct.triangles, ct.n_boundary, iterations=20, check=10, compiled=True)
    fewer_crossings(a, b, constrained_delaunay(a), constrained_delaunay(b), compiled=True)
    flip_free_interpolator(ct.source_points, ct.target_points, ct.triangles, kernel="compiled")
    ARAPInterpolator(ct.source_points, ct.target_points, ct.triangles, symmetric=True, stretch="log",
                     kernel="compiled", solver="supernodal").frames([0.25, 0.75])   # the frames' factor
    return time.perf_counter() - t0
