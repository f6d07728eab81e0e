"""Extrapolated 2D frames: the nearer end, rotations refitted (core.planar.extrapolation)."""
import warnings

import numpy as np
import pytest
from test_compatible import L_SHAPE, T_SHAPE

from core import ARAPInterpolator, ExtrapolatedMorph, compatible_triangulation_from_contours, flip_free_interpolator
from core.planar.extrapolation import refit_rotations

OUTSIDE = (-0.5, 1.5)


@pytest.fixture(scope="module")
def l_to_t():
    """L -> T at detail 4 (142 vertices): the closed-form log stretch still flips at t = 1.5."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        ct = compatible_triangulation_from_contours(np.array(L_SHAPE, float), np.array(T_SHAPE, float), detail=4)
    return ct.source_points, ct.target_points, ct.triangles


def _flips(morph):
    return tuple(morph.flipped(t) for t in OUTSIDE)


def test_exact_endpoints_and_the_inside_morph_unchanged(l_to_t):
    P, Q, T = l_to_t
    for sym in (False, True):
        inside = ARAPInterpolator(P, Q, T, symmetric=sym)
        e = ExtrapolatedMorph(inside)
        np.testing.assert_allclose(e(0.0), P, atol=1e-12)
        np.testing.assert_allclose(e(1.0), Q, atol=1e-12)
        np.testing.assert_allclose(e(0.3), inside(0.3), atol=1e-12)
        f = e.frames([-0.5, 0.0, 0.3, 1.0, 1.5])
        np.testing.assert_allclose(f[2], inside(0.3), atol=1e-12)
        np.testing.assert_allclose(f[0], e(-0.5), atol=1e-12)
        np.testing.assert_allclose(f[4], e(1.5), atol=1e-12)


def test_the_path_is_continuous_where_it_leaves_zero_and_one(l_to_t):
    P, Q, T = l_to_t
    e = ExtrapolatedMorph(ARAPInterpolator(P, Q, T))
    size = np.ptp(P, axis=0).max()
    for h in (1e-3, 1e-5):
        assert np.abs(e(-h) - P).max() < 50 * h * size
        assert np.abs(e(1.0 + h) - Q).max() < 50 * h * size


def test_flips_at_minus_half_and_one_and_a_half_for_each_stretch_mode(l_to_t):
    """The default ('auto': log outside [0, 1], rotations refitted) does not fold the L -> T pair;
    the closed form with the log stretch does at 1.5, the paper's linear stretch everywhere."""
    P, Q, T = l_to_t
    flips = {mode: _flips(ExtrapolatedMorph(ARAPInterpolator(P, Q, T, stretch=mode)))
             for mode in ("linear", "log", "auto")}
    closed_log = _flips(ARAPInterpolator(P, Q, T, stretch="log"))
    assert flips["auto"] == flips["log"] == (0, 0), flips
    assert min(flips["linear"]) > 50, flips
    assert closed_log[1] > 10, closed_log


def test_the_symmetric_variant_extrapolates_from_the_nearer_end(l_to_t):
    """Without refit steps the wrapper is the symmetric variant's own extrapolation (weights
    clamped to [0, 1]): source -> target below 0, target -> source above 1."""
    P, Q, T = l_to_t
    sym = ARAPInterpolator(P, Q, T, symmetric=True)
    e = ExtrapolatedMorph(sym, steps=0)
    for t in OUTSIDE:
        np.testing.assert_allclose(e(t), sym(t), atol=1e-9)
    np.testing.assert_allclose(e(1.5), ARAPInterpolator(Q, P, T)(-0.5), atol=1e-9)


def test_a_rigid_motion_stays_rigid_when_extrapolated(l_to_t):
    P, _, T = l_to_t
    g = 0.8
    R = np.array([[np.cos(g), -np.sin(g)], [np.sin(g), np.cos(g)]])
    Q = P @ R.T + [3.0, -1.0]
    m = ARAPInterpolator(P, Q, T)
    for t in (-0.5, 1.7):
        V = refit_rotations(m, t)
        np.testing.assert_allclose(V, m(t), atol=1e-9)   # the closed form is the fixed point
        c = P.mean(0)
        Rt = np.array([[np.cos(t * g), -np.sin(t * g)], [np.sin(t * g), np.cos(t * g)]])
        W = (V - V.mean(0)) @ Rt
        np.testing.assert_allclose(W, P - c, atol=1e-9)


def test_non_finite_t_is_a_clear_error(l_to_t):
    e = ExtrapolatedMorph(ARAPInterpolator(*l_to_t))
    with pytest.raises(ValueError, match="finite"):
        e(np.inf)
    with pytest.raises(ValueError, match="finite"):
        e.frames([0.5, np.nan])


def test_one_directional_fit_only():
    P = np.array([[0, 0], [1, 0], [0, 1.0]])
    sym = ARAPInterpolator(P, P * 2, [[0, 1, 2]], symmetric=True)
    with pytest.raises(ValueError, match="one-directional"):
        sym.fit_maps(np.eye(2)[None], 0.5)


def test_the_flip_free_choice_extrapolates_with_the_wrapper(l_to_t):
    P, Q, T = l_to_t
    choice = flip_free_interpolator(P, Q, T)
    assert isinstance(choice.morph, ExtrapolatedMorph) and choice.morph.inside is choice.interpolator
    assert _flips(choice.morph) == (0, 0)
    np.testing.assert_allclose(choice.morph(0.5), choice.interpolator(0.5), atol=1e-12)


def test_a_morph_allowed_flipped_input_extrapolates_too():
    """A target with an inverted triangle (allow_flipped=True): the wrapper's one-directional
    morphs accept it as well, and the frames stay finite."""
    P = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], float)
    T = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    Q = P.copy()
    Q[4] = [0.5, -0.2]                                  # triangle 0 inverted
    inside = ARAPInterpolator(P, Q, T, allow_flipped=True)
    assert list(inside.flipped_input) == [0]
    e = ExtrapolatedMorph(inside)
    for t in OUTSIDE:
        assert np.all(np.isfinite(e(t)))
    np.testing.assert_allclose(e(1.0), Q, atol=1e-12)
