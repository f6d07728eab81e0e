"""Linear vertex blending, the baseline of the paper (§1, Fig. 1): v(t) = (1 − t) P + t Q.

Same interface as :class:`core.ARAPInterpolator` and :class:`core.VolumeMorph` (``__call__(t)``
and ``frames(ts)``), so every caller can swap the methods; works for points of any dimension.
"""
from __future__ import annotations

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
