"""Shapes with several islands and holes: classification, pairing, compatible cuts, one welded
mesh that is positive in both shapes, and an ARAP morph without flipped triangles."""
import functools
import importlib.util
import os
import subprocess
import sys

import numpy as np
import pytest
from datapaths import ROOT
from glyph_data import GLYPHS, glyph_outlines
from scipy.spatial import cKDTree

from core import ARAPInterpolator
from core.planar import compatible_islands
from core.planar.hole_cuts import _admissible, _bent_pool, _cut_points, _Island, cut_island
from core.planar.island_pairing import classify_outlines, pair_islands
from core.planar.islands import _check_mesh
from core.planar.mesh_measures import boundary_edges, polygon_area, triangle_areas
from core.planar.weld import weld_pieces


def square(cx, cy, r, n_side=1, ccw=True):
    c = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    pts = np.vstack([c[k] + (c[(k + 1) % 4] - c[k]) * s for k in range(4) for s in np.arange(n_side) / n_side])
    p = np.array([cx, cy]) + r * pts
    return p if ccw else p[::-1].copy()


def ellipse(cx, cy, rx, ry, n=24, phase=0.0, ccw=True):
    t = phase + 2 * np.pi * np.arange(n) / n
    p = np.stack([cx + rx * np.cos(t), cy + ry * np.sin(t)], axis=1)
    return p if ccw else p[::-1].copy()


# --------------------------------------------------------------------------- mesh properties
def _point_segment_distance(X, A, B):
    """(len(X),) distance of each point to the nearest segment A[k]-B[k]."""
    d = B - A
    t = np.clip(((X[:, None] - A[None]) * d[None]).sum(-1) / np.maximum((d * d).sum(-1), 1e-300)[None], 0, 1)
    return np.linalg.norm(X[:, None] - (A[None] + t[..., None] * d[None]), axis=-1).min(axis=1)


def _loop_count(edges):
    nxt = dict(map(tuple, edges.tolist()))
    seen, loops = set(), 0
    for v in nxt:
        if v in seen:
            continue
        loops += 1
        while v not in seen:
            seen.add(v)
            v = nxt[v]
    return loops


def assert_valid(r, source, target, spacing=0.0):
    """Every triangle positive in both shapes, welded, boundary = the input outlines (up to
    collinear splits) in both shapes, areas add up.

    ``spacing``: the boundary correspondence drops outline vertices closer than 5% of the
    median edge to their neighbour (tiny edges would force tiny triangles), a few in a row at
    most; with spacing > 0
    the boundary may deviate from the outline by that much times the median edge length, and
    lengths and areas by 1e-3 relative."""
    S, G, T = r.source_points, r.target_points, r.triangles
    diag = float(np.linalg.norm(np.ptp(np.vstack([S, G]), axis=0)))
    assert np.array_equal(np.unique(T), np.arange(len(S))), "unused vertices"
    assert len(cKDTree(np.hstack([S, G])).query_pairs(1e-9 * diag)) == 0, "duplicate vertices (not welded)"
    key = np.sort(np.stack([T, np.roll(T, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    _, cnt = np.unique(key, axis=0, return_counts=True)
    assert cnt.max() <= 2, "non-manifold edge"
    E = boundary_edges(T)
    assert _loop_count(E) == len(source) == len(target)
    for P, outlines in ((S, source), (G, target)):
        assert triangle_areas(P, T).min() > 1e-12 * diag ** 2
        A = np.vstack([np.asarray(o, float) for o in outlines])
        B = np.vstack([np.roll(np.asarray(o, float), -1, axis=0) for o in outlines])
        tol = 1e-9 * diag + spacing * np.median(np.linalg.norm(B - A, axis=1))
        rel = 1e-3 if spacing else 1e-9
        bv = np.unique(E)
        assert _point_segment_distance(P[bv], A, B).max() <= tol, "a boundary vertex is off the outlines"
        assert _point_segment_distance(A, P[E[:, 0]], P[E[:, 1]]).max() <= tol, "an outline vertex was dropped"
        length = np.linalg.norm(P[E[:, 1]] - P[E[:, 0]], axis=1).sum()
        assert length == pytest.approx(np.linalg.norm(B - A, axis=1).sum(), rel=rel)
        _, islands = classify_outlines(outlines)
        area = sum(abs(polygon_area(np.asarray(outlines[i.outer], float)))
                   - sum(abs(polygon_area(np.asarray(outlines[h], float))) for h in i.holes) for i in islands)
        assert triangle_areas(P, T).sum() == pytest.approx(area, rel=rel)


def assert_no_flips(r):
    m = ARAPInterpolator(r.source_points, r.target_points, r.triangles)
    flips = [m.flipped(t) for t in np.round(np.arange(0.1, 0.95, 0.1), 2)]
    assert max(flips) == 0, flips
    np.testing.assert_allclose(m(0.0), r.source_points, atol=1e-9)
    np.testing.assert_allclose(m(1.0), r.target_points, atol=1e-9)


# --------------------------------------------------------------------------- classification
def test_classify_nested_islands_any_order_and_orientation():
    outlines = [
        square(0, 0, 0.4, ccw=True),          # 0: hole of 2 (orientation ignored)
        square(0, 0, 0.1, ccw=False),         # 1: island inside the hole
        square(0, 0, 1.0, ccw=False),         # 2: outer
        square(5, 0, 1.0, ccw=True),          # 3: separate island
        ellipse(5, 0, 0.3, 0.2, ccw=True),    # 4: hole of 3
        ellipse(5, 0.6, 0.1, 0.1, ccw=False),  # 5: hole of 3
    ]
    clean, islands = classify_outlines(outlines)
    got = {i.outer: sorted(i.holes) for i in islands}
    assert got == {1: [], 2: [0], 3: [4, 5]}
    assert [i.outer for i in islands] == [1, 2, 3]            # input order of outer outlines
    assert all(polygon_area(c) > 0 for c in clean)            # normalised counter-clockwise


def test_touching_outlines_are_refused():
    outlines = [square(0, 0, 1.0), square(0.5, 0, 0.5)]      # share the right edge
    with pytest.raises(ValueError, match="outlines 0 and 1 touch or cross"):
        classify_outlines(outlines, "source curve 'Text'")


def test_self_intersecting_outline_is_named():
    bow = np.array([[0, 0], [2, 1], [2, 0], [0, 1.5]], float)   # crossing, non-zero area
    with pytest.raises(ValueError, match="target outline 1: self-intersecting"):
        classify_outlines([square(5, 5, 1), bow], "target")


def test_zero_width_spike_is_dropped():
    # a glyph-like tail folding back onto itself (as in the built-in font's "Q")
    p = square(0, 0, 1.0, n_side=4)
    assert np.array_equal(p[5], [1.0, -0.5])
    spike = np.array([[1.0 + 1e-3, -0.5], [1.0 + 2e-3, -0.5], [1.0 + 1e-3, -0.5], [1.0, -0.5]])
    q = np.vstack([p[:6], spike, p[6:]])
    clean, islands = classify_outlines([q])
    assert len(clean[0]) == len(p)
    assert polygon_area(clean[0]) == pytest.approx(4.0)
    assert clean[0][:, 0].max() == pytest.approx(1.0)


# --------------------------------------------------------------------------- pairing
def test_unequal_island_counts_say_which():
    src = [square(0, 0, 1), square(3, 0, 1)]
    tgt = [square(0, 0, 1)]
    with pytest.raises(ValueError, match="source has 2 islands, target has 1 island"):
        compatible_islands(src, tgt)


def test_unequal_hole_counts_say_which():
    src = [square(0, 0, 1), square(5, 0, 1), square(5, 0, 0.5)]
    tgt = [square(5, 0, 1), square(0, 0, 1)]
    with pytest.raises(ValueError, match="island 1: source has 1 hole, target has 0 holes"):
        compatible_islands(src, tgt)


def test_pairing_by_position_and_by_order():
    src = [square(0, 0, 1), ellipse(4, 0, 1, 1)]
    tgt = [ellipse(4.2, 0.1, 1.1, 0.9), square(0.1, 0, 1.2)]   # listed the other way round
    s, si = classify_outlines(src)
    t, ti = classify_outlines(tgt)
    auto = pair_islands(s, si, t, ti)
    assert [(p.source.outer, p.target.outer) for p in auto] == [(0, 1), (1, 0)]
    order = pair_islands(s, si, t, ti, pairing="order")
    assert [(p.source.outer, p.target.outer) for p in order] == [(0, 0), (1, 1)]
    with pytest.raises(ValueError, match="pairing must be"):
        pair_islands(s, si, t, ti, pairing="area")


def test_holes_pair_by_position_inside_their_island():
    src = [square(0, 0, 2), ellipse(-1, 0, 0.4, 0.4), ellipse(1, 0, 0.5, 0.3)]
    tgt = [ellipse(1.2, 0.1, 0.3, 0.5), square(0, 0, 2.5), ellipse(-1.1, 0, 0.5, 0.5)]
    s, si = classify_outlines(src)
    t, ti = classify_outlines(tgt)
    (p,) = pair_islands(s, si, t, ti)
    assert (p.source.outer, p.target.outer) == (0, 1)
    assert list(zip(p.source.holes, p.target.holes)) == [(1, 2), (2, 0)]


# --------------------------------------------------------------------------- cuts and the welded mesh
def test_annulus_two_cuts_two_pieces():
    src = [square(0, 0, 1, n_side=6), ellipse(-0.3, 0.2, 0.3, 0.3, n=20, ccw=False)]
    tgt = [ellipse(0.2, 0, 1.4, 1.0, n=30), square(0.5, -0.2, 0.25, n_side=4)]
    keep = [p.copy() for p in src + tgt]
    r = compatible_islands(src, tgt, max_edge=0.4)
    assert all(np.array_equal(a, b) for a, b in zip(src + tgt, keep)), "input modified"
    (isl,) = r.islands
    assert isl.n_pieces == 2 and isl.cuts.shape == (2, 2)
    assert_valid(r, src, tgt)
    assert_no_flips(r)
    # each cut joins the hole loop to the outer loop, at the same vertices in both shapes
    outer, hole = (set(lp.tolist()) for lp in isl.loops)
    for a, b in isl.cuts:
        assert {a in hole, b in hole} == {True, False} and (a in outer or b in outer)


def test_three_holes_six_cuts_four_pieces():
    src = [square(0, 0, 2, n_side=8)] + [ellipse(x, 0, 0.35, 0.5, n=16) for x in (-1.2, 0, 1.2)]
    tgt = [ellipse(0, 0, 2.6, 2.0, n=48)] + [ellipse(x, y, 0.4, 0.4, n=16) for x, y in ((-1.3, 0.3), (0, -0.5),
                                                                                       (1.2, 0.4))]
    r = compatible_islands(src, tgt, max_edge=0.5)
    (isl,) = r.islands
    assert isl.n_pieces == 4 and len(isl.cuts) == 6
    assert len(np.unique(isl.cuts)) == 12                # no two cuts share an end
    assert_valid(r, src, tgt)
    assert_no_flips(r)


def test_cut_island_pieces_are_simple_and_share_cut_points():
    outer = square(0, 0, 1, n_side=5)
    hole = ellipse(0.1, 0, 0.4, 0.3, n=18)[::-1].copy()      # clockwise
    tgt_outer = outer * [1.3, 0.8]
    tgt_hole = hole * 0.8 + [0.2, 0.1]
    pcs = cut_island([outer, hole], [tgt_outer, tgt_hole])
    assert len(pcs.pieces) == 2 and len(pcs.cuts) == 2
    used = np.concatenate(pcs.pieces)
    # every outline vertex in exactly one piece except the four cut ends (in two); cut points in two
    cnt = np.bincount(used, minlength=len(pcs.source_points))
    ends = np.concatenate([c.ends for c in pcs.cuts])
    inner = np.concatenate([c.inner for c in pcs.cuts])
    assert np.all(cnt[ends] == 2) and np.all(cnt[inner] == 2) and len(inner) > 0
    rest = np.setdiff1d(np.arange(len(cnt)), np.concatenate([ends, inner]))
    assert np.all(cnt[rest] == 1)
    for f in pcs.pieces:
        assert polygon_area(pcs.source_points[f]) > 0 and polygon_area(pcs.target_points[f]) > 0
    # same fractions along each cut in both shapes
    for c in pcs.cuts:
        a, b = c.ends
        fs = np.linalg.norm(pcs.source_points[c.inner] - pcs.source_points[a], axis=1)
        fs /= np.linalg.norm(pcs.source_points[b] - pcs.source_points[a])
        ft = np.linalg.norm(pcs.target_points[c.inner] - pcs.target_points[a], axis=1)
        ft /= np.linalg.norm(pcs.target_points[b] - pcs.target_points[a])
        np.testing.assert_allclose(fs, ft, atol=1e-12)


def test_island_inside_a_hole_is_its_own_island():
    src = [square(0, 0, 0.2, n_side=2), square(0, 0, 2, n_side=4), ellipse(0, 0, 1, 1, n=24)]
    tgt = [ellipse(0.1, 0, 2.2, 1.8, n=32), square(0.1, 0, 1, n_side=4), ellipse(0.1, 0, 0.3, 0.25, n=12)]
    r = compatible_islands(src, tgt, max_edge=0.5)
    got = sorted((i.source_outline, i.target_outline, tuple(i.source_holes), tuple(i.target_holes))
                 for i in r.islands)
    assert got == [(0, 2, (), ()), (1, 0, (2,), (1,))]
    assert_valid(r, src, tgt)
    assert_no_flips(r)


def test_max_edge_bounds_the_outline_edges_or_is_off():
    src = [square(0, 0, 1), ellipse(0, 0, 0.4, 0.4, n=12)]
    tgt = [ellipse(0, 0, 1.2, 1.0, n=16), square(0.1, 0, 0.3)]
    r = compatible_islands(src, tgt, max_edge=0.5)
    E = boundary_edges(r.triangles)
    assert np.linalg.norm(r.source_points[E[:, 1]] - r.source_points[E[:, 0]], axis=1).max() <= 0.5 + 1e-12
    assert_valid(r, src, tgt)
    off = compatible_islands(src, tgt, max_edge=float("inf"))
    assert len(boundary_edges(off.triangles)) < len(E)
    assert_valid(off, src, tgt)
    with pytest.raises(ValueError, match="max_edge must be"):
        compatible_islands(src, tgt, max_edge=-1.0)


def test_orientation_of_the_input_does_not_matter():
    src = [square(0, 0, 1, n_side=4), ellipse(0, 0, 0.4, 0.4, n=16)]
    tgt = [ellipse(0, 0, 1.2, 1.0, n=32), square(0.1, 0, 0.3, n_side=3)]
    r1 = compatible_islands(src, tgt, max_edge=0.5)
    r2 = compatible_islands([p[::-1] for p in src], [p[::-1] for p in tgt[::-1]], max_edge=0.5)
    assert_valid(r2, [p[::-1] for p in src], [p[::-1] for p in tgt[::-1]])
    assert r1.islands[0].n_pieces == r2.islands[0].n_pieces == 2


# --------------------------------------------------------------------------- glyphs of the built-in font
GLYPH_PAIRS = [("i", "j", 2, 0), ("O", "Q", 1, 1), ("A", "R", 1, 1), ("B", "8", 1, 2), ("mix", "nit", 4, 0)]


@functools.lru_cache(maxsize=None)
def glyph_morph(a, b):
    return compatible_islands(glyph_outlines(a), glyph_outlines(b), names=(f"text '{a}'", f"text '{b}'"))


@pytest.mark.parametrize("a,b,islands,holes", GLYPH_PAIRS, ids=[f"{p[0]}->{p[1]}" for p in GLYPH_PAIRS])
def test_glyph_pairs(a, b, islands, holes):
    src, tgt = glyph_outlines(a), glyph_outlines(b)
    r = glyph_morph(a, b)
    assert len(r.islands) == islands
    assert sum(len(i.source_holes) for i in r.islands) == holes
    assert [i.n_pieces for i in r.islands] == [len(i.source_holes) + 1 for i in r.islands]
    assert_valid(r, src, tgt, spacing=0.1)
    assert_no_flips(r)


def test_glyph_i_to_j_pairs_dot_with_dot():
    r = glyph_morph("i", "j")
    for isl in r.islands:                       # dots are the small islands of both letters
        S = r.source_points[isl.vertices]
        G = r.target_points[isl.vertices]
        assert (np.ptp(S[:, 1]) < 0.2) == (np.ptp(G[:, 1]) < 0.2)


def test_glyph_word_pairs_letters_in_place_whatever_the_spline_order():
    s, si = classify_outlines(glyph_outlines("mix"))
    t, ti = classify_outlines(glyph_outlines("nit")[::-1])          # splines listed last to first
    assert [(p.source.outer, p.target.outer) for p in pair_islands(s, si, t, ti)] == [(0, 3), (1, 2), (2, 1), (3, 0)]
    s, si = classify_outlines(glyph_outlines("bad")[::-1])
    t, ti = classify_outlines(glyph_outlines("pod"))
    got = [(p.source.outer, p.target.outer, p.source.holes, p.target.holes) for p in pair_islands(s, si, t, ti)]
    assert sorted(got) == [(1, 4, [0], [5]), (3, 2, [2], [3]), (5, 0, [4], [1])]


def test_glyph_island_count_mismatch():
    with pytest.raises(ValueError, match="text 'i' has 2 islands, text 'o' has 1 island"):
        compatible_islands(glyph_outlines("i"), glyph_outlines("o"), names=("text 'i'", "text 'o'"))
    with pytest.raises(ValueError, match="island 0: text 'B' has 2 holes, text 'O' has 1 hole"):
        compatible_islands(glyph_outlines("B"), glyph_outlines("O"), names=("text 'B'", "text 'O'"))


# --------------------------------------------------------------------------- welding and the data file
def test_weld_merges_points_equal_in_both_shapes_only():
    S1 = np.array([[0, 0], [1, 0], [0, 1]], float)
    S2 = np.array([[1, 0], [1, 1], [0, 1]], float) + 1e-13     # shares the edge (1,0)-(0,1), rounding apart
    G1, G2 = S1 * 2, S2 * 2
    G2b = G2.copy()
    G2b[0] += 0.5                                              # same source point, other target point
    S, G, T, maps = weld_pieces([(S1, G1, [[0, 1, 2]]), (S2, G2, [[0, 1, 2]])])
    assert len(S) == 4 and maps[0].tolist() == [0, 1, 2] and maps[1].tolist() == [1, 3, 2]
    assert T.tolist() == [[0, 1, 2], [1, 3, 2]]
    S, G, T, maps = weld_pieces([(S1, G1, [[0, 1, 2]]), (S2, G2b, [[0, 1, 2]])])
    assert len(S) == 5


def test_glyph_data_is_what_the_generator_writes(tmp_path):
    """scripts/dump_glyphs.py (bpy in a separate process) reproduces tests/data/2d/glyphs.npz."""
    if importlib.util.find_spec("bpy") is None:
        pytest.skip("the bpy module is not installed")
    out = tmp_path / "glyphs.npz"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "bur"))
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "dump_glyphs.py"), "--out", str(out)],
                         capture_output=True, text=True, env=env, timeout=300)
    assert res.returncode == 0, res.stderr
    with np.load(out) as new, np.load(GLYPHS) as old:
        assert sorted(new.files) == sorted(old.files)
        for key in old.files:
            if old[key].dtype.kind == "f":
                np.testing.assert_allclose(new[key], old[key], rtol=0, atol=1e-12, err_msg=key)
            else:
                assert np.array_equal(new[key], old[key]), key
    assert not list(tmp_path.glob("*.tmp.npz"))


def test_bent_cut_goes_around_what_blocks_the_straight_one():
    outer = square(0, 0, 2, n_side=4)                     # corners and side midpoints, counter-clockwise
    hole = square(0, 0, 0.5)[::-1].copy()                 # clockwise
    isl = _Island([outer, hole], [outer * 1.1, hole * 1.1])
    v = 16 + int(np.argmin(np.linalg.norm(hole - [-0.5, 0.5], axis=1)))    # hole's top-left corner
    w = int(np.argmin(np.linalg.norm(outer - [2, 0], axis=1)))             # middle of the right side
    V, W = np.array([v]), np.array([w])
    for key, X in isl.shapes():                            # the straight cut would enter the hole
        ok, _ = _admissible(isl, key, V, W, 0.5 * (X[V] + X[W]), [])
        assert not ok[0]
    bent, bv, bw, ms, mg, cost = _bent_pool(isl, V, W, [], [])
    assert bent.tolist() == [True] and bv.tolist() == [v] and bw.tolist() == [w]
    for M, X in ((ms, isl.S), (mg, isl.G)):               # the bend passes above the hole
        assert M[0, 1] > X[v, 1]
    ps, pg = _cut_points(isl, v, w, ms[0], mg[0], True)
    assert len(ps) == len(pg) >= 3
    assert any(np.allclose(p, ms[0]) for p in ps) and any(np.allclose(p, mg[0]) for p in pg)


def test_mesh_check_allows_collinear_boundary_points_and_finds_cracks():
    S = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0]], float)
    G = S * [2.0, 1.0]
    loop = [np.arange(4)]
    (got,) = _check_mesh(S, G, np.array([[0, 1, 2], [0, 2, 3]]), loop, "square")
    assert got.tolist() == [0, 1, 2, 3]
    (got,) = _check_mesh(S, G, np.array([[0, 4, 3], [4, 1, 2], [4, 2, 3]]), loop, "square")
    assert got.tolist() == [0, 4, 1, 2, 3]
    G_off = G.copy()
    G_off[4, 1] = 0.1                                   # not on the edge in the target
    with pytest.raises(RuntimeError, match="internal error"):
        _check_mesh(S, G_off, np.array([[0, 4, 3], [4, 1, 2], [4, 2, 3]]), loop, "square")
    S2 = np.vstack([S[:4], S[[0, 2]]])                  # the diagonal not welded: a crack
    with pytest.raises(RuntimeError, match="internal error"):
        _check_mesh(S2, S2 * 2, np.array([[0, 1, 2], [4, 5, 3]]), loop, "square")
    with pytest.raises(RuntimeError, match="flipped or degenerate in the target"):
        _check_mesh(S[:4], S[:4] * [1, -1], np.array([[0, 1, 2], [0, 2, 3]]), loop, "square")
