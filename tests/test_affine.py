"""Per-simplex maps and factorisations (paper §2.1, eqs. 1-3)."""
import numpy as np
import pytest

from core.engine import jit
from core.engine.affine import affine_maps, batched_det, batched_inv, polar_decomposition, proper_svd

rng = np.random.default_rng(7)


@pytest.mark.parametrize("d", [2, 3])
def test_affine_map_sends_source_edges_to_target_edges(d):
    p = rng.normal(size=(d + 1, d))
    a_true = rng.normal(size=(d, d))
    q = p @ a_true.T + rng.normal(size=d)  # eq. 1: translation drops out
    a = affine_maps(p, q, np.arange(d + 1)[None])
    assert np.allclose(a[0], a_true, atol=1e-12)


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("d", [2, 3])
def test_polar_factors_are_rotation_times_spd(d, compiled):
    if compiled and not jit.available():
        pytest.skip("numba is not installed")
    a = rng.normal(size=(500, d, d))
    a[batched_det(a) < 0, 0] *= -1  # det > 0
    r, s = polar_decomposition(a, compiled=compiled)
    assert np.allclose(r @ s, a, atol=1e-12)
    assert np.allclose(np.swapaxes(r, 1, 2) @ r, np.eye(d), atol=1e-12)
    assert np.allclose(np.linalg.det(r), 1.0, atol=1e-12)
    assert np.allclose(s, np.swapaxes(s, 1, 2))
    assert np.all(np.linalg.eigvalsh(s) > 0)
    # R is the rotation nearest to A: it matches U V^T of the SVD
    u, _, vt = np.linalg.svd(a)
    assert np.allclose(r, u @ vt, atol=1e-10)


@pytest.mark.parametrize("compiled", [False, True])
@pytest.mark.parametrize("d", [2, 3])
def test_polar_of_flipped_map_keeps_a_proper_rotation(d, compiled):
    if compiled and not jit.available():
        pytest.skip("numba is not installed")
    a = np.eye(d)[None].repeat(3, axis=0)
    a[0, 0, 0] = -2.0  # a reflection with stretch
    a[2] = 0.0  # degenerate
    r, s = polar_decomposition(a, compiled=compiled)
    assert np.allclose(np.linalg.det(r), 1.0)
    assert np.allclose(r @ s, a)
    assert np.min(np.linalg.eigvalsh(s[0])) < 0  # the flip is in S, never a reflection in R
    assert np.allclose(r[1], np.eye(d)) and np.allclose(s[1], np.eye(d))


def test_compiled_polar_agrees_with_numpy():
    if not jit.available():
        pytest.skip("numba is not installed")
    a = np.eye(3) + 0.4 * rng.normal(size=(2000, 3, 3))
    a[::7, 0] *= -1  # some flipped maps: the SVD fallback of both paths
    for x, y in zip(polar_decomposition(a, compiled=True), polar_decomposition(a, compiled=False)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)


def test_proper_svd_has_rotations_and_positive_sigma_for_positive_det():
    a = rng.normal(size=(200, 3, 3))
    a[batched_det(a) < 0, 0] *= -1
    u, sig, vt = proper_svd(a)
    assert np.allclose(np.linalg.det(u), 1) and np.allclose(np.linalg.det(vt), 1)
    assert np.all(sig > 0)
    assert np.allclose(u @ (sig[:, :, None] * vt), a)


@pytest.mark.parametrize("d", [2, 3])
def test_batched_inverse_and_determinant_closed_forms(d):
    a = rng.normal(size=(100, d, d))
    assert np.allclose(batched_det(a), np.linalg.det(a))
    assert np.allclose(batched_inv(a) @ a, np.eye(d), atol=1e-8)
