"""Compatible triangulations of two matched polygons (paper §3.1): the entry point.

Pipeline (:func:`compatible_triangulation`):

1. initial triangulation of each polygon, constrained Delaunay by default ("we apply Delaunay
   triangulations as the initial triangulation"), ear clipping for the Fig. 7 comparison;
   by default with common diagonals (chords of the two CDTs valid in both polygons) used as
   constraints in both, which removes their crossings from the overlay (an addition in the
   spirit of "similar regions in the shapes will result in similar triangulations"), see
   :mod:`.diagonals`, and where they still cross a lot, re-chosen to cross little, see
   :mod:`.crossings`;
2. overlay on the unit circle (Aronov-Seidel-Souvaine), see :mod:`.overlay`;
3. compatible mesh smoothing, see :mod:`.smoothing`;
4. edge splitting: "split long edges to avoid long skinny triangles ... After each edge split, the
   triangulations are smoothed" (Fig. 8, third row), see :mod:`.refinement`.

Densely sampled outlines take the route of :mod:`.dense`.  Every operation keeps every triangle
positively oriented in both shapes and only moves interior vertices, so the boundary (vertices
0..n-1, in order) and the polygon areas are preserved exactly.
"""
from __future__ import annotations

import dataclasses
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..engine import ARAPInterpolator, jit
from .boundary import fan_split_boundary, split_boundary
from .boundary_grading import graded_split_boundary
from .compatible_mesh import CompatibleTriangulation, check_compatible, min_angles, near_vertices
from .contours import find_self_intersection, match_contours, signed_area
from .crossings import crossing_count, fewer_crossings
from .dense import dense_triangulation, resample_matched
from .diagonals import common_diagonals, triangulate_with_chords
from .distortion import refit_interior, stretch
from .overlay import overlay_triangulations
from .refinement import collapse_bad_vertices, split_long_edges
from .repair import repair_bad_triangles
from .shape_refit import refit_shape
from .smoothing import smooth_compatible
from .triangulate import constrained_delaunay, ear_clipping, signed_areas

__all__ = [
    "CompatibleOptions",
    "CompatibleTriangulation",
    "TriangulationDefect",
    "check_compatible",
    "compatible_triangulation",
    "compatible_triangulation_from_contours",
]


@dataclass(frozen=True)
class CompatibleOptions:
    """Tuning of :func:`compatible_triangulation` (each field can also be passed as a keyword).

    smooth : bool
        Compatible mesh smoothing (vertex moves + simultaneous flips) after the overlay and after
        every split batch.
    method : "delaunay" | "ear"
        Initial triangulation (Fig. 7).
    share_diagonals : bool
        Default True: chords of either Delaunay triangulation that are diagonals of both
        polygons (and not at a sliver angle to the boundary) become common constraints of both
        initial triangulations, so the overlay does not cut them (far fewer Steiner points, see
        :func:`.diagonals.common_diagonals`).  False = the paper's plain scheme (independent
        constrained Delaunay triangulations).
    min_angle : float or None
        Quality target (degrees) of an extra splitting stage after the length splits: the
        longest edge of a triangle with a smaller angle in either shape is split (if interior),
        up to ``quality_rounds`` rounds, each followed by smoothing; the stage is kept only if it
        raises the overall minimum angle.  None: length criterion only.
    max_vertices : int, optional
        Cap on the vertex count during splitting: default n + 4.5 n (so that the repair's few
        additions keep the Steiner points under 5 per boundary vertex) or 600 vertices for
        outlines with few vertices, whichever is larger.  On the most anisotropic real pairs the
        splitting otherwise adds 6-7 Steiner points per boundary vertex without raising the
        minimum angle (measured: capped lower, same or higher angle).
    collapse : bool
        After smoothing, merge interior vertices of bad triangles into a neighbour when that is
        valid in both shapes and raises the minimum angle (:func:`.refinement.collapse_bad_vertices`).
    graded : bool
        Default True: the bound is also graded from the boundary,
        ``min(max_edge, 2 * h_b + 0.5 * d)`` with h_b the local boundary edge length at the
        nearest boundary vertex and d the distance to it (in each shape), so fans onto short
        boundary edges get refined.  False: the uniform bound of Fig. 8.
    detail : float
        Default size bound: ``max_edge = sqrt(area_source) / detail`` (edges per square root of
        the area, whatever the vertex count of the outlines).
    refit : bool
        Default False: before splitting, lower the distortion of the map between the shapes by
        a flip-free symmetric Dirichlet refit of the interior (:mod:`.distortion`), target then
        source.  Measured on the real pairs it lowers the median stretch but costs minimum angle
        on some of them, hence off.
    split_boundary : bool
        Default True: boundary edges longer than the size bound are cut (:mod:`.boundary`);
        False keeps exactly the input vertices on the boundary.
    grade_boundary : bool or None
        True: the boundary splitting follows in each shape the graded size bound of the
        interior (``graded``) from its short boundary edges (:mod:`.boundary_grading`; the
        pieces of an edge then sit at different fractions in the two shapes, so the length
        ratio between the shapes is graded across a vertex too).  Only with ``repair_boundary``
        (the split of an edge then depends on its neighbours: pieces sharing a cut edge must
        not) and not for dense outlines.  False: equal parts at the same fractions
        (:mod:`.boundary`).  Default None: True with the compiled smoothing, False with the
        numpy one (measured on the 57 real pairs, numpy path: >= 10 deg on 53 -> 55 pairs, but
        deer-4 -> deer-8 then takes 5.7 s instead of 3.5 s, over the 5 s per pair).
    repair_angle : float or None
        Default 10: after the length splits, triangles below this angle (degrees, either shape)
        get compatible splits (or collapses) of an edge at their smallest corner, each kept only
        if it raises the smallest angle around it in both shapes (:mod:`.repair`).  None: off.
    repair_trials : int
        Most moves the repair tries per 100 boundary vertices and round (default 30).
    repair_rounds : int
        Default 2: rounds of the repair, the mesh smoothed between them.
    shape_refit : bool
        Default True: between repair rounds, the interior vertices of each shape around the
        triangles still below ``repair_angle`` are moved all at once towards the worst triangles
        (:mod:`.shape_refit`), kept only if the smallest angle rises; this frees the vertices
        the one-at-a-time smoothing holds, and only if no in-between of the flip-free default morph
        flips more (see :func:`_refit_shapes`; measured on the 57 real pairs, with the few-crossing
        step: >= 10 deg on 51 -> 52 pairs on both smoothing paths; letting a one-directional
        morph that flips already flip more where the symmetric one flips none: beetle-8 ->
        beetle-11 reaches 10 deg on both).  Runs only where the
        repair has not reached its target.
    polish : bool
        Default True: where the repair rounds leave the mesh a near miss (less than
        ``_NEAR_MISS`` degrees below ``repair_angle``; with the compiled smoothing less than
        ``_POLISH_BAND``), a last joint refit towards the smallest angle and smoothing
        (:func:`_repair`; with ``shape_refit``).
    repair_boundary : bool
        Default True: the repair may also insert boundary vertices (collinear, at the same
        fraction of a boundary edge in both shapes, like the boundary splitting; not with
        ``split_boundary=False``).  False keeps the boundary as split by the size bound (pieces
        sharing a cut edge must).
    seed : int
        Seed of the random independent sets used by the smoothing.
    restarts : int or None
        Where the result is a near miss (:func:`_near_miss`), the pipeline is run again with
        other seeds, up to this many times, and the mesh with the larger smallest angle is kept
        (the smoothing and the repair are randomised; a near miss often clears the target with
        another draw).  Pairs further below (sharp outline corners) are not retried.
        Default None: 1 with the compiled smoothing, 0 with the numpy one (whose pipeline takes
        2-4 s on the pairs that miss, so a second run would break the 5 s per pair).
    few_crossings : float or None
        Default 1.5: when the two initial triangulations cross more than this many times per
        boundary vertex (each crossing is an overlay Steiner point), both are re-chosen to cross
        little (:mod:`.crossings`; 5-10x fewer on the real pairs where it triggers).  None: keep
        them (the paper's scheme).  The coarse build of dense outlines keeps them.
    coarsen : bool or None
        Build the interior from a coarse boundary (:mod:`.dense`); default: above 300 boundary
        vertices.
    kernel : "auto" | "compiled" | "numpy"
        Vertex smoothing by the compiled kernel (:mod:`.smoothing_kernel`, one vertex at a time)
        or the vectorised numpy path (independent sets).  "auto": compiled when a disk cache of
        compiled kernels is configured (the add-on does; compiling costs a few seconds once) or
        from ``_COMPILE_BOUNDARY`` boundary vertices, if numba is installed.
    """
    smooth: bool = True
    method: str = "delaunay"
    share_diagonals: bool = True
    min_angle: float | None = None
    max_vertices: int | None = None
    collapse: bool = False
    quality_rounds: int = 20
    graded: bool = True
    detail: float = 8.0
    split_boundary: bool = True
    grade_boundary: bool | None = None
    refit: bool = False
    repair_angle: float | None = 10.0
    repair_trials: int = 30
    repair_rounds: int = 2
    repair_boundary: bool = True
    seed: int = 0
    restarts: int | None = None
    few_crossings: float | None = 1.5
    shape_refit: bool = True
    polish: bool = True
    coarsen: bool | None = None
    kernel: str = "auto"


def _options(options, tuning):
    opts = CompatibleOptions() if options is None else options
    unknown = sorted(set(tuning) - {f.name for f in dataclasses.fields(CompatibleOptions)})
    if unknown:
        raise TypeError(f"compatible_triangulation: unknown option(s) {', '.join(unknown)}")
    opts = dataclasses.replace(opts, **tuning) if tuning else opts
    if opts.method not in ("delaunay", "ear"):
        raise ValueError(f"unknown method {opts.method!r}")
    if opts.kernel not in jit.KERNELS:
        raise ValueError(f"unknown kernel {opts.kernel!r} (one of {', '.join(jit.KERNELS)})")
    return opts


_COMPILE_BOUNDARY = 1000   # boundary vertices from which "auto" compiles the smoothing without a disk cache


def _compiled(opts, n):
    """Use the compiled smoothing kernel for a polygon pair of n boundary vertices?"""
    if opts.kernel == "auto":
        return jit.worth_compiling(n, _COMPILE_BOUNDARY)
    return opts.kernel == "compiled"


def uses_compiled(options, n):
    """Do the compiled kernels run for a polygon pair of n boundary vertices under ``options``
    (a CompatibleOptions or None: the defaults)?"""
    return _compiled(options or CompatibleOptions(), n)


def _prepare_matched(a, b, names):
    """Validated float copies of two matched outlines, both counter-clockwise; also whether they
    were reversed."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    for p, nm in ((a, names[0]), (b, names[1])):
        if p.ndim != 2 or p.shape[1] != 2:
            raise ValueError(f"{nm}: expected an (N, 2) array of points, got shape {p.shape}")
    if len(a) != len(b):
        raise ValueError(
            f"compatible_triangulation needs matched polygons with the same vertex count "
            f"({names[0]} has {len(a)}, {names[1]} has {len(b)}); run match_contours first or "
            f"use compatible_triangulation_from_contours")
    for p, nm in ((a, names[0]), (b, names[1])):
        if len(p) < 3:
            raise ValueError(f"{nm}: fewer than 3 distinct points (got {len(p)})")
        scale = float(np.max(np.ptp(p, axis=0)))
        seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
        if np.any(seg <= 1e-12 * max(scale, 1e-300)):
            k = int(np.nonzero(seg <= 1e-12 * max(scale, 1e-300))[0][0])
            raise ValueError(f"{nm}: repeated consecutive point at index {k} (matched polygons "
                             f"must have distinct consecutive vertices)")
        if abs(signed_area(p)) <= 1e-12 * scale * scale:
            raise ValueError(f"{nm}: zero area (all points collinear?)")
    sa, sb = signed_area(a), signed_area(b)
    if (sa > 0) != (sb > 0):
        raise ValueError(f"{names[0]} and {names[1]} have opposite orientations under the given "
                         f"correspondence (one is a mirror image); reverse one and re-match")
    if sa < 0:
        a, b = a[::-1].copy(), b[::-1].copy()
        flipped = True
    else:
        flipped = False
    for p, nm in ((a, names[0]), (b, names[1])):
        hit = find_self_intersection(p)
        if hit is not None:
            raise ValueError(f"{nm}: self-intersecting outline: segment {hit[0]} and segment "
                             f"{hit[1]} cross")
    return a, b, flipped


def _initial_overlay(a, b, stats, opts, t0):
    """Initial triangulations, overlay and first smoothing of :func:`compatible_triangulation`."""
    n = len(a)
    method, smooth, seed = opts.method, opts.smooth, opts.seed
    if opts.share_diagonals:
        ta0 = constrained_delaunay(a) if method == "delaunay" else ear_clipping(a)
        tb0 = constrained_delaunay(b) if method == "delaunay" else ear_clipping(b)
        common = common_diagonals(a, b, ta0, tb0)
        ta = triangulate_with_chords(a, common, method)
        tb = triangulate_with_chords(b, common, method)
        stats["shared_diagonals"] = len(common)
    else:
        ta = constrained_delaunay(a) if method == "delaunay" else ear_clipping(a)
        tb = constrained_delaunay(b) if method == "delaunay" else ear_clipping(b)
    stats["crossings_initial"] = crossing_count(ta, tb, n)
    if opts.few_crossings is not None and stats["crossings_initial"] > opts.few_crossings * n:
        ta, tb = fewer_crossings(a, b, ta, tb, compiled=_compiled(opts, n))
    t1 = time.perf_counter()
    ov = overlay_triangulations(a, b, ta, tb)
    P, Q, T = ov.points_a, ov.points_b, ov.triangles
    t2 = time.perf_counter()
    stats["time_triangulate"] = t1 - t0
    stats["time_overlay"] = t2 - t1
    stats["steiner_overlay"] = ov.n_steiner
    stats["triangles_overlay"] = len(T)
    stats["min_angle_initial"] = float(np.degrees(min(min_angles(a, ta).min(), min_angles(b, tb).min())))
    stats["min_angle_overlay"] = float(np.degrees(min(min_angles(P, T).min(), min_angles(Q, T).min())))
    if smooth:
        compiled = _compiled(opts, n)
        P, Q, T = smooth_compatible(P, Q, T, n, seed=seed, compiled=compiled)
        if opts.collapse:
            P, Q, T = collapse_bad_vertices(P, Q, T, n)
            P, Q, T = smooth_compatible(P, Q, T, n, seed=seed, compiled=compiled)
    stats["steiner_smoothed"] = len(P) - n
    stats["min_angle_smoothed"] = float(np.degrees(min(min_angles(P, T).min(), min_angles(Q, T).min())))
    t3 = time.perf_counter()
    stats["time_smooth"] = t3 - t2
    return P, Q, T, t3


_DENSE_N = 300      # boundary vertex count above which the interior is built from a coarse boundary
_DENSE_VERTS = 8    # vertex cap relative to the boundary count for dense outlines
_STEINER_RATIO = 4.5   # Steiner points per boundary vertex the splitting may add (the repair adds a few)
_MIN_VERTICES = 600    # ... or this many vertices in all, for outlines with few vertices


def _resampled(a, b, bound_p, bound_q, names, opts, stats, t_start):
    """Fallback of the dense route: the matched outlines resampled to ``_DENSE_N`` pairs, then the
    regular pipeline.  The boundary is then the resampled outline (no input vertex is kept:
    ``input_vertices`` is empty, ``stats['resampled_boundary']`` the new count)."""
    res = resample_matched(a, b, _DENSE_N)
    if res is None:
        raise TriangulationDefect(
            f"internal error of the 2D pipeline: {names[0]} and {names[1]} are too densely "
            f"sampled for the coarse route and cannot be resampled to simple outlines; "
            f"resample them to fewer points (match_contours(count=...))")
    ct = compatible_triangulation(res[0], res[1], max_edge=(bound_p, bound_q), names=names,
                                  options=dataclasses.replace(opts, coarsen=False, restarts=0))
    ct.stats.update(reversed=stats["reversed"], n_input=stats["n_input"])
    ct.stats["resampled_boundary"] = len(res[0])
    ct.stats["message"] = (f"{names[0]} and {names[1]}: {stats['n_input']} boundary points are too "
                           f"dense for the coarse route (pixel staircases?); the outlines were "
                           f"resampled to {len(res[0])} points")
    ct.stats["time_total"] = time.perf_counter() - t_start
    ct.input_vertices = np.zeros(0, dtype=np.int64)
    return ct


def _bounds(a, b, max_edge, detail):
    """Source and target size bounds from ``max_edge`` (None, a float or a pair)."""
    if max_edge is None:
        max_edge = np.sqrt(abs(signed_area(a))) / detail
    if np.ndim(max_edge) == 0:
        if not max_edge or not np.isfinite(max_edge):
            return float("inf"), float("inf")
        ratio = np.sqrt(abs(signed_area(b)) / abs(signed_area(a)))
        return float(max_edge), float(max_edge) * ratio
    p, q = (float(x) for x in max_edge)
    if not (p > 0 and q > 0):
        raise ValueError(f"max_edge: both bounds must be positive, got ({p}, {q})")
    return p, q


class TriangulationDefect(ValueError):
    """The pipeline produced a triangle it cannot open (an internal defect, not bad input)."""


_GUARD_AREA = 1e-10     # triangles below this area / diagonal^2 are merged away before morphing
_ENGINE_AREA = 1e-12    # ARAPInterpolator's degeneracy threshold


def _degeneracy_guard(P, Q, T, n, names):
    """Guard against near-degenerate triangles before morphing: triangles whose area is below
    ``_GUARD_AREA`` of the squared bounding-box diagonal (in either shape) are merged away by
    compatible collapses; if one is still at the engine's threshold, raise
    :class:`TriangulationDefect`.  Returns (P, Q, T, smallest relative area)."""
    diag2 = float(np.sum(np.ptp(np.vstack([P, Q]), axis=0) ** 2))

    def smallest():
        return min(signed_areas(P, T).min(), signed_areas(Q, T).min()) / diag2
    amin = smallest()
    if amin <= _GUARD_AREA:
        P, Q, T = collapse_bad_vertices(P, Q, T, n, max_passes=5, min_area=_GUARD_AREA)
        amin = smallest()
    if amin <= _ENGINE_AREA:
        raise TriangulationDefect(
            f"internal error of the 2D pipeline: the compatible triangulation of {names[0]} and "
            f"{names[1]} has a degenerate triangle (area {amin:.1e} of the squared diagonal) "
            f"that it could not remove; the outlines themselves are valid - please report it, "
            f"and try another Detail or resample the outlines (match_contours(count=...))")
    return P, Q, T, float(amin)


def _both_min_angle(P, Q, T):
    """Smallest angle (degrees) of the triangles T in both shapes."""
    return float(np.degrees(min(min_angles(P, T).min(), min_angles(Q, T).min())))


def _dense_stats(dense, n, stats, t0):
    """Unpack the dense route's result, copying the coarse build's figures into ``stats``."""
    P, Q, T, info = dense
    cs = info["coarse_stats"]
    stats["coarse_boundary"] = info["coarse_boundary"]
    for key in ("shared_diagonals", "steiner_overlay", "triangles_overlay",
                "min_angle_initial", "min_angle_overlay"):
        if key in cs:
            stats[key] = cs[key]
    t3 = time.perf_counter()
    stats["time_triangulate"] = cs["time_triangulate"]
    stats["time_overlay"] = cs["time_overlay"]
    stats["time_smooth"] = t3 - t0 - cs["time_triangulate"] - cs["time_overlay"]
    stats["steiner_smoothed"] = len(P) - n
    stats["min_angle_smoothed"] = _both_min_angle(P, Q, T)
    return P, Q, T, t3


_REFIT_RINGS = 4     # the joint refit moves the interior vertices this many rings around bad triangles
_REFIT_MARGIN = 2.0  # degrees above the repair angle that still count as bad for the refit


@dataclass(frozen=True)
class RefitSettings:
    """What a joint refit (:func:`.shape_refit.refit_shape`) lowers and how long: ``objective``
    ("condition" or "angle"), the sharpness ``p`` of its smooth maximum, at most ``iterations``
    L-BFGS steps per shape, stopped when the smallest angle rose by less than 0.01 deg over
    ``check`` of them."""
    objective: str = "condition"
    p: float = 60.0
    iterations: int = 1000
    check: int = 100


_ROUND_REFIT = RefitSettings()      # between the repair rounds
_POLISH_REFIT = RefitSettings("angle", 20.0, 600, 50)   # the last refit


#: the in-betweens of the refit's flip rule (which compares a mesh with its refit: the tenths
#: suffice there; the flip-free default checks the half steps, flip_free.CHECK_TS)
_REFIT_TS = tuple(np.arange(1, 10) / 10)
#: the same, middle first (where a morph flips most), for the early stop
_MIDDLE_FIRST = sorted(_REFIT_TS, key=lambda t: (abs(t - 0.5), t))


def _flips(P, Q, T, symmetric, bound=None):
    """Flipped triangles summed over the in-betweens t = 0.1 ... 0.9 of one ARAP morph, the
    one-directional (paper §2.2) or the symmetric one (§2.3).  With
    ``bound``, the symmetric morph (a factorization per in-between) stops at the first
    in-between where the sum exceeds it (the partial sum is returned: still above the bound)."""
    morph = ARAPInterpolator(P, Q, T, symmetric=symmetric, kernel="numpy")
    if not symmetric or bound is None:
        return sum(morph.flipped(v) for v in morph.frames(np.asarray(_REFIT_TS)))
    total = 0
    for t in _MIDDLE_FIRST:
        total += morph.flipped(morph(t))
        if total > bound:
            break
    return total


class _BaseFlips:
    """The in-between flips (:func:`_flips`) of the unrefitted mesh, indexed by ``symmetric``,
    each computed when first asked for."""

    def __init__(self, P, Q, T):
        self.mesh, self._count = (P, Q, T), {}

    def __getitem__(self, symmetric):
        if symmetric not in self._count:
            self._count[symmetric] = _flips(*self.mesh, symmetric)
        return self._count[symmetric]


def _keeps_flips(before, cp, cq, T):
    """The flip rule of :func:`_refit_shapes` for the candidate (cp, cq), given the flips
    ``before`` (:class:`_BaseFlips`) of the unrefitted mesh: the symmetric morph first (stopped
    once above its count before), the one-directional one only where that leaves the answer open."""
    sym = _flips(cp, cq, T, True, bound=before[True])
    if sym > before[True]:
        return False
    if not sym and before[False]:
        return True
    return _flips(cp, cq, T, False) <= before[False]


def _refit_shapes(P, Q, T, n, angle, settings, compiled=False):
    """Joint refit (:mod:`.shape_refit`) of each shape's interior vertices near the triangles
    below ``angle`` + ``_REFIT_MARGIN`` degrees (either shape); never lowers a minimum angle.
    Each shape is refitted on its own, ignoring the map between them, so a refit is kept only if
    the symmetric morph flips no more triangles in between, and the one-directional morph no more
    either, unless it flipped some already and the symmetric one flips none (the flip-free
    default, :func:`.flip_free.flip_free_interpolator`, plays the symmetric morph then; a
    one-directional morph that flips nothing keeps flipping nothing), and only if the smallest
    angle of the mesh (both shapes) rises.  Tried
    in turn: both shapes at the end of their refit paths, both half-way and a quarter of the way
    along them, the source alone, the target alone; else neither.  ``compiled``: the refit's
    descent by the compiled kernel."""
    bad = np.minimum(min_angles(P, T), min_angles(Q, T)) < np.radians(angle + _REFIT_MARGIN)
    near = near_vertices(T, np.unique(T[bad]), len(P), rings=_REFIT_RINGS)
    path_p, path_q = [P], [Q]
    kw = dict(dataclasses.asdict(settings), compiled=compiled)
    if compiled:   # the two descents side by side: the compiled kernel releases the GIL
        with ThreadPoolExecutor(1, thread_name_prefix="arap-refit") as pool:
            target = pool.submit(refit_shape, Q, T, n, movable=near, path=path_q, **kw)
            refit_shape(P, T, n, movable=near, path=path_p, **kw)
            target.result()
    else:
        refit_shape(P, T, n, movable=near, path=path_p, **kw)
        refit_shape(Q, T, n, movable=near, path=path_q, **kw)
    if len(path_p) == len(path_q) == 1:
        return P, Q
    cands = []
    for f in (1.0, 0.5, 0.25):
        cands.append((path_p[round(f * (len(path_p) - 1))], path_q[round(f * (len(path_q) - 1))]))
    cands += [(path_p[-1], Q), (P, path_q[-1])]
    before = _BaseFlips(P, Q, T)
    seen = set()
    start = _both_min_angle(P, Q, T)
    for cp, cq in cands:
        key = (id(cp), id(cq))
        if key in seen or (cp is P and cq is Q):
            continue
        seen.add(key)
        if _both_min_angle(cp, cq, T) <= start + 1e-9:
            continue                # the worst triangle lies outside the refit (a sharp corner)
        if _keeps_flips(before, cp, cq, T):
            return cp, cq
    return P, Q


_NEAR_MISS = 1.0   # degrees below repair_angle that count as a near miss (numpy path: restart, last refit)
_POLISH_BAND = 3.0  # degrees below repair_angle from which the last refit and a restart run (compiled smoothing)


def _repair(P, Q, T, n, opts, compiled, stats):
    """Up to ``repair_rounds`` rounds of the repair of bad triangles (:mod:`.repair`), the mesh
    refitted (:mod:`.shape_refit`, with ``shape_refit``) and smoothed between rounds (both use
    the room the moves made); none once every angle is at least ``repair_angle``.  Where the last
    round leaves the mesh a near miss (less than ``_NEAR_MISS`` degrees below it), a last refit
    towards the smallest angle (:mod:`.angle_objective`) and smoothing use the room its moves
    made (numpy smoothing, 57 real pairs: beetle-8 -> beetle-11 reaches 10.6 deg, the condition
    number refit 10.2).  With the compiled smoothing it runs from ``_POLISH_BAND`` degrees
    below: deer-4 -> deer-8 and lizzard-8 -> lizzard-9 (median stretch of the map 17-22) end
    their rounds near 8 deg, the last refit lifts them to 9.6 and 10.4 deg (8.1 and 8.6
    without it) for about 1 s more each; the numpy path keeps the near-miss band, its pipeline
    takes ~4 s on them and the refit ~1.5 s more.
    ``stats['min_angle_repaired']`` is the smallest angle before the last refit.
    Returns (P, Q, T, n, new):
    ``new`` marks the inserted boundary vertices among the n."""
    new_b = np.zeros(n, dtype=bool)
    total = dict(trials=0, splits=0, collapses=0, boundary_splits=0)
    for r in range(opts.repair_rounds):
        if _both_min_angle(P, Q, T) >= opts.repair_angle:
            break
        if r:
            if opts.shape_refit:
                P, Q = _refit_shapes(P, Q, T, n, opts.repair_angle, _ROUND_REFIT, compiled)
            P, Q, T = smooth_compatible(P, Q, T, n, seed=opts.seed + 5 + r, compiled=compiled)
        report = {}
        P, Q, T, n, added = repair_bad_triangles(
            P, Q, T, n, opts.repair_angle, max_trials=opts.repair_trials * max(1, n // 100),
            seed=opts.seed + 4 + r, report=report, compiled=compiled,
            split_boundary=opts.repair_boundary and opts.split_boundary)
        merged = added.copy()
        merged[~added] = new_b
        new_b = merged
        for key, value in report.items():
            total[key] += value
    stats["min_angle_repaired"] = _both_min_angle(P, Q, T)
    band = _POLISH_BAND if compiled else _NEAR_MISS
    if opts.shape_refit and opts.polish and opts.repair_rounds > 1 and \
            opts.repair_angle - band <= stats["min_angle_repaired"] < opts.repair_angle:
        P2, Q2 = _refit_shapes(P, Q, T, n, opts.repair_angle, _POLISH_REFIT, compiled)
        if P2 is not P or Q2 is not Q:
            P, Q, T = smooth_compatible(P2, Q2, T, n, seed=opts.seed + 9, compiled=compiled)
    stats["repair"] = total
    return P, Q, T, n, new_b


def _refine(P, Q, T, n, bounds, max_vertices, opts, stats):
    """Edge splitting to the size bounds with smoothing (Fig. 8, third row), the repair of bad
    triangles, then the optional collapses and quality splits.  Returns (P, Q, T, n, new): the
    repair may insert boundary vertices (``new`` marks them among the n)."""
    bound_p, bound_q = bounds
    new_b = np.zeros(n, dtype=bool)
    smooth, seed = opts.smooth, opts.seed
    compiled = _compiled(opts, n)
    report = {}
    P, Q, T = split_long_edges(P, Q, T, n, bound_p, bound_q,
                               smooth=smooth, max_vertices=max_vertices, seed=seed,
                               graded=opts.graded, report=report, compiled=compiled)
    stats["split_rounds"], stats["split_stop"] = report["rounds"], report["stop"]
    if smooth:
        if opts.collapse:
            P, Q, T = collapse_bad_vertices(P, Q, T, n)
        P, Q, T = smooth_compatible(P, Q, T, n, seed=seed + 1, compiled=compiled)
        if opts.repair_angle:
            P, Q, T, n, new_b = _repair(P, Q, T, n, opts, compiled, stats)
    stats["min_angle_length_split"] = _both_min_angle(P, Q, T)
    if smooth and opts.min_angle:
        # quality phase: split the longest edge of triangles below min_angle; kept only if
        # it raises the overall minimum angle
        P2, Q2, T2 = split_long_edges(P, Q, T, n, bound_p, bound_q,
                                      smooth=True, min_angle=opts.min_angle,
                                      max_vertices=max_vertices, seed=seed + 2,
                                      max_rounds=opts.quality_rounds, compiled=compiled)
        P2, Q2, T2 = smooth_compatible(P2, Q2, T2, n, seed=seed + 3, compiled=compiled)
        if _both_min_angle(P2, Q2, T2) > stats["min_angle_length_split"]:
            P, Q, T = P2, Q2, T2
            stats["quality_split"] = True
        else:
            stats["quality_split"] = False
    return P, Q, T, n, new_b




_RESTART_SEED = 101     # seed offset of each restart


def _near_miss(stats, target, compiled):
    """Is a result worth another draw (``CompatibleOptions.restarts``)?  With the compiled
    smoothing, a smallest angle less than ``_POLISH_BAND`` degrees below the target (the pairs
    the last refit works on: with the graded boundary, seeds 0-4 of the 57 real pairs, >= 10 deg
    on 55/57 each, against 54-55 when only near misses before the last refit are retried;
    deer-4 -> deer-8 and lizzard-8 -> lizzard-9 take about twice their 1.5-2 s then); with the
    numpy one, less than ``_NEAR_MISS`` below both before and after the last refit."""
    final = stats["min_angle_final"]
    if not final < target:
        return False
    if compiled:
        return final >= target - _POLISH_BAND
    return stats.get("min_angle_repaired", final) >= target - _NEAR_MISS


def _restarts(opts, n):
    """How many times a near miss is run again (see ``CompatibleOptions.restarts``)."""
    if opts.restarts is not None:
        return opts.restarts
    return 1 if _compiled(opts, n) else 0


def compatible_triangulation(a, b, *, max_edge=None, names=("source", "target"), options=None,
                             **tuning):
    """Compatible triangulations of two MATCHED polygons (paper §3.1).

    Parameters
    ----------
    a, b : (n, 2) array_like
        Source and target outlines with the same vertex count, vertex i of ``a`` corresponding to
        vertex i of ``b`` (e.g. from :func:`.contours.match_contours`).  Both clockwise or
        both counter-clockwise; if clockwise both are reversed (the result is always
        counter-clockwise and ``stats['reversed']`` is True).  Use
        :func:`compatible_triangulation_from_contours` for unmatched outlines.
    max_edge : float or (float, float), optional
        Size bound: edges longer than ``max_edge`` (source units; the target bound is scaled by
        sqrt(area_target / area_source), or given as the second value of a pair) are split.
        Default ``sqrt(area_source) / detail``; ``float('inf')`` or 0 disables splitting.
        Boundary edges longer than the bound, or than the graded bound near short boundary
        edges, are first cut (:mod:`.boundary`, :mod:`.boundary_grading`; the outlines do not
        change, the output boundary gets the extra collinear vertices, see
        ``input_vertices``).  Pass a pair and ``repair_boundary=False`` (no grading, no
        boundary insertions) to make the split of a boundary edge independent of the rest of
        the polygon (pieces of one shape sharing a cut edge).
    names : (str, str)
        How error messages call the two outlines.
    options : CompatibleOptions, optional
        Tuning; single fields may also be given as keywords (``smooth=False``, ``method="ear"``,
        ...), which override ``options``.

    Returns
    -------
    CompatibleTriangulation
        ``stats`` holds ``time_triangulate``, ``time_overlay``, ``time_smooth``, ``time_split``,
        ``time_total`` (s), ``crossings_initial`` (chord crossings of the initial triangulations),
        ``steiner_overlay``, ``triangles_overlay``, ``shared_diagonals``,
        ``min_angle_initial`` (the two initial triangulations), ``min_angle_overlay``,
        ``min_angle_smoothed`` (before splitting), ``min_angle_final`` (degrees) and
        ``min_area_relative`` (smallest triangle area / bounding-box diagonal^2 of both shapes;
        ARAPInterpolator rejects <= 1e-12), ``median_stretch`` (median singular value ratio of
        the triangle maps), ``n_input`` (input vertex count; the boundary can have more).
    """
    opts = _options(options, tuning)
    ct = _compatible_once(a, b, max_edge, names, opts)
    target = opts.repair_angle
    ct.stats["restarts"] = 0
    dense = opts.coarsen if opts.coarsen is not None else len(a) > _DENSE_N
    if not (target and opts.smooth) or dense:
        return ct
    compiled = _compiled(opts, ct.n_boundary)
    for k in range(1, _restarts(opts, ct.n_boundary) + 1):
        best = ct.stats["min_angle_final"]
        if not _near_miss(ct.stats, target, compiled):
            break
        alt = _compatible_once(a, b, max_edge, names,
                               dataclasses.replace(opts, seed=opts.seed + _RESTART_SEED * k))
        spent = ct.stats["time_total"] + alt.stats["time_total"]
        if alt.stats["min_angle_final"] > best:
            ct = alt
        ct.stats.update(restarts=k, time_total=spent)
    return ct


def _compatible_once(a, b, max_edge, names, opts):
    """One run of the pipeline of :func:`compatible_triangulation` with the options ``opts``."""
    t_start = time.perf_counter()
    a, b, rev = _prepare_matched(a, b, names)
    n_input = len(a)
    bound_p, bound_q = _bounds(a, b, max_edge, opts.detail)
    split = np.isfinite(bound_p) and bound_p > 0
    a2, b2, corners = a, b, np.arange(n_input)
    coarsen = n_input > _DENSE_N if opts.coarsen is None else opts.coarsen
    if split and opts.split_boundary:
        grade = _compiled(opts, n_input) if opts.grade_boundary is None else opts.grade_boundary
        if grade and opts.repair_boundary and not coarsen:
            a2, b2, corners = graded_split_boundary(a, b, bound_p, bound_q)
        else:
            a2, b2, corners = split_boundary(a, b, bound_p, bound_q)
    n = len(a2)
    stats = {"reversed": rev, "n_boundary": n, "n_input": n_input}
    t0 = time.perf_counter()
    dense = None
    if coarsen:
        # the coarse build keeps its Delaunay chords (few_crossings=None): the fine chains are
        # fanned into its boundary triangles, and long min-crossing chords there fail the fan check
        coarse_opts = dataclasses.replace(opts, coarsen=False, restarts=0, max_vertices=None, split_boundary=False,
                                          repair_boundary=False, few_crossings=None)

        def build(ac, bc):
            return compatible_triangulation(ac, bc, max_edge=(bound_p, bound_q), names=names,
                                            options=coarse_opts)
        dense = dense_triangulation(a2, b2, build)
        if dense is None:
            return _resampled(a2, b2, bound_p, bound_q, names, opts, stats, t_start)
    if dense is not None:
        P, Q, T, t3 = _dense_stats(dense, n, stats, t0)
    else:
        P, Q, T, t3 = _initial_overlay(a, b, stats, opts, t0)
        P, Q, T = fan_split_boundary(P, Q, T, n_input, a2, b2, corners)
        if opts.refit:
            Q, _, _ = refit_interior(P, Q, T, n)
            P, _, _ = refit_interior(Q, P, T, n)
    if split:
        max_vertices = opts.max_vertices
        if max_vertices is None:
            max_vertices = max(int(_STEINER_RATIO * n) + n, _MIN_VERTICES) if dense is None else _DENSE_VERTS * n
        P, Q, T, n, new_b = _refine(P, Q, T, n, (bound_p, bound_q), max_vertices, opts, stats)
        if new_b.any():
            corners = np.nonzero(~new_b)[0][corners]
            stats["n_boundary"] = n
    P, Q, T, stats["min_area_relative"] = _degeneracy_guard(P, Q, T, n, names)
    t4 = time.perf_counter()
    stats["time_split"] = t4 - t3
    stats["max_edge"] = bound_p if split else float("inf")
    stats["min_angle_final"] = _both_min_angle(P, Q, T)
    stats["median_stretch"] = float(np.median(stretch(P, Q, T)))
    stats["time_total"] = t4 - t_start
    if rev:
        corners = corners[::-1]
    return CompatibleTriangulation(source_points=P, target_points=Q, triangles=T,
                                   boundary=np.arange(n), n_steiner=len(P) - n, stats=stats,
                                   input_vertices=corners)


def compatible_triangulation_from_contours(a, b, *, anchors=None, count=None, mirror=False,
                                           names=("source", "target"), **kwargs):
    """Convenience: :func:`.contours.match_contours` (any vertex counts, orientations and
    starts; ``mirror=True`` matches the mirror image of ``b``) followed by
    :func:`compatible_triangulation` (``kwargs``: its keywords).  ``stats['time_match']`` is
    added."""
    t0 = time.perf_counter()
    a2, b2 = match_contours(a, b, anchors=anchors, count=count, names=names, mirror=mirror)
    t1 = time.perf_counter()
    ct = compatible_triangulation(a2, b2, names=names, **kwargs)
    ct.stats["time_match"] = t1 - t0
    ct.stats["time_total"] += t1 - t0
    return ct
