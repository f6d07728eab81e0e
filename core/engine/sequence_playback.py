"""Playing a pose sequence back from a few exact shapes (beyond the paper).

A sequence path V(t) (core.ARAPSequence, core.VolumeSequence) passes through its key shapes at
the key times. Blender plays such a path back as a piecewise-linear blend of in-between shapes
(shape keys), so the key shapes themselves must be among the in-betweens, or the blend only
passes near them. :func:`inbetweens_through_keys` places the in-betweens segment by segment
between consecutive knots (the key times inside the baked range, and its ends): each knot is an
in-between, and between knots they are placed as for a pair (linear_blend.place_inbetweens).

:class:`PiecewiseLinearPath` is the linear baseline through the keys (paper §1's linear vertex
paths, from key to key), with the interface of the sequences.
"""
from __future__ import annotations

import numpy as np

from .linear_blend import InBetweens, even_inbetweens, place_inbetweens

__all__ = ["PiecewiseLinearPath", "inbetweens_through_keys", "sequence_knots"]


class PiecewiseLinearPath:
    """v(t) = (1 - u) K_i + u K_{i+1}, u = (t - t_i) / (t_{i+1} - t_i), for t in [t_i, t_{i+1}]
    (the end segments continued outside [t_0, t_m]). ``report`` is None: nothing is precomputed."""

    report = None

    def __init__(self, shapes, times):
        keys = np.asarray(shapes, dtype=np.float64)
        times = np.asarray(times, dtype=np.float64)
        if keys.ndim != 3 or len(keys) < 2:
            raise ValueError(f"need at least 2 key shapes as a (k, n, d) array, got shape {keys.shape}")
        if times.shape != (len(keys),) or not np.all(np.diff(times) > 0):
            raise ValueError("need one strictly increasing key time per key shape")
        self.keys, self.times = keys, times

    def frames(self, ts) -> np.ndarray:
        """Positions (len(ts), n, d)."""
        ts = np.asarray(ts, dtype=np.float64).ravel()
        i = np.clip(np.searchsorted(self.times, ts, side="right") - 1, 0, len(self.times) - 2)
        u = ((ts - self.times[i]) / (self.times[i + 1] - self.times[i]))[:, None, None]
        return (1.0 - u) * self.keys[i] + u * self.keys[i + 1]

    def __call__(self, t) -> np.ndarray:
        return self.frames([t])[0]


def sequence_knots(times, t_min: float, t_max: float) -> np.ndarray:
    """The ends of the baked range and the key times strictly inside it, increasing."""
    times = np.asarray(times, dtype=np.float64)
    inner = times[(times > t_min) & (times < t_max)]
    return np.concatenate(([t_min], inner, [t_max]))


def inbetweens_through_keys(path, knots, *, diagonal: float, tolerance: float = 1e-3, count: int = 0,
                            samples: int = 33, max_keys: int = 48, progress=None) -> InBetweens:
    """In-betweens of ``path`` that include every knot (sequence_knots): per segment between two
    knots either placed automatically within ``tolerance x diagonal`` (``count`` = 0; ``samples``
    and ``max_keys`` are shared out over the segments by their length in t, at least 9 samples and
    2 shapes each) or, for ``count`` >= 2, about ``count`` shapes in all spread evenly over the
    range, each knot added. The deviation is the largest over the segments."""
    knots = np.asarray(knots, dtype=np.float64)
    span = knots[-1] - knots[0]
    segments = list(zip(knots[:-1], knots[1:]))
    ts, shapes, worst, measured = [], [], 0.0, 0
    for j, (a, b) in enumerate(segments):
        share = (b - a) / span

        def step(fraction, message, j=j):
            if progress is not None:
                progress((j + fraction) / len(segments), message)
        if count:
            inner = max(0, int(round((count - 1) * share)) - 1)  # shapes strictly inside the segment
            ib = even_inbetweens(path, np.linspace(a, b, inner + 2), diagonal=diagonal, progress=step)
        else:
            ib = place_inbetweens(path, a, b, tolerance=tolerance, diagonal=diagonal,
                                  samples=max(9, int(round(samples * share))),
                                  max_keys=max(2, int(round(max_keys * share))), progress=step)
        first = 0 if j == 0 else 1  # a knot shared by two segments is kept once
        ts.append(np.asarray(ib.ts)[first:])
        shapes.append(np.asarray(ib.shapes)[first:])
        worst = max(worst, float(ib.deviation))
        measured += int(ib.measured)
    return InBetweens(ts=np.concatenate(ts), shapes=np.concatenate(shapes), deviation=worst,
                      measured=measured, diagonal=diagonal)
