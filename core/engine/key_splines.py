"""Splines through values given at key times, for pose sequences (beyond the paper).

The paper interpolates one pair: every per-simplex parameter moves linearly in t,
gamma(t) = t gamma (eq. 5), S(t) = (1 - t) I + t S. A sequence of key shapes gives
each parameter a value p_i at every key time t_i; here it moves along a spline
through them. Every spline is written in cubic Hermite form on each segment
[t_i, t_{i+1}], h = t_{i+1} - t_i, u = (t - t_i) / h:

    p(t) = h00(u) p_i + h01(u) p_{i+1} + h h10(u) D_i + h h11(u) D_{i+1}

with h00 = 2u^3 - 3u^2 + 1, h01 = 3u^2 - 2u^3, h10 = u^3 - 2u^2 + u, h11 = u^3 - u^2
and knot slopes D = G p, a fixed (k, k) matrix of the key times:

* "cubic": the natural cubic spline (C2; p'' = 0 at the first and last key);
* "catmull-rom": D_i = (p_{i+1} - p_{i-1}) / (t_{i+1} - t_{i-1}), one-sided at the ends
  (C1, local: a key moves only its two neighbouring segments);
* "linear": piecewise linear (no slopes; C0, velocity jumps at the keys).

Both cubic kinds reproduce data that is linear in t exactly. Outside [t_0, t_m] the
value continues linearly along the slope at the end key (for "linear": the end segment
continued), which for one pair is the paper's t outside [0, 1].
"""
import numpy as np

__all__ = ["KeySpline", "SPLINE_KINDS"]

SPLINE_KINDS = ("cubic", "catmull-rom", "linear")


def _natural_slopes(times):
    """G of the natural cubic spline: continuity of p'' at the inner keys, p'' = 0 at the ends.

    In slopes D: h_i D_{i-1} + 2 (h_{i-1} + h_i) D_i + h_{i-1} D_{i+1} = 3 (h_i delta_{i-1} + h_{i-1} delta_i)
    with delta_i = (p_{i+1} - p_i) / h_i; ends 2 D_0 + D_1 = 3 delta_0, D_{m-1} + 2 D_m = 3 delta_{m-1}.
    """
    k = len(times)
    h = np.diff(times)
    diff = np.zeros((k - 1, k))  # delta = diff @ p
    diff[np.arange(k - 1), np.arange(k - 1)] = -1.0 / h
    diff[np.arange(k - 1), np.arange(1, k)] = 1.0 / h
    sub, main, sup = np.zeros(k), np.zeros(k), np.zeros(k)  # the tridiagonal left-hand side
    rhs = np.zeros((k, k))
    main[0], sup[0], rhs[0] = 2.0, 1.0, 3.0 * diff[0]
    sub[-1], main[-1], rhs[-1] = 1.0, 2.0, 3.0 * diff[-1]
    sub[1:-1], main[1:-1], sup[1:-1] = h[1:], 2.0 * (h[:-1] + h[1:]), h[:-1]
    rhs[1:-1] = 3.0 * (h[1:, None] * diff[:-1] + h[:-1, None] * diff[1:])
    return _solve_tridiagonal(sub, main, sup, rhs)


def _solve_tridiagonal(sub, main, sup, rhs):
    """Thomas' algorithm (diagonally dominant rows), over the k keys: a handful of rows.

    Not LAPACK: a threaded BLAS wakes threads that spin on for a while after so tiny a call."""
    k = len(main)
    c, d = np.zeros(k), rhs.astype(np.float64).copy()
    c[0], d[0] = sup[0] / main[0], d[0] / main[0]
    for i in range(1, k):
        den = main[i] - sub[i] * c[i - 1]
        c[i] = sup[i] / den
        d[i] = (d[i] - sub[i] * d[i - 1]) / den
    for i in range(k - 2, -1, -1):
        d[i] -= c[i] * d[i + 1]
    return d


def _catmull_rom_slopes(times):
    """G of the Catmull-Rom spline: central differences inside, one-sided at the ends."""
    k = len(times)
    g = np.zeros((k, k))
    lo = np.r_[0, np.arange(k - 2), k - 2]
    hi = np.r_[1, np.arange(2, k), k - 1]
    span = times[hi] - times[lo]
    g[np.arange(k), lo] -= 1.0 / span
    g[np.arange(k), hi] += 1.0 / span
    return g


class KeySpline:
    """Interpolation of per-key values over the key times (see the module docstring).

    times: (k,) strictly increasing, finite, k >= 2. kind: one of SPLINE_KINDS.
    """

    def __init__(self, times, kind="cubic"):
        if kind not in SPLINE_KINDS:
            raise ValueError(f"interpolation must be one of {SPLINE_KINDS}, got {kind!r}")
        t = np.asarray(times, dtype=np.float64).ravel()
        if len(t) < 2:
            raise ValueError(f"need at least 2 key times, got {len(t)}")
        if not np.all(np.isfinite(t)):
            raise ValueError("key times must be finite numbers")
        if np.any(np.diff(t) <= 0):
            bad = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise ValueError(
                f"key times must increase strictly: time {bad + 1} ({t[bad + 1]}) is not after "
                f"time {bad} ({t[bad]})"
            )
        self.times, self.kind = t, kind
        if kind == "linear":
            self.slope_matrix = None
        elif kind == "cubic":
            self.slope_matrix = _natural_slopes(t)
        else:
            self.slope_matrix = _catmull_rom_slopes(t)

    def slopes(self, values):
        """Knot slopes D = G p for values (k, ...), or None for "linear"."""
        if self.slope_matrix is None:
            return None
        # einsum, not BLAS: a threaded product wakes threads that spin on past it
        flat = values.reshape(len(values), -1)
        return np.einsum("ij,jk->ik", self.slope_matrix, flat).reshape(values.shape)

    def table(self, values):
        """What a frame reads: the values (k, ...) with their knot slopes interleaved,
        (p_0, D_0, p_1, D_1, ...) of shape (2k, ...) -- or the values themselves for "linear" --
        so that each segment's four Hermite terms are consecutive rows."""
        values = np.asarray(values, dtype=np.float64)
        if self.slope_matrix is None:
            return values
        out = np.empty((2 * len(values),) + values.shape[1:])
        out[0::2] = values
        out[1::2] = self.slopes(values)
        return out

    def key_values(self, table):
        """The key values p_i back from a table (a view, no copy)."""
        return table if self.slope_matrix is None else table[0::2]

    def weights(self, t):
        """(start, w): p(t) = sum_j w_j table[start + j] for the time t (any finite real)."""
        times, k = self.times, len(self.times)
        cubic = self.slope_matrix is not None
        if cubic and t <= times[0]:  # linear continuation along the first slope
            return 0, np.array([1.0, t - times[0]])
        if cubic and t >= times[-1]:
            return 2 * (k - 1), np.array([1.0, t - times[-1]])
        i = int(np.clip(np.searchsorted(times, t, side="right") - 1, 0, k - 2))
        h = times[i + 1] - times[i]
        u = (t - times[i]) / h
        if not cubic:  # also continues the end segments outside the key range
            return i, np.array([1.0 - u, u])
        u2, u3 = u * u, u * u * u
        return 2 * i, np.array([2 * u3 - 3 * u2 + 1, h * (u3 - 2 * u2 + u), 3 * u2 - 2 * u3, h * (u3 - u2)])

    def evaluate(self, table, t):
        """p(t) from a table (see table()): one product of the weights with consecutive rows."""
        start, w = self.weights(float(t))
        block = table[start : start + len(w)]
        # einsum, not BLAS: a threaded gemv costs milliseconds of thread wake-up per frame
        return np.einsum("j,jk->k", w, block.reshape(len(w), -1)).reshape(block.shape[1:])

    def __call__(self, values, t):
        """p(t) for values (k, ...) (convenience: builds the table on every call)."""
        return self.evaluate(self.table(values), t)
