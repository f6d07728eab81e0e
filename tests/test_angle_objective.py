"""Smooth maximum of the corner cotangents, the joint refit's angle objective
(core/planar/angle_objective.py)."""
import numpy as np
import pytest

from core.planar.angle_objective import soft_max_cotangent
from core.planar.shape_refit import refit_shape
from core.planar.triangulate import signed_areas, triangle_angles
from tests.test_shape_refit import _grid


def _cotangents(X, T):
    return 1.0 / np.tan(triangle_angles(X, T))


def test_gradient_matches_central_differences():
    P, T, n = _grid(5, jitter=0.4)
    F, g = soft_max_cotangent(P, T, 10.0)
    h = 1e-6
    for v in (0, n, n + 3, len(P) - 1):
        for c in range(2):
            Yp, Ym = P.copy(), P.copy()
            Yp[v, c] += h
            Ym[v, c] -= h
            fd = (soft_max_cotangent(Yp, T, 10.0)[0] - soft_max_cotangent(Ym, T, 10.0)[0]) / (2 * h)
            assert fd == pytest.approx(g[v, c], rel=1e-5, abs=1e-6)


def test_soft_max_bounds_the_cotangent_of_the_smallest_angle():
    P, T, _ = _grid(6, jitter=0.45, seed=3)
    top = _cotangents(P, T).max()                   # cot of the smallest angle of the mesh
    assert top == pytest.approx(1.0 / np.tan(triangle_angles(P, T).min()))
    for p in (5.0, 50.0):
        F, _ = soft_max_cotangent(P, T, p)
        assert top <= F <= top + np.log(3 * len(T)) / p + 1e-12


def test_never_accepts_a_triangle_that_is_not_positive():
    P, T, n = _grid(5)
    v = n                                          # an interior vertex, moved onto a neighbour
    ring = T[(T == v).any(1)][0]
    a, b = [x for x in ring if x != v]
    for X in (P[a], P[a] + 3.0 * (P[a] + P[b] - 2 * P[v])):   # degenerate (zero area), then inverted
        Y = P.copy()
        Y[v] = X
        assert signed_areas(Y, T).min() <= 0
        assert soft_max_cotangent(Y, T, 20.0) == (np.inf, None)


def test_angle_refit_raises_the_smallest_angle_and_keeps_every_triangle_positive():
    P, T, n = _grid(8, jitter=0.45, seed=4)
    X, b, a = refit_shape(P, T, n, objective="angle", p=20.0)
    assert b == pytest.approx(triangle_angles(P, T).min())
    assert a > b + np.radians(20)
    assert np.array_equal(X[:n], P[:n])
    assert (signed_areas(X, T) > 0).all()
