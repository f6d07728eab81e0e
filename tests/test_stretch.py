"""Stretch paths S(t): linear (eq. 5) and log exp(t log S), alone and inside the morph."""
import numpy as np
import pytest
from scipy.linalg import fractional_matrix_power

from core import ARAPInterpolator, count_flipped
from core.engine.affine import rotation_2d
from core.engine.primitives import tetra_box, triangle_grid
from core.engine.stretch import eigen_stretch, stretch_at


def _spd(d, m, lo=0.1, hi=10.0, seed=0):
    """Random SPD matrices with eigenvalues log-uniform in [lo, hi]."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(m, d, d)))
    lam = np.exp(rng.uniform(np.log(lo), np.log(hi), size=(m, d)))
    return np.einsum("mij,mj,mkj->mik", q, lam, q)


@pytest.mark.parametrize("d", [2, 3])
def test_log_path_has_exact_endpoints_and_matches_the_matrix_power(d):
    s = _spd(d, 200)
    eig = eigen_stretch(s)
    assert np.abs(stretch_at(s, 0.0, "log", eig) - np.eye(d)).max() < 1e-12
    assert np.abs(stretch_at(s, 1.0, "log", eig) - s).max() < 1e-12 * np.abs(s).max()
    for t in (-0.5, 0.3, 1.5):
        ref = np.array([fractional_matrix_power(x, t).real for x in s[:20]])
        assert np.allclose(stretch_at(s, t, "log", eig)[:20], ref, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("d", [2, 3])
def test_log_path_stays_positive_definite_where_the_linear_path_does_not(d):
    s = _spd(d, 500, seed=d)
    for t in (-0.5, 1.5):
        lin = np.linalg.eigvalsh(stretch_at(s, t, "linear"))
        log = np.linalg.eigvalsh(stretch_at(s, t, "log"))
        assert np.any(lin.min(axis=1) <= 0)  # eigenvalues below 1/3 or above 3 exist
        assert log.min() > 0


def test_auto_is_linear_inside_and_log_outside():
    s = _spd(2, 50)
    for t in (0.0, 0.4, 1.0):
        assert np.array_equal(stretch_at(s, t, "auto"), stretch_at(s, t, "linear"))
    for t in (-0.5, 1.5):
        assert np.array_equal(stretch_at(s, t, "auto"), stretch_at(s, t, "log"))


def test_an_indefinite_stretch_keeps_the_linear_path_for_its_negative_eigenvalue():
    s = np.array([[[2.0, 0.0], [0.0, -0.5]]])  # a flipped input simplex (allow_flipped)
    got = stretch_at(s, 0.5, "log")[0]
    assert np.allclose(got, np.diag([np.sqrt(2.0), 0.25]))


def _squeezed_grid():
    """A grid stretched 4x along one axis and squeezed 4x along the other, then turned 70 degrees."""
    p, t = triangle_grid(12, 6, 2.0, 1.0)
    a = rotation_2d(np.deg2rad(70.0)) @ np.diag([4.0, 0.25])
    return p, p @ a.T, t


def test_extrapolated_frames_fold_with_the_linear_stretch_and_not_with_log():
    p, q, t = _squeezed_grid()
    lin = ARAPInterpolator(p, q, t, stretch="linear")
    log = ARAPInterpolator(p, q, t, stretch="log")
    auto = ARAPInterpolator(p, q, t)
    for x in (-0.5, 1.5):
        assert lin.flipped(x) == len(t)  # (1 - t) + t sigma < 0 for sigma = 4 at -0.5, 0.25 at 1.5
        assert log.flipped(x) == 0
        assert auto.flipped(x) == 0
    diag = np.linalg.norm(np.ptp(np.vstack([p, q]), axis=0))
    for m in (lin, log, auto):
        assert np.abs(m(0.0) - p).max() < 1e-9 * diag
        assert np.abs(m(1.0) - q).max() < 1e-9 * diag
    assert np.abs(auto(0.6) - lin(0.6)).max() < 1e-12 * diag
    assert np.abs(auto(1.5) - log(1.5)).max() < 1e-12 * diag


def test_log_stretch_in_3d_does_not_fold_a_squeezed_box():
    p, t = tetra_box(6, 4, 4, (2.0, 1.0, 1.0))
    q = p @ np.diag([4.0, 0.25, 1.0]).T
    assert ARAPInterpolator(p, q, t, stretch="linear").flipped(1.5) == len(t)
    m = ARAPInterpolator(p, q, t, stretch="log")
    assert m.flipped(1.5) == 0 and m.flipped(-0.5) == 0
    assert count_flipped(m(1.5), t) == 0


def test_unknown_stretch_mode_is_a_clear_error():
    p, q, t = _squeezed_grid()
    with pytest.raises(ValueError, match="stretch must be one of"):
        ARAPInterpolator(p, q, t, stretch="exp")
