"""Compiled simultaneous flips (core/planar/flip_kernel.py) against the vectorised flip_pass."""
import numpy as np
import pytest

from core.planar.smoothing import flip_pass
from core.planar.triangulate import signed_areas, triangle_angles


def _meshes(k=9, seed=3):
    """A k x k grid of the unit square cut along random diagonals, its interior jittered, and a
    sheared, jittered copy: two compatible meshes with many edges worth flipping."""
    rng = np.random.default_rng(seed)
    u = np.linspace(0, 1, k)
    X, Y = np.meshgrid(u, u, indexing="ij")
    P = np.column_stack([X.ravel(), Y.ravel()])
    inner = ((P > 0) & (P < 1)).all(1)
    P[inner] += rng.uniform(-0.3, 0.3, (inner.sum(), 2)) / (k - 1)
    T = []
    for i in range(k - 1):
        for j in range(k - 1):
            a, b, c, d = i * k + j, (i + 1) * k + j, (i + 1) * k + j + 1, i * k + j + 1
            T += [(a, b, c), (a, c, d)] if rng.random() < 0.5 else [(a, b, d), (b, c, d)]
    T = np.array(T)
    Q = P @ np.array([[1.0, 0.0], [0.6, 1.0]])
    Q[inner] += rng.uniform(-0.2, 0.2, (inner.sum(), 2)) / (k - 1)
    assert (signed_areas(P, T) > 0).all() and (signed_areas(Q, T) > 0).all()
    return P, Q, T


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_compiled_flips_are_the_vectorised_flips(seed):
    pytest.importorskip("numba")
    P, Q, T = _meshes(seed=seed)
    T_np, n_np = flip_pass(P, Q, T)
    T_c, n_c = flip_pass(P, Q, T, compiled=True)
    assert n_np > 10
    assert n_c == n_np and np.array_equal(T_c, T_np)
    assert min(triangle_angles(P, T_c).min(), triangle_angles(Q, T_c).min()) > \
        min(triangle_angles(P, T).min(), triangle_angles(Q, T).min())
    # the first round only around some triangles, and few rounds
    around = np.zeros(len(T), dtype=bool)
    around[: len(T) // 3] = True
    T_np, n_np = flip_pass(P, Q, T, max_rounds=2, around=around)
    T_c, n_c = flip_pass(P, Q, T, max_rounds=2, around=around, compiled=True)
    assert 0 < n_c == n_np and np.array_equal(T_c, T_np)
