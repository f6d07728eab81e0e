"""Joint refit of the interior of one shape towards its worst triangles (core/planar/shape_refit.py)."""
import numpy as np
import pytest

from core.planar.compatible import check_compatible, compatible_triangulation
from core.planar.contours import match_contours
from core.planar.shape_refit import refit_shape, soft_max_condition
from core.planar.triangulate import constrained_delaunay, signed_areas, triangle_angles


def _grid(k=7, jitter=0.3, seed=1):
    """A k x k grid of the unit square, boundary vertices first, the interior jittered."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0, 1, k)
    X, Y = np.meshgrid(u, u, indexing="ij")
    ij = np.array([(i, j) for i in range(k) for j in range(k)])
    on_b = (ij == 0).any(1) | (ij == k - 1).any(1)
    # boundary first, in counter-clockwise order
    ring = [(i, 0) for i in range(k)] + [(k - 1, j) for j in range(1, k)] + \
        [(i, k - 1) for i in range(k - 2, -1, -1)] + [(0, j) for j in range(k - 2, 0, -1)]
    inner = [tuple(x) for x in ij[~on_b]]
    order = ring + inner
    index = {v: m for m, v in enumerate(order)}
    P = np.array([[X[v], Y[v]] for v in order])
    h = 1.0 / (k - 1)
    P[len(ring):] += rng.uniform(-jitter, jitter, (len(inner), 2)) * h
    T = []
    for i in range(k - 1):
        for j in range(k - 1):
            a, b, c, d = index[(i, j)], index[(i + 1, j)], index[(i + 1, j + 1)], index[(i, j + 1)]
            T += [(a, b, c), (a, c, d)]
    T = np.array(T)
    assert (signed_areas(P, T) > 0).all()
    return P, T, len(ring)


def test_gradient_matches_finite_differences():
    P, T, n = _grid(5)
    F, g = soft_max_condition(P, T, 20.0)
    h = 1e-7
    for v in (n, n + 3, len(P) - 1):
        for c in range(2):
            Y = P.copy()
            Y[v, c] += h
            assert abs((soft_max_condition(Y, T, 20.0)[0] - F) / h - g[v, c]) < 1e-4 * max(1.0, abs(g[v, c]))


def test_soft_max_is_close_to_the_worst_condition_number_and_infinite_when_inverted():
    P, T, n = _grid(5)
    S = ((P[T[:, 1]] - P[T[:, 0]]) ** 2).sum(1) + ((P[T[:, 2]] - P[T[:, 1]]) ** 2).sum(1) + \
        ((P[T[:, 0]] - P[T[:, 2]]) ** 2).sum(1)
    kappa = S / (4 * np.sqrt(3) * signed_areas(P, T))
    F, _ = soft_max_condition(P, T, 200.0)
    assert np.log(kappa.max()) <= F <= np.log(kappa.max()) + np.log(len(T)) / 200.0 + 1e-12
    Y = P.copy()
    Y[n] = Y[T[np.nonzero((T == n).any(1))[0][0]]].sum(0) * 10       # far outside its ring
    assert soft_max_condition(Y, T, 20.0) == (np.inf, None)


def test_refit_raises_the_smallest_angle_keeps_the_boundary_and_every_triangle_positive():
    P, T, n = _grid(8, jitter=0.45)
    before = triangle_angles(P, T).min()
    X, b, a = refit_shape(P, T, n)
    assert b == pytest.approx(before)
    assert a > b + np.radians(5)                                    # a jittered grid opens well
    assert triangle_angles(X, T).min() == pytest.approx(a)
    assert np.array_equal(X[:n], P[:n])
    assert (signed_areas(X, T) > 0).all()


def test_refit_moves_only_the_movable_vertices_and_never_lowers_the_angle():
    P, T, n = _grid(8, jitter=0.45, seed=4)
    movable = np.zeros(len(P), dtype=bool)
    movable[n:n + 5] = True
    X, b, a = refit_shape(P, T, n, movable=movable)
    moved = np.any(X != P, axis=1)
    assert not moved[~movable].any()
    assert triangle_angles(X, T).min() >= triangle_angles(P, T).min() - 1e-12
    # a mesh already at its best: returned unchanged
    X2, b2, a2 = refit_shape(X, T, n, iterations=0)
    assert X2 is X and a2 == b2


def test_refit_keeps_a_mesh_without_interior_vertices():
    t = np.linspace(0, 2 * np.pi, 9, endpoint=False)
    P = np.column_stack([np.cos(t), np.sin(t)])
    T = constrained_delaunay(P)
    X, b, a = refit_shape(P, T, len(P))
    assert X is P


def test_pipeline_refit_keeps_the_result_compatible_on_an_anisotropic_pair(shared_data):
    d = shared_data / "2d" / "shape_structure_2d" / "polygons"
    a2, b2 = match_contours(np.load(d / "horse-7_points.npy"), np.load(d / "deer-14_points.npy"))
    on = compatible_triangulation(a2, b2, kernel="numpy")
    off = compatible_triangulation(a2, b2, kernel="numpy", shape_refit=False)
    for ct in (on, off):
        check_compatible(ct)
    assert on.stats["min_angle_final"] > off.stats["min_angle_final"]


def test_compiled_refit_takes_the_numpy_steps():
    pytest.importorskip("numba")
    P, T, n = _grid(8, jitter=0.45, seed=2)
    path_np, path_c = [], []
    X_np, b_np, a_np = refit_shape(P, T, n, path=path_np, check=20)
    X_c, b_c, a_c = refit_shape(P, T, n, path=path_c, check=20, compiled=True)
    assert a_np > b_np
    assert b_c == b_np and a_c == pytest.approx(a_np, abs=1e-9)
    assert len(path_c) == len(path_np) > 1
    for Yn, Yc in zip(path_np, path_c):
        assert np.allclose(Yn, Yc, atol=1e-9, rtol=0)
    # an inverted triangle: both measures say so
    from core.engine import jit
    kern = jit.kernels("planar.shape_refit_kernel")
    Y = P.copy()
    Y[n] = Y[T[np.nonzero((T == n).any(1))[0][0]]].sum(0) * 10
    e0, e1, e2 = (Y[T[:, 1]] - Y[T[:, 2]], Y[T[:, 2]] - Y[T[:, 0]], Y[T[:, 0]] - Y[T[:, 1]])
    assert kern.condition_of_edges(e0, e1, e2, T.astype(np.int64), 20.0, np.empty((len(Y), 2))) == np.inf
    F, g = soft_max_condition(P, T, 20.0)
    gc = np.empty((len(P), 2))
    e0, e1, e2 = (P[T[:, 1]] - P[T[:, 2]], P[T[:, 2]] - P[T[:, 0]], P[T[:, 0]] - P[T[:, 1]])
    assert kern.condition_of_edges(e0, e1, e2, T.astype(np.int64), 20.0, gc) == pytest.approx(F, rel=1e-13)
    assert np.allclose(gc, g, rtol=1e-12, atol=1e-12)
