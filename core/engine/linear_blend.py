"""Linear blending of shapes.

- :class:`LinearBlend`: linear vertex paths, the baseline of the paper (§1, Fig. 1):
  v(t) = (1 − t) P + t Q. Same interface as :class:`core.ARAPInterpolator` and
  :class:`core.VolumeMorph` (``__call__(t)``, ``frames(ts)``); points of any dimension.
- :func:`place_inbetweens` / :func:`even_inbetweens`: a few shapes of a path (e.g. the ARAP path of
  paper §2), whose piecewise-linear blend plays it back (Blender shape keys do exactly this), and the
  measured deviation of that blend from the path. Even in-betweens are exact shapes of the path;
  placed ones are fitted to it (the ends exact), which halves the error of the blend per shape.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class LinearBlend:
    """Straight vertex paths from the source positions ``P`` to the target positions ``Q``.

    ``report`` is ``None``: there is no precompute to report on.
    """

    report = None

    def __init__(self, source, target):
        P = np.asarray(source, dtype=np.float64)
        Q = np.asarray(target, dtype=np.float64)
        if P.shape != Q.shape or P.ndim != 2:
            raise ValueError(f"source and target must be (n, d) arrays of one shape, got {P.shape} and {Q.shape}")
        if not (np.all(np.isfinite(P)) and np.all(np.isfinite(Q))):
            raise ValueError("source and target must have finite coordinates")
        self.source, self.target = P, Q

    def __call__(self, t) -> np.ndarray:
        """Positions (n, d) at ``t`` (any real number: 0 = source, 1 = target)."""
        t = float(t)
        return (1.0 - t) * self.source + t * self.target

    def frames(self, ts) -> np.ndarray:
        """Positions (k, n, d) for every t in ``ts``."""
        ts = np.asarray(ts, dtype=np.float64).reshape(-1, 1, 1)
        return (1.0 - ts) * self.source[None] + ts * self.target[None]


# ---------------------------------------------------------------------------------------------
# In-between shapes: a path played back as a piecewise-linear blend of a few exact shapes
# ---------------------------------------------------------------------------------------------

@dataclass
class InBetweens:
    """Shapes for a path at increasing parameters ``ts`` (ends included: the exact shapes there), and
    how far the piecewise-linear blend between neighbouring shapes strays from the path.

    ``deviation``: the largest distance of a blended vertex from the path, over the ``measured``
    parameters (between the shapes) and all vertices, divided by ``diagonal``."""

    ts: np.ndarray
    shapes: np.ndarray
    deviation: float
    measured: int
    diagonal: float


_BLOCK = 16  # shapes evaluated per call of path.frames


def _evaluate(path, ts, progress, start: float, span: float) -> np.ndarray:
    """``path.frames(ts)`` in blocks, reporting progress from ``start`` to ``start + span``."""
    ts = np.asarray(ts, dtype=np.float64)
    out = None  # filled block by block: a list of blocks and their concatenation would hold them twice
    for i in range(0, len(ts), _BLOCK):
        block = np.asarray(path.frames(ts[i:i + _BLOCK]), dtype=np.float64)
        if not np.all(np.isfinite(block)):
            raise ValueError("the path has non-finite coordinates")
        if out is None:
            out = np.empty((len(ts),) + block.shape[1:])
        out[i:i + len(block)] = block
        del block
        if progress is not None:
            done = min(i + _BLOCK, len(ts))
            progress(start + span * done / len(ts), f"shapes {done}/{len(ts)}")
    if out is None:
        raise ValueError("no parameters to evaluate the path at")
    return out


def blend_error(a: np.ndarray, b: np.ndarray, exact: np.ndarray, alpha: float) -> float:
    """max over vertices of |exact − ((1 − α) a + α b)|: how far the linear blend of two shapes is
    from the path at a parameter between them."""
    return float(np.sqrt(np.max(np.sum((exact - ((1.0 - alpha) * a + alpha * b)) ** 2, axis=-1))))


def place_inbetweens(path, t_min: float, t_max: float, *, tolerance: float, diagonal: float,
                     samples: int = 17, max_keys: int = 64, progress=None) -> InBetweens:
    """As few shapes as keep the piecewise-linear blend within ``tolerance x diagonal`` of the
    path, placed where it bends most.

    The path is evaluated at ``samples`` evenly spaced t values; the shapes are placed by error
    equidistribution and fitted to the path (:func:`_fitted`: the two end shapes exact, the others
    moved off the path by half the chord's sag, so that about 1/sqrt(2) as many are needed as of
    exact shapes), or where that does not meet the tolerance by greedy refinement (:func:`_greedy`,
    exact shapes, robust at kinks); the result with fewer shapes among those within the tolerance
    (else the smaller deviation) is returned. ``deviation`` is the largest error found at the
    checked parameters, relative to ``diagonal``. ``progress(fraction, message)`` is called while
    evaluating."""
    if not (np.isfinite(t_min) and np.isfinite(t_max) and t_max > t_min):
        raise ValueError(f"need finite t_min < t_max, got {t_min}, {t_max}")
    if samples < 3 or max_keys < 2:
        raise ValueError(f"need at least 3 samples and 2 keys, got {samples} and {max_keys}")
    grid = np.linspace(t_min, t_max, samples)
    shapes = _evaluate(path, grid, progress, 0.0, 0.5)
    limit = tolerance * diagonal
    best = _fitted(path, grid, shapes, limit, max_keys, progress)
    if best[2] > limit:
        if progress is not None:
            progress(0.8, "refining the in-betweens")
        other = _greedy(path, grid, shapes, limit, max_keys)
        if other[2] <= limit or other[2] < best[2]:
            best = other
    ts, keys, worst, measured = best
    if progress is not None:
        progress(1.0, f"{len(ts)} in-betweens")
    return InBetweens(ts=ts, shapes=keys, deviation=float(worst / diagonal), measured=measured, diagonal=diagonal)


#: Fitted shapes: the error of the blend on an interval with both ends fitted is about half the
#: chord's sag s (-s/2 at the shapes, +s/2 half-way), with one end exact (the first and last
#: interval) about 49/64 s (its largest error, at 7/16 of the way from the exact end). The end
#: intervals are shorter by sqrt((1/2) / (49/64)) so that all share one error.
_END_SHARE = np.sqrt(32.0 / 49.0)


def _interval_errors(exact0, exact1, mid, fit0, fit1, alphas=np.linspace(0.0, 1.0, 17)) -> float:
    """Largest error over one interval of the blend of the fitted shapes fit0, fit1, from the path
    known at its ends (exact0, exact1) and half-way (mid): per vertex, the error vector at the
    three points and the parabola through them in between (exact where the path is quadratic in t)."""
    e0, e1 = exact0 - fit0, exact1 - fit1
    bow = 4.0 * ((mid - 0.5 * (fit0 + fit1)) - 0.5 * (e0 + e1))
    worst = 0.0
    for a in alphas:
        e = (1.0 - a) * e0 + a * e1 + (a * (1.0 - a)) * bow
        worst = max(worst, float(np.sqrt(np.max(np.einsum("ij,ij->i", e, e)))))
    return worst


def _fitted(path, grid, grid_shapes, limit: float, max_keys: int, progress=None, rounds: int = 4):
    """Error equidistribution with fitted shapes.

    Linear interpolation between shapes h apart in t strays up to about |x''| h² / 8 from the path
    (x'' the second derivative in t, per vertex): the sag s of the chord. |x''| is estimated from the
    second differences of the evaluated samples (largest over the vertices), and m intervals are
    placed so that each holds the same share of ∫ sqrt(|x''|) dt (the two end intervals a share
    :data:`_END_SHARE` of the others'): short where the path bends, long where it runs straight. The
    exact shapes at the interval ends and midpoints are evaluated; every inner shape is then moved
    by half the mean sag of its two intervals (towards the path's midpoints), so that the blend
    errs by about ±s/2 instead of s. The error is measured at the samples, the exact shapes and the
    midpoints, and in between per vertex by the parabola through them (:func:`_interval_errors`);
    m grows (at most ``rounds`` times) until it is within ``limit`` or ``max_keys`` shapes are
    placed. Returns (ts, shapes, worst error, number of checked parameters)."""
    t_min, t_max = grid[0], grid[-1]
    step = grid[1] - grid[0]
    # one sample at a time: the second differences of all samples at once would be 3 more copies of them
    second = np.array([np.sqrt(np.max(np.sum((grid_shapes[j] - 2 * grid_shapes[j + 1] + grid_shapes[j + 2]) ** 2,
                                             axis=-1))) for j in range(len(grid) - 2)])
    bend = np.concatenate([second[:1], second, second[-1:]]) / step ** 2     # |x''| at every sample
    cell = np.sqrt(np.maximum(0.5 * (bend[:-1] + bend[1:]), 0.0)) * step   # ∫ sqrt|x''| per cell
    cumulative = np.concatenate([[0.0], np.cumsum(cell)])
    # inner intervals err |x''| h² / 16: m - 2 + 2 END_SHARE interval widths of sqrt(16 limit) each
    width = cumulative[-1] / np.sqrt(16.0 * limit)
    m = int(np.clip(np.ceil(width + 2.0 - 2.0 * _END_SHARE), 1, max_keys - 1))
    for r in range(rounds):
        if m == 1:
            u = np.array([0.0, 1.0])
        else:
            u = np.concatenate([[0.0], _END_SHARE + np.arange(m - 1), [m - 2 + 2 * _END_SHARE]])
            u /= u[-1]
        ts = np.interp(u * cumulative[-1], cumulative, grid) if cumulative[-1] > 0 else t_min + u * (t_max - t_min)
        ts[0], ts[-1] = t_min, t_max
        exact = np.empty((m + 1,) + grid_shapes.shape[1:])
        exact[0], exact[-1] = grid_shapes[0], grid_shapes[-1]
        if m > 1:
            exact[1:-1] = _evaluate(path, ts[1:-1], None, 0.0, 1.0)
        mids = _evaluate(path, 0.5 * (ts[:-1] + ts[1:]), None, 0.0, 1.0)
        if progress is not None:
            progress(0.5 + 0.3 * (1 - 0.5 ** (r + 1)), "fitting the in-betweens")
        sag = mids - 0.5 * (exact[:-1] + exact[1:])                            # (m, n, d)
        keys = exact.copy()
        keys[1:-1] += 0.25 * (sag[:-1] + sag[1:])
        del sag
        errors = [_interval_errors(exact[i], exact[i + 1], mids[i], keys[i], keys[i + 1]) for i in range(m)]
        seg = np.clip(np.searchsorted(ts, grid, side="right") - 1, 0, m - 1)
        for j, i in enumerate(seg):
            alpha = (grid[j] - ts[i]) / (ts[i + 1] - ts[i])
            errors.append(blend_error(keys[i], keys[i + 1], grid_shapes[j], alpha))
        del exact, mids
        worst = max(errors)
        if worst <= limit or m + 1 >= max_keys:
            break
        m = min(max_keys - 1, max(m + 1, int(np.ceil((m - 2 + 2 * _END_SHARE) * np.sqrt(worst / limit)
                                                     + 2 - 2 * _END_SHARE))))
    return ts, keys, worst, 2 * m + 1 + len(grid)


def _greedy(path, grid, grid_shapes, limit: float, max_keys: int):
    """Greedy refinement on the evaluated samples (robust where the path has a kink): starting from
    the two ends, the sample where the blend is farthest from the path becomes a key until every
    sample is within ``limit``; then the midpoint of every interval between neighbouring keys is
    evaluated too and refinement goes on, until a round of midpoints adds nothing or ``max_keys``
    keys are placed. Returns (ts, shapes, worst error, number of checked non-key parameters)."""
    ts = list(grid)
    samples = len(ts)
    # known shapes (float32: they become shape keys; the errors are computed in float64)
    shapes = list(np.asarray(grid_shapes, dtype=np.float32))
    is_key = [False] * samples
    is_key[0] = is_key[-1] = True
    errors = [0.0] * samples

    def update(lo: int, hi: int) -> None:  # errors of the known parameters between keys lo < hi
        for m in range(lo + 1, hi):
            alpha = (ts[m] - ts[lo]) / (ts[hi] - ts[lo])
            errors[m] = blend_error(shapes[lo].astype(np.float64), shapes[hi].astype(np.float64),
                                    shapes[m].astype(np.float64), alpha)

    def neighbours(m: int) -> tuple[int, int]:
        lo = max(i for i in range(m) if is_key[i])
        hi = min(i for i in range(m + 1, len(ts)) if is_key[i])
        return lo, hi

    update(0, samples - 1)
    while True:
        while max(errors) > limit and sum(is_key) < max_keys:
            m = int(np.argmax(errors))
            lo, hi = neighbours(m)
            is_key[m], errors[m] = True, 0.0
            update(lo, m)
            update(m, hi)
        keys = [i for i in range(len(ts)) if is_key[i]]
        if sum(is_key) >= max_keys:
            break
        mids = [0.5 * (ts[a] + ts[b]) for a, b in zip(keys, keys[1:]) if not any(
            not is_key[i] and abs(ts[i] - 0.5 * (ts[a] + ts[b])) < 1e-12 for i in range(a + 1, b))]
        if not mids:
            break
        new = _evaluate(path, mids, None, 0.0, 1.0).astype(np.float32)
        for t, shape in zip(mids, new):
            pos = int(np.searchsorted(ts, t))
            ts.insert(pos, t)
            shapes.insert(pos, shape)
            is_key.insert(pos, False)
            errors.insert(pos, 0.0)
        keys = [i for i in range(len(ts)) if is_key[i]]
        for a, b in zip(keys, keys[1:]):
            update(a, b)
        if max(errors) <= limit:
            break
    keys = [i for i in range(len(ts)) if is_key[i]]
    return (np.array([ts[i] for i in keys]), np.stack([shapes[i] for i in keys]).astype(np.float64),
            float(max(errors)), len(ts) - len(keys))




def even_inbetweens(path, ts, *, diagonal: float, max_measured: int = 32, progress=None) -> InBetweens:
    """Exact shapes at the given parameters ``ts``; the deviation of their blend is measured at the
    midpoints between neighbours (at most ``max_measured`` of them, spread evenly)."""
    ts = np.asarray(ts, dtype=np.float64)
    shapes = _evaluate(path, ts, progress, 0.0, 0.8)
    deviation, measured = measure_midpoints(path, ts, diagonal=diagonal, max_measured=max_measured, shapes=shapes)
    if progress is not None:
        progress(1.0, "measured the deviation")
    return InBetweens(ts=ts, shapes=shapes, deviation=deviation, measured=measured, diagonal=diagonal)


def measured_intervals(count: int, max_measured: int = 32) -> np.ndarray:
    """Indices i of the intervals (ts[i], ts[i + 1]) of ``count`` parameters whose midpoints
    :func:`measure_midpoints` measures: up to ``max_measured``, spread evenly."""
    return np.unique(np.linspace(0, count - 2, min(max_measured, count - 1)).round().astype(int))


def measure_midpoints(path, ts, *, diagonal: float, max_measured: int = 32, shapes=None) -> tuple[float, int]:
    """(deviation / diagonal, number measured) of the linear blend between the path's shapes at
    neighbouring ``ts``, at up to ``max_measured`` midpoints spread evenly. ``shapes``: the shapes
    at ``ts`` when known, or at least at the ends of the measured intervals (anything indexed by an
    integer array, e.g. ``shapes[pick]``; :func:`measured_intervals`); otherwise those ends are
    evaluated too."""
    ts = np.asarray(ts, dtype=np.float64)
    if len(ts) < 2:
        return 0.0, 0
    pick = measured_intervals(len(ts), max_measured)
    mids = _evaluate(path, 0.5 * (ts[pick] + ts[pick + 1]), None, 0.0, 1.0)
    if shapes is None:
        ends = _evaluate(path, np.concatenate([ts[pick], ts[pick + 1]]), None, 0.0, 1.0)
        a, b = ends[:len(pick)], ends[len(pick):]
    else:
        a, b = shapes[pick], shapes[pick + 1]
    worst = max(blend_error(x, y, mid, 0.5) for x, y, mid in zip(a, b, mids))
    return float(worst / diagonal), len(pick)
