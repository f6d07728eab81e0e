"""Initial triangulations with few overlay crossings (core/planar/crossings.py)."""
import warnings

import numpy as np
import pytest
from glyph_data import glyph_outlines

from core import compatible_islands, flip_free_interpolator
from core.planar.compatible import check_compatible, compatible_triangulation
from core.planar.contours import match_contours, signed_area
from core.planar.crossings import _crossing_matrix, crossing_count, fewer_crossings, min_weight_triangulation
from core.planar.diagonals import valid_diagonals
from core.planar.flip_free import CHECK_TS
from core.planar.overlay import interior_chords
from core.planar.triangulate import constrained_delaunay, signed_areas, triangle_angles


def _all_triangulations(i, j):
    """Every triangulation of the convex polygon i..j (vertices in order) as lists of triangles."""
    if j - i < 2:
        yield []
        return
    for k in range(i + 1, j):
        for left in _all_triangulations(i, k):
            for right in _all_triangulations(k, j):
                yield left + right + [(i, k, j)]


def _assert_triangulates(P, T):
    n = len(P)
    assert T.shape == (n - 2, 3)
    assert (signed_areas(P, T) > 0).all()
    assert np.isclose(signed_areas(P, T).sum(), signed_area(P))
    ch = interior_chords(T, n)
    assert valid_diagonals(P, ch).all()


def test_dynamic_programme_finds_the_fewest_crossings_of_a_convex_polygon():
    """mu = 0: the crossing count of the result is the minimum over all 132 triangulations of a
    convex 8-gon against a fixed triangulation of the other polygon (brute force)."""
    n = 8
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    P = np.column_stack([np.cos(t), np.sin(t)])
    fixed = np.array([(0, 1, 4), (1, 2, 4), (2, 3, 4), (0, 4, 5), (0, 5, 7), (5, 6, 7)])
    W = _crossing_matrix(n, interior_chords(fixed, n))
    counts = [crossing_count(np.array(tr), fixed, n) for tr in _all_triangulations(0, n - 1)]
    assert len(counts) == 132
    T = min_weight_triangulation(P, W, 0.0)
    _assert_triangulates(P, T)
    assert crossing_count(T, fixed, n) == min(counts)
    # the fixed triangulation itself is one candidate: 0 crossings are reachable
    assert min(counts) == 0 and crossing_count(T, fixed, n) == 0


def _penalty_sum(P, T):
    ang = triangle_angles(P, T).min(axis=1)
    return float((1.0 / np.sin(ang) - 1.0).sum())


def test_shape_term_trades_crossings_for_fatter_triangles():
    """mu = 0 counts only crossings, a large mu mostly the triangle shapes: the first has no
    more crossings, the second no larger shape penalty, and both are triangulations."""
    rng = np.random.default_rng(3)
    n = 10
    t = np.sort(rng.uniform(0, 2 * np.pi, n))
    P = np.column_stack([np.cos(t), 0.6 * np.sin(t)])
    other = np.array([(0, k, k + 1) for k in range(1, n - 1)])      # a fan from vertex 0
    W = _crossing_matrix(n, interior_chords(other, n))
    lo = min_weight_triangulation(P, W, 0.0)
    hi = min_weight_triangulation(P, W, 100.0)
    for T in (lo, hi):
        _assert_triangulates(P, T)
    assert crossing_count(lo, other, n) <= crossing_count(hi, other, n)
    assert _penalty_sum(P, hi) <= _penalty_sum(P, lo) + 1e-9
    assert crossing_count(lo, other, n) == 0                         # the fan itself is valid


def _band_pair():
    """A wavy band and the same band bent into a quarter annulus with other waves (vertex i <->
    vertex i): their Delaunay triangulations cross more than twice per boundary vertex."""
    m = 40
    s = np.linspace(0, 1, m)
    a = np.vstack([np.column_stack([4 * s, 0.3 * np.cos(7 * s)]),
                   np.column_stack([4 * s[::-1], 1 + 0.3 * np.sin(9 * s[::-1])])])
    th = 0.5 * np.pi * np.concatenate([s, s[::-1]])
    r = np.concatenate([4 + 0.3 * np.sin(5 * s), 3 + 0.3 * np.cos(11 * s[::-1])])
    return a, np.column_stack([r * np.cos(th), r * np.sin(th)])


def test_fewer_crossings_never_adds_crossings_and_keeps_valid_triangulations():
    a, b = _band_pair()
    n = len(a)
    assert signed_area(a) > 0 and signed_area(b) > 0
    ta, tb = constrained_delaunay(a), constrained_delaunay(b)
    before = crossing_count(ta, tb, n)
    ta2, tb2 = fewer_crossings(a, b, ta, tb)
    _assert_triangulates(a, ta2)
    _assert_triangulates(b, tb2)
    after = crossing_count(ta2, tb2, n)
    assert before > 2 * n
    assert after < 0.5 * before


def test_pipeline_with_few_crossings_is_compatible_and_has_fewer_overlay_points():
    a, b = _band_pair()
    # independent Delaunay triangulations (no shared diagonals): they cross > 2x per vertex
    on = compatible_triangulation(a, b, share_diagonals=False)
    off = compatible_triangulation(a, b, share_diagonals=False, few_crossings=None)
    for ct in (on, off):
        check_compatible(ct)
    assert on.stats["crossings_initial"] == off.stats["crossings_initial"] > 2 * len(a)
    assert off.stats["steiner_overlay"] == off.stats["crossings_initial"]
    assert on.stats["steiner_overlay"] < 0.5 * off.stats["steiner_overlay"]


@pytest.mark.parametrize("pair", [("deer-4", "deer-8"), ("lizzard-8", "lizzard-9")], ids="->".join)
def test_anisotropic_pairs_stay_within_five_steiner_points_per_boundary_vertex(shared_data, pair):
    d = shared_data / "2d" / "shape_structure_more" / "polygons"
    a2, b2 = match_contours(np.load(d / f"{pair[0]}_points.npy"), np.load(d / f"{pair[1]}_points.npy"))
    ct = compatible_triangulation(a2, b2)
    check_compatible(ct)
    assert ct.stats["crossings_initial"] > 1.5 * len(a2)       # the step ran
    assert ct.n_steiner <= 5 * ct.n_boundary
    assert ct.stats["min_angle_final"] > 5.0


def test_crossing_count_counts_shared_chords_once():
    n = 6
    ta = np.array([(0, 1, 2), (0, 2, 3), (0, 3, 5), (3, 4, 5)])
    assert crossing_count(ta, ta, n) == 0
    tb = np.array([(0, 1, 5), (1, 2, 5), (2, 4, 5), (2, 3, 4)])
    # chords (0, 2), (0, 3), (3, 5) against (1, 5), (2, 5), (2, 4): crossings by hand
    assert crossing_count(ta, tb, n) == 5


def test_word_glyphs_keep_a_flip_free_default_morph():
    """"bad" -> "pod": pieces with 2-4 crossings per boundary vertex take the few-crossing
    triangulations; the welded mesh stays valid and the default morph flips no triangle."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = compatible_islands(glyph_outlines("bad", 4), glyph_outlines("pod", 4))
    P, Q, T = r.source_points, r.target_points, r.triangles
    assert (signed_areas(P, T) > 0).all() and (signed_areas(Q, T) > 0).all()
    choice = flip_free_interpolator(P, Q, T)
    assert all(choice.morph.flipped(t) == 0 for t in CHECK_TS)


def test_prefix_count_crossing_matrix_and_compiled_programme_match_the_direct_ones():
    a, b = _band_pair()
    n = len(a)
    chords = interior_chords(constrained_delaunay(b), n)
    W = _crossing_matrix(n, chords)
    p, q = chords[:, 0], chords[:, 1]
    for i, j in [(0, 2), (3, 40), (10, 79), (0, 79), (25, 31)]:
        assert W[i, j] == (((i < p) & (p < j) & (j < q)) | ((p < i) & (i < q) & (q < j))).sum()
    assert np.array_equal(np.tril(W), np.zeros((n, n)))
    pytest.importorskip("numba")
    for mu in (0.0, 0.1, 100.0):
        assert np.array_equal(min_weight_triangulation(a, W, mu, compiled=True), min_weight_triangulation(a, W, mu))
    ta, tb = constrained_delaunay(a), constrained_delaunay(b)
    for x, y in zip(fewer_crossings(a, b, ta, tb, compiled=True), fewer_crossings(a, b, ta, tb)):
        assert np.array_equal(x, y)
