"""Playing a pose sequence back from in-betweens: every key is an in-between, and the linear
baseline through the keys."""
import numpy as np
import pytest

from core import ARAPSequence
from core.engine.sequence_playback import PiecewiseLinearPath, inbetweens_through_keys, sequence_knots


def bar_keys(angles, n=6):
    """A bar of n unit segments (a triangle strip) bent into an arc through each angle."""
    x = np.arange(n + 1, dtype=float)
    pts = np.concatenate([np.column_stack([x, np.zeros(n + 1)]), np.column_stack([x, np.full(n + 1, 0.5)])])
    tris = np.array([t for i in range(n) for t in ((i, i + 1, n + 2 + i), (i, n + 2 + i, n + 1 + i))])
    keys = []
    for a in angles:
        if a == 0:
            keys.append(pts.copy())
            continue
        r = n / a
        theta = pts[:, 0] / n * a
        keys.append(np.column_stack([(r - pts[:, 1]) * np.sin(theta), r - (r - pts[:, 1]) * np.cos(theta)]))
    return np.stack(keys), tris


def test_knots_are_the_range_ends_and_the_keys_inside():
    np.testing.assert_array_equal(sequence_knots([0, 0.25, 1], 0.0, 1.0), [0, 0.25, 1])
    np.testing.assert_array_equal(sequence_knots([0, 0.25, 1], -0.5, 0.5), [-0.5, 0, 0.25, 0.5])


@pytest.mark.parametrize("count", [0, 7])
def test_every_key_is_an_inbetween_and_exact(count):
    keys, tris = bar_keys([0.0, 0.8, 1.6, 2.2])
    times = np.array([0.0, 0.2, 0.7, 1.0])
    seq = ARAPSequence(keys, tris, times)
    diag = float(np.linalg.norm(np.ptp(keys[0], axis=0)))
    ib = inbetweens_through_keys(seq, sequence_knots(times, 0.0, 1.0), diagonal=diag, tolerance=1e-3, count=count)
    assert np.all(np.diff(ib.ts) > 0)
    for t, key in zip(times, keys):
        i = int(np.flatnonzero(np.isclose(ib.ts, t, atol=0, rtol=0))[0])
        np.testing.assert_allclose(ib.shapes[i], key, atol=1e-9 * diag)
    if count:
        assert abs(len(ib.ts) - count) <= len(times)
    else:
        assert ib.deviation <= 1e-3
    # the deviation is what the blend really does between the in-betweens
    mids = 0.5 * (ib.ts[:-1] + ib.ts[1:])
    blend = 0.5 * (ib.shapes[:-1] + ib.shapes[1:])
    real = np.linalg.norm(seq.frames(mids) - blend, axis=2).max() / diag
    assert real <= (ib.deviation + 1e-12 if count else 2e-3)


def test_piecewise_linear_path_goes_straight_from_key_to_key():
    keys, _ = bar_keys([0.0, 1.0, 2.0])
    path = PiecewiseLinearPath(keys, [0.0, 0.5, 2.0])
    np.testing.assert_allclose(path(0.5), keys[1])
    np.testing.assert_allclose(path(1.25), 0.5 * (keys[1] + keys[2]))
    np.testing.assert_allclose(path(-0.5), 2 * keys[0] - keys[1])  # the first segment continued
    with pytest.raises(ValueError, match="strictly increasing"):
        PiecewiseLinearPath(keys, [0.0, 0.0, 1.0])
