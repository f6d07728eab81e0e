"""Ear clipping and constrained Delaunay triangulation of one polygon (paper §3.1, Fig. 7)."""
import pathlib

import numpy as np
import pytest

from core.planar.contours import clean_polygon, signed_area
from core.planar.triangulate import (
    _incircle,
    constrained_delaunay,
    ear_clipping,
    edge_adjacency,
    lawson_flip,
    min_angle,
    signed_areas,
    triangle_angles,
)

DATA = pathlib.Path(__file__).parent / "data" / "2d" / "shape_structure_2d"


def shapes():
    L = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 4], [0, 4]], float)
    T = np.array([[1, 0], [2, 0], [2, 3], [3, 3], [3, 4], [0, 4], [0, 3], [1, 3]], float)
    U = np.array([[0, 0], [3, 0], [3, 3], [2, 3], [2, 1], [1, 1], [1, 3], [0, 3]], float)
    spike = np.array([[0, 0], [4, 0], [4, 1], [2.05, 1], [2, 9], [1.95, 1], [0, 1]], float)
    t = np.linspace(0, 2 * np.pi, 50, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    # polygon with collinear runs (staircase, like a pixel contour)
    stair = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [3, 1], [2, 1], [2, 2], [1, 2], [1, 3],
                      [0, 3], [0, 2], [0, 1]], float)
    comb = [[0, 0], [9, 0], [9, 1]]
    for k in range(4):
        x = 8 - 2 * k
        comb += [[x, 1], [x, 4], [x - 1, 4], [x - 1, 1]]
    comb += [[0, 1]]
    return {"L": L, "T": T, "U": U, "spike": spike, "circle": circle, "stair": stair,
            "comb": np.array(comb, float)}


def _check(p, tris):
    tris = np.asarray(tris)
    assert tris.shape == (len(p) - 2, 3)
    ar = signed_areas(p, tris)
    assert ar.min() > 0
    assert np.isclose(ar.sum(), signed_area(p), rtol=1e-12)
    # every polygon edge is a triangle edge with the polygon on its left
    nt, _ = edge_adjacency(tris)
    tt, kk = np.nonzero(nt < 0)
    u, v = tris[tt, kk], tris[tt, (kk + 1) % 3]
    assert sorted(zip(u.tolist(), v.tolist())) == [(i, (i + 1) % len(p)) for i in range(len(p))]


def _non_delaunay_edges(p, tris):
    nt, ne = edge_adjacency(tris)
    t0, k = np.nonzero(nt >= 0)
    t1, e1 = nt[t0, k], ne[t0, k]
    a, b, c = tris[t0, k], tris[t0, (k + 1) % 3], tris[t0, (k + 2) % 3]
    d = tris[t1, (e1 + 2) % 3]
    return int((_incircle(*p[a].T, *p[b].T, *p[c].T, *p[d].T) > 0).sum())


@pytest.mark.parametrize("name", list(shapes()))
def test_ear_clipping_valid(name):
    p = clean_polygon(shapes()[name])
    _check(p, ear_clipping(p))


@pytest.mark.parametrize("name", list(shapes()))
def test_constrained_delaunay_valid_and_delaunay(name):
    p = clean_polygon(shapes()[name])
    T = constrained_delaunay(p)
    _check(p, T)
    assert _non_delaunay_edges(p, T) == 0


def test_ear_clipping_cw_input_after_clean():
    p = shapes()["U"][::-1]
    q = clean_polygon(p)
    _check(q, ear_clipping(q))


def test_lawson_respects_fixed_edges():
    t = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    p = np.column_stack([np.cos(t), 0.3 * np.sin(t)])
    E = ear_clipping(p)
    D = lawson_flip(p, E)
    fixed = [(0, 6)]
    # put the (non-Delaunay) long chord 0-6 in a fan from vertex 0 and keep it
    fan = np.array([[0, i, i + 1] for i in range(1, 11)])
    F = lawson_flip(p, fan, fixed_edges=fixed)
    _check(p, F)
    edges = {tuple(sorted(e)) for tri in F for e in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0]))}
    assert (0, 6) in edges
    assert min_angle(p, D) >= min_angle(p, F) - 1e-9


def test_delaunay_beats_ear_clipping_min_angle():
    p = clean_polygon(shapes()["circle"] * [3.0, 1.0])
    assert min_angle(p, constrained_delaunay(p)) > min_angle(p, ear_clipping(p)) + 1.0


def test_triangle_angles_sum_to_pi():
    p = clean_polygon(shapes()["comb"])
    ang = triangle_angles(p, constrained_delaunay(p))
    assert np.allclose(ang.sum(1), np.pi)


def test_large_polygon_fast():
    import time
    t = np.linspace(0, 2 * np.pi, 5000, endpoint=False)
    r = 1 + 0.3 * np.cos(7 * t)
    p = np.column_stack([r * np.cos(t), r * np.sin(t)])
    t0 = time.perf_counter()
    T = constrained_delaunay(p)
    assert time.perf_counter() - t0 < 20.0
    _check(p, T)


@pytest.mark.parametrize("path", sorted(DATA.glob("*_points.txt")), ids=lambda p: p.stem)
def test_bundled_real_polygons(path):
    p = clean_polygon(np.loadtxt(path))
    for T in (ear_clipping(p), constrained_delaunay(p)):
        _check(p, T)


def test_shared_real_contours(shared_data):
    d = shared_data / "2d" / "mpeg7_ce_shape1" / "contours"
    for f in sorted(d.glob("*_n256.npy")):
        p = clean_polygon(np.load(f))
        T = constrained_delaunay(p)
        _check(p, T)
        assert _non_delaunay_edges(p, T) == 0
