"""Mesh quality of the 2D compatible triangulation: the repair of bad triangles and the compiled
vertex smoothing (paper §3.1, "moving interior vertices")."""
import pathlib
import warnings

import numpy as np
import pytest
from glyph_data import glyph_outlines
from test_compatible import _assert_on_input_edges, _random_pair
from test_islands import assert_valid

from core.engine import jit
from core.planar import CompatibleOptions, compatible_islands, flip_free_interpolator
from core.planar.compatible import check_compatible, compatible_triangulation
from core.planar.compatible_mesh import min_angles
from core.planar.contours import match_contours
from core.planar.overlay import overlay_triangulations
from core.planar.repair import repair_bad_triangles
from core.planar.smoothing import smooth_compatible, smooth_vertices
from core.planar.triangulate import constrained_delaunay, signed_areas

BUNDLED = pathlib.Path(__file__).parent / "data" / "2d" / "shape_structure_2d"
U_SHAPE = [[0, 0], [3, 0], [3, 4], [2, 4], [2, 1], [1, 1], [1, 4], [0, 4]]
T_SHAPE = [[1, 0], [2, 0], [2, 3], [3.5, 3], [3.5, 4], [-0.5, 4], [-0.5, 3], [1, 3]]
needs_numba = pytest.mark.skipif(not jit.available(), reason="numba is not installed")


def _both_min(P, Q, T):
    return float(np.degrees(min(min_angles(P, T).min(), min_angles(Q, T).min())))


def _bundled(a, b):
    return match_contours(np.loadtxt(BUNDLED / f"{a}_points.txt"), np.loadtxt(BUNDLED / f"{b}_points.txt"))


def _sharpest_corner(p):
    u, v = np.roll(p, -1, axis=0) - p, np.roll(p, 1, axis=0) - p
    ang = np.degrees(np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], (u * v).sum(1))) % 360.0
    return float(ang.min())     # counter-clockwise outline: the interior angles


def _overlay(a, b):
    ov = overlay_triangulations(a, b, constrained_delaunay(a), constrained_delaunay(b))
    return ov.points_a, ov.points_b, ov.triangles


def test_repair_opens_the_worst_triangle_and_keeps_the_rest():
    """horse-1 -> horse-17 ends at 9.3 deg without the repair: one split at its worst corner
    lifts it above 10 deg; the boundary (and so the outlines) stays as it was."""
    a, b = _bundled("horse-1", "horse-17")
    ct = compatible_triangulation(a, b, repair_angle=None, kernel="numpy")
    P, Q, T, n = ct.source_points, ct.target_points, ct.triangles, ct.n_boundary
    before = _both_min(P, Q, T)
    assert before < 10.0
    report = {}
    P2, Q2, T2, n2, new = repair_bad_triangles(P, Q, T, n, 10.0, report=report)
    assert n2 == n and not new.any()
    assert check_compatible(P2, Q2, T2, n) >= 10.0 > before
    assert report["splits"] >= 1 and len(P2) == len(P) + report["splits"]
    assert np.array_equal(P2[:n], P[:n]) and np.array_equal(Q2[:n], Q[:n])
    ct_default = compatible_triangulation(a, b, kernel="numpy")
    assert ct_default.min_angle() >= 10.0 and ct_default.stats["repair"]["splits"] >= 1


@pytest.mark.parametrize("pair", [("U", "T"), ("elephant-16", "elephant-19"), ("stef-04", "stef-08")])
def test_repair_never_lowers_the_minimum_angle(pair):
    """Property: whatever the target angle, every kept split raises its neighbourhood, so the
    minimum angle over both shapes never drops and every triangle stays positive in both."""
    if pair == ("U", "T"):
        a, b = match_contours(np.array(U_SHAPE, float), np.array(T_SHAPE, float))
    else:
        a, b = _bundled(*pair)
    ct = compatible_triangulation(a, b, repair_angle=None, kernel="numpy")
    P, Q, T, n = ct.source_points, ct.target_points, ct.triangles, ct.n_boundary
    P2, Q2, T2, n2, new = repair_bad_triangles(P, Q, T, n, 40.0, max_trials=15, split_boundary=True)
    assert check_compatible(P2, Q2, T2, n2) >= _both_min(P, Q, T) - 1e-9
    assert np.isclose(signed_areas(P2, T2).sum(), signed_areas(P, T).sum())
    assert len(new) == n2 and np.array_equal(P2[:n2][~new], P[:n]) and np.array_equal(Q2[:n2][~new], Q[:n])


def test_boundary_repair_keeps_the_outlines():
    """A random star pair whose worst triangle sits on a boundary edge: the repair inserts a
    boundary vertex (at the same fraction of that edge in both shapes), the outlines and the
    input vertices stay, and the result is at least as good as without boundary moves."""
    a, b = _random_pair("star", 2)
    a2, b2 = match_contours(a, b)
    ct = compatible_triangulation(a2, b2, kernel="numpy")
    assert ct.stats["repair"]["boundary_splits"] >= 1
    check_compatible(ct)
    _assert_on_input_edges(ct, a2, b2)
    fixed = compatible_triangulation(a2, b2, kernel="numpy", repair_boundary=False)
    assert fixed.stats["repair"]["boundary_splits"] == 0
    assert ct.min_angle() >= fixed.min_angle() - 1e-9


def test_repair_leaves_a_sharp_outline_corner_alone():
    """A 6 deg spike: its tip triangle has two boundary edges at the tip, which no split can
    open; the repair does not touch it and the result keeps min angle <= the corner."""
    spike = np.array([[0, 0], [1, 0], [0.5, 0.5 / np.tan(np.radians(3))]])
    ct = compatible_triangulation(spike, spike * [1.5, 1.0], kernel="numpy")
    check_compatible(ct)
    assert ct.min_angle() <= _sharpest_corner(spike) + 1e-9


@needs_numba
@pytest.mark.parametrize("pair", [("stef-04", "stef-08"), ("horse-1", "horse-17")])
def test_compiled_smoothing_raises_the_minimum_angle(pair):
    """The compiled kernel (one vertex at a time) never lowers the minimum angle of its mesh,
    never makes a triangle non-positive, never moves a boundary vertex - like the numpy path."""
    a, b = _bundled(*pair)
    P, Q, T = _overlay(a, b)
    n = len(a)
    movable = np.zeros(len(P), dtype=bool)
    movable[n:] = True
    for other, X in ((Q, P), (P, Q)):
        before = np.degrees(min_angles(X, T).min())
        Y = smooth_vertices(X, T, movable, np.random.default_rng(0), other=other, compiled=True)
        Z = smooth_vertices(X, T, movable, np.random.default_rng(0), other=other)
        assert np.array_equal(Y[:n], X[:n])
        assert np.all(signed_areas(Y, T) > 0)
        assert np.degrees(min_angles(Y, T).min()) >= before
        # the two paths reach a comparable quality (different visiting orders)
        assert np.degrees(min_angles(Y, T).min()) >= 0.5 * np.degrees(min_angles(Z, T).min())
    P2, Q2, T2 = smooth_compatible(P, Q, T, n, compiled=True)
    assert check_compatible(P2, Q2, T2, n) >= _both_min(P, Q, T) + 1.0


@needs_numba
@pytest.mark.parametrize("seed", range(4))
def test_compiled_pipeline_valid_on_random_stars(seed):
    """Property of the compiled path too: random (spiky) star-shaped pairs give a valid
    compatible triangulation, its minimum angle at most the sharpest outline corner."""
    rng = np.random.default_rng(100 + seed)
    pts = []
    for power in (1.0, 2.5):
        n = int(rng.integers(6, 16))
        th = np.sort(rng.uniform(0, 2 * np.pi, n))
        th = np.linspace(0, 2 * np.pi, n, endpoint=False) + 0.3 * (th - th.mean()) / n
        r = rng.uniform(0.2, 1, n) ** power
        pts.append(np.column_stack([r * np.cos(th), r * np.sin(th)]))
    a, b = match_contours(*pts)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        ct = compatible_triangulation(a, b, kernel="compiled")
    assert check_compatible(ct) <= min(_sharpest_corner(a), _sharpest_corner(b)) + 1e-9
    assert ct.stats["min_area_relative"] > 1e-12


@needs_numba
def test_compiled_u_to_t_meets_its_targets():
    a, b = match_contours(np.array(U_SHAPE, float), np.array(T_SHAPE, float))
    ct = compatible_triangulation(a, b, kernel="compiled")
    assert check_compatible(ct) >= 10.0 and len(ct.source_points) <= 800


def test_kernel_option_is_checked():
    with pytest.raises(ValueError, match="unknown kernel 'fast'"):
        compatible_triangulation([[0, 0], [1, 0], [0, 1]], [[0, 0], [1, 0], [0, 1]], kernel="fast")


@needs_numba
@pytest.mark.parametrize("a,b", [("O", "Q"), ("B", "8"), ("i", "j")])
def test_compiled_glyph_pairs_weld_and_morph_without_flips(a, b):
    """Glyphs with holes by the compiled path: the pieces sharing a cut keep its split points (the
    weld is exact), and the flip-free default morph (Morph Curves) flips nothing."""
    src, tgt = glyph_outlines(a), glyph_outlines(b)
    r = compatible_islands(src, tgt, options=CompatibleOptions(kernel="compiled"))
    assert_valid(r, src, tgt, spacing=0.1)
    choice = flip_free_interpolator(r.source_points, r.target_points, r.triangles)
    assert choice.chosen_flips == 0


def test_a_near_miss_runs_again_and_keeps_the_better_mesh():
    """horse-1 -> horse-17 with a 16 deg target ends at about 15.3 deg, within 1 deg of it: one
    restart with another seed is made, and the mesh kept is valid, flip-free and at least as good
    as the first run; without restarts nothing is rerun."""
    a, b = _bundled("horse-1", "horse-17")
    first = compatible_triangulation(a, b, kernel="numpy", repair_angle=16.0, restarts=0)
    assert first.stats["restarts"] == 0
    assert 15.0 <= first.stats["min_angle_final"] < 16.0
    ct = compatible_triangulation(a, b, kernel="numpy", repair_angle=16.0, restarts=1)
    assert ct.stats["restarts"] == 1
    assert check_compatible(ct) >= first.stats["min_angle_final"] - 1e-9
    choice = flip_free_interpolator(ct.source_points, ct.target_points, ct.triangles)
    assert choice.chosen_flips == 0
    # far below the target (a 30 deg target on these outlines): no restart
    far = compatible_triangulation(a, b, kernel="numpy", repair_angle=30.0, restarts=1,
                                   repair_rounds=1, shape_refit=False)
    assert far.stats["min_angle_final"] < 29.0 and far.stats["restarts"] == 0


def test_which_results_count_as_near_misses():
    """With the compiled smoothing a result up to 3 deg below the target is run again, whatever
    its angle before the last refit (deer-4 -> deer-8 and lizzard-8 -> lizzard-9 end their repair
    rounds near 8 deg); the numpy path asks for less than 1 deg below, before the last refit too;
    a result at the target or far below it is never rerun."""
    from core.planar.compatible import _near_miss
    for repaired, final, compiled, rerun in [(8.0, 9.5, True, True), (7.2, 7.2, True, True),
                                             (6.9, 6.9, True, False), (9.0, 10.0, True, False),
                                             (8.0, 9.5, False, False), (9.2, 9.5, False, True),
                                             (9.5, 10.2, False, False)]:
        stats = {"min_angle_repaired": repaired, "min_angle_final": final}
        assert _near_miss(stats, 10.0, compiled) is rerun, (repaired, final, compiled)


def test_quality_after_a_split_is_recomputed_only_where_it_changed():
    from core.planar.compatible_mesh import interior_edges, near_vertices
    from core.planar.refinement import split_edges
    from core.planar.repair import _both_quality, _quality_after, _smooth_locally
    a, b = _bundled("horse-1", "horse-17")
    ct = compatible_triangulation(a, b, repair_angle=None, kernel="numpy")
    P, Q, T, n = ct.source_points, ct.target_points, ct.triangles, ct.n_boundary
    q = _both_quality(P, Q, T)
    rows = interior_edges(T)
    inner = np.nonzero((rows[2] >= n) | (rows[3] >= n))[0]
    for e in inner[:: max(1, len(inner) // 5)]:
        sel = np.array([e])
        P2, Q2, T2, mid = split_edges(P, Q, T, tuple(r[sel] for r in rows))
        mov = near_vertices(T2, mid, len(P2), rings=2)
        mov[:n] = False
        P2, Q2, T2 = _smooth_locally(P2, Q2, T2, mov, np.random.default_rng(1), False)
        assert np.array_equal(_quality_after(P, Q, T, q, P2, Q2, T2), _both_quality(P2, Q2, T2))


@needs_numba
def test_a_strongly_anisotropic_pair_gets_the_last_refit_from_further_below(shared_data):
    """deer-4 -> deer-8 (median stretch of the map about 18) ends its repair rounds more than
    1 deg below the 10 deg target: with the compiled smoothing the last refit (towards the
    smallest angle) still runs and lifts it, the mesh stays valid and the morph flip-free; the
    numpy path keeps the near-miss band (time) and leaves it as repaired."""
    d = shared_data / "2d" / "shape_structure_more" / "polygons"
    a, b = match_contours(np.load(d / "deer-4_points.npy"), np.load(d / "deer-8_points.npy"))
    plain = compatible_triangulation(a, b, kernel="numpy")
    assert plain.stats["min_angle_final"] == pytest.approx(plain.stats["min_angle_repaired"])
    assert plain.stats["min_angle_repaired"] < 9.0
    ct = compatible_triangulation(a, b, kernel="compiled")
    repaired, final = ct.stats["min_angle_repaired"], ct.stats["min_angle_final"]
    assert repaired < 9.0 and final > repaired + 0.5
    assert check_compatible(ct) == pytest.approx(final)
    choice = flip_free_interpolator(ct.source_points, ct.target_points, ct.triangles)
    assert choice.chosen_flips == 0
