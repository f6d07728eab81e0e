"""core.LinearBlend: the linear baseline, for 2D and 3D points."""
import numpy as np
import pytest

from core import LinearBlend


def test_endpoints_midpoint_and_extrapolation():
    rng = np.random.default_rng(0)
    P, Q = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    m = LinearBlend(P, Q)
    np.testing.assert_array_equal(m(0.0), P)
    np.testing.assert_array_equal(m(1.0), Q)
    np.testing.assert_allclose(m(0.5), (P + Q) / 2)
    np.testing.assert_allclose(m(1.5), Q + 0.5 * (Q - P))
    f = m.frames([0.0, 0.25, 1.0])
    assert f.shape == (3, 7, 3)
    np.testing.assert_allclose(f[1], m(0.25))
    assert m.report is None


def test_planar_points_and_bad_input():
    P = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    m = LinearBlend(P, P + [2.0, 0.0])
    np.testing.assert_allclose(m.frames([0.5])[0], P + [1.0, 0.0])
    with pytest.raises(ValueError, match="one shape"):
        LinearBlend(P, P[:2])
    with pytest.raises(ValueError, match="finite"):
        LinearBlend(P, np.full_like(P, np.nan))
