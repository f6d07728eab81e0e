"""The flip-free symmetric Dirichlet refit with an angle floor (core.planar.distortion)."""
import numpy as np
import pytest
from datapaths import TEST_DATA

from core import compatible_triangulation_from_contours
from core.planar.distortion import refit_both, refit_interior, stretch, symmetric_dirichlet
from core.planar.triangulate import signed_areas, triangle_angles

BUNDLED = TEST_DATA / "2d" / "shape_structure_2d"


@pytest.fixture(scope="module")
def elephants():
    a, b = (np.loadtxt(BUNDLED / f"{n}_points.txt") for n in ("elephant-16", "elephant-19"))
    ct = compatible_triangulation_from_contours(a, b)
    return ct.source_points, ct.target_points, ct.triangles, ct.n_boundary


def _min_angle(X, T):
    return triangle_angles(X, T).min()


def test_refit_with_the_floor_keeps_the_smallest_angle_and_every_triangle_positive(elephants):
    P, Q, T, n = elephants
    floor = min(_min_angle(P, T), _min_angle(Q, T))
    P2, Q2 = refit_both(P, Q, T, n)
    assert np.array_equal(P2[:n], P[:n]) and np.array_equal(Q2[:n], Q[:n])     # the outlines stay
    assert signed_areas(P2, T).min() > 0 and signed_areas(Q2, T).min() > 0
    assert min(_min_angle(P2, T), _min_angle(Q2, T)) >= floor - 1e-12
    assert np.median(stretch(P2, Q2, T)) < 0.9 * np.median(stretch(P, Q, T))
    assert symmetric_dirichlet(P2, Q2, T)[0] < symmetric_dirichlet(P, Q, T)[0]


def test_without_the_floor_the_refit_costs_minimum_angle(elephants):
    """Why the floor exists: the unconstrained refit lowers the energy further but sharpens some
    triangle below the mesh's smallest angle (still none inverted)."""
    P, Q, T, n = elephants
    Q2, e0, e1 = refit_interior(P, Q, T, n, iterations=60)
    Q3, _, e2 = refit_interior(P, Q, T, n, iterations=60, min_angle=_min_angle(Q, T))
    assert signed_areas(Q2, T).min() > 0 and e1 < e0 and e2 < e0
    assert _min_angle(Q2, T) < _min_angle(Q, T) - np.radians(1.0)
    assert _min_angle(Q3, T) >= _min_angle(Q, T) - 1e-12


def test_stretch_is_the_singular_value_ratio_of_the_triangle_maps():
    rng = np.random.default_rng(5)
    u = np.linspace(0, 1, 8)
    P = np.column_stack([np.repeat(u, 8), np.tile(u, 8)]) + 0.02 * rng.standard_normal((64, 2))
    T = np.array([(i * 8 + j, i * 8 + j + 8, i * 8 + j + 9) for i in range(7) for j in range(7)] +
                 [(i * 8 + j, i * 8 + j + 9, i * 8 + j + 1) for i in range(7) for j in range(7)])
    Q = P @ np.array([[1.5, 0.3], [-0.2, 0.7]]) + 0.01 * rng.standard_normal(P.shape)
    J = np.stack([Q[T[:, 1]] - Q[T[:, 0]], Q[T[:, 2]] - Q[T[:, 0]]], axis=2) @ np.linalg.inv(
        np.stack([P[T[:, 1]] - P[T[:, 0]], P[T[:, 2]] - P[T[:, 0]]], axis=2))
    s = np.linalg.svd(J, compute_uv=False)
    assert np.allclose(stretch(P, Q, T), s[:, 0] / s[:, 1], rtol=1e-9)
    assert np.allclose(stretch(P, P, T), 1.0)
