"""core.LinearBlend: the linear baseline, for 2D and 3D points."""
import numpy as np
import pytest

from core import LinearBlend, even_inbetweens, place_inbetweens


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


class Arc:
    """A point set turning rigidly about the z axis by ``angle`` x t (a bent path)."""

    def __init__(self, points, angle):
        self.points, self.angle = points, angle

    def frames(self, ts):
        out = []
        for t in np.asarray(ts, dtype=float):
            c, s = np.cos(self.angle * t), np.sin(self.angle * t)
            out.append(self.points @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T)
        return np.array(out)


def played_deviation(path, ib, count=801):
    """The largest distance of the piecewise-linear blend of ib's shapes from the path, measured
    densely (independently of what place_inbetweens checked), relative to its diagonal."""
    ts = np.linspace(ib.ts[0], ib.ts[-1], count)
    i = np.clip(np.searchsorted(ib.ts, ts, side="right") - 1, 0, len(ib.ts) - 2)
    a = ((ts - ib.ts[i]) / (ib.ts[i + 1] - ib.ts[i]))[:, None, None]
    blend = (1 - a) * ib.shapes[i] + a * ib.shapes[i + 1]
    return float(np.linalg.norm(blend - path.frames(ts), axis=-1).max() / ib.diagonal)


def test_place_inbetweens_meets_the_tolerance_where_the_path_bends():
    pts = np.array([[1.0, 0, 0], [2.0, 0, 0], [2.0, 1.0, 0.5]])
    diag = float(np.linalg.norm(np.ptp(pts, axis=0)))
    arc = Arc(pts, np.pi)
    for tol in (1e-2, 1e-3):
        ib = place_inbetweens(arc, 0.0, 1.0, tolerance=tol, diagonal=diag, samples=65, max_keys=200)
        assert ib.ts[0] == 0.0 and ib.ts[-1] == 1.0 and np.all(np.diff(ib.ts) > 0)
        # the ends are the exact source and target; the inner shapes are fitted, within the tolerance
        np.testing.assert_array_equal(ib.shapes[[0, -1]], arc.frames([0.0, 1.0]))
        off = np.linalg.norm(ib.shapes - arc.frames(ib.ts), axis=-1).max() / diag
        assert 0.3 * tol < off <= tol
        assert ib.deviation <= tol and ib.measured >= 65
        played = played_deviation(arc, ib)
        assert played <= 1.01 * tol and ib.deviation >= 0.98 * played  # met, and reported honestly
        # the chord error of a rotation by d radians is r (1 - cos(d / 2)): so many exact shapes
        # would be needed; fitted shapes halve the error of the inner intervals, so about 1/sqrt(2)
        r = np.linalg.norm(pts[:, :2], axis=1).max()
        exact = np.pi / (2 * np.arccos(1 - tol * diag / r))
        assert exact / np.sqrt(2) <= len(ib.ts) - 1 <= exact / np.sqrt(2) + 3
    # the check can fail: two keys (the ends) are far from the path at t = 0.5
    ends = even_inbetweens(arc, [0.0, 1.0], diagonal=diag)
    assert ends.deviation > 0.3 and ends.measured == 1


def test_a_straight_path_needs_only_its_ends_and_a_turn_gets_keys_where_it_turns():
    P = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1.0, 0]])
    lin = place_inbetweens(LinearBlend(P, P + 3.0), 0.0, 1.0, tolerance=1e-6, diagonal=1.0)
    assert list(lin.ts) == [0.0, 1.0] and lin.deviation < 1e-12

    class Knee:  # straight, then turning in the second half only
        def frames(self, ts):
            return np.array([Arc(P, np.pi).frames([max(0.0, 2 * t - 1)])[0] for t in ts])
    ib = place_inbetweens(Knee(), 0.0, 1.0, tolerance=1e-3, diagonal=1.0, samples=33)
    assert np.sum(ib.ts < 0.5) <= 1 < np.sum(ib.ts > 0.5)


def test_even_inbetweens_measure_the_midpoints():
    pts = np.array([[1.0, 0, 0], [0.0, 1.0, 0]])
    arc = Arc(pts, np.pi / 2)
    ib = even_inbetweens(arc, np.linspace(0, 1, 5), diagonal=1.0)
    # chord error of a quarter turn split in 4: 1 - cos(pi / 16)
    np.testing.assert_allclose(ib.deviation, 1 - np.cos(np.pi / 16), rtol=1e-9)
    assert ib.measured == 4


def test_the_key_budget_is_kept_and_the_deviation_reported_honestly():
    pts = np.array([[1.0, 0, 0], [0.0, 1.0, 0]])
    arc = Arc(pts, 2 * np.pi)
    ib = place_inbetweens(arc, 0.0, 1.0, tolerance=1e-6, diagonal=1.0, samples=9, max_keys=5)
    assert len(ib.ts) == 5
    chord = 1 - np.cos(2 * np.pi / 4 / 2)  # four quarter turns: error at their midpoints
    assert ib.deviation >= 0.9 * chord
