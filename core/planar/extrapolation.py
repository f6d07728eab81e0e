"""Extrapolated 2D frames (t outside [0, 1]) from the nearer shape, with refitted rotations.

Inside [0, 1] the morph is the paper's (§2.2 or the symmetric §2.3). Outside, two changes:

* **Nearer end.** t < 0 extrapolates the source -> target morph, t > 1 the target -> source morph
  at 1 - t (what the symmetric variant does with its weights clamped to [0, 1]): each side
  extrapolates from the shape it leaves, in that shape's metric.
* **Refitted rotations.** The closed form prescribes R_f(t) = R_{t gamma_f} for every triangle
  (eq. 5). Far outside [0, 1] neighbouring triangles whose rotations differ (gamma_f spread by the
  distortion of the compatible maps) get targets that do not fit together and the least squares
  solution folds a few of them. The stretch keeps its path S_f(t) (the log path: positive
  definite, core.engine.stretch) and the rotations are refitted by local/global steps on

      E(V, R) = sum_f w_f || B_f(V) - R_f S_f(t) ||_F^2          (eq. 8 with R_f free),

  local: R_f = the rotation of the polar factor of B_f S_f(t)^T (closest rotation); global: the
  positions for the maps R_f S_f(t) by the factored matrix of eq. 9 (one back-substitution).
  Starting from the closed-form frame and a fixed number of steps keeps the path continuous in t;
  at t = 0 and 1 the closed form is a fixed point (B_f = S_f(t) = A_f(t) up to the rotation), so
  the shapes there are exact.

The linear stretch ((1 - t) I + t S, the paper's path also outside [0, 1]) keeps the closed form
(its S_f(t) is not positive definite there; it is the comparison mode).  Pure numpy.
"""
from __future__ import annotations

import numpy as np

from ..engine import ARAPInterpolator
from ..engine.affine import batched_inv, edge_matrices, polar_decomposition
from ..engine.stretch import uses_log

__all__ = ["ExtrapolatedMorph", "REFIT_STEPS"]

#: Local/global steps of the rotation refit per extrapolated frame.
REFIT_STEPS = 10


def refit_rotations(morph: ARAPInterpolator, t: float, steps: int = REFIT_STEPS) -> np.ndarray:
    """The frame of the one-directional ``morph`` at t after ``steps`` local/global steps of
    E(V, R) (module docstring) with its stretches S_f(t) fixed, (n, 2)."""
    P, T = morph.source, morph.simplices
    inv_p = batched_inv(edge_matrices(P, T))
    _, S = polar_decomposition(morph.target_maps(t))   # A_f(t) = R_f(t) S_f(t)
    St = np.swapaxes(S, -1, -2)
    V = morph(t)
    for _ in range(steps):
        B = edge_matrices(V, T) @ inv_p                   # eq. 7
        R, _ = polar_decomposition(B @ St)
        V = morph.fit_maps(R @ S, t)
    return V


class ExtrapolatedMorph:
    """A 2D morph for any real t: ``inside`` (an :class:`ARAPInterpolator`, one-directional or
    symmetric) for t in [0, 1], the nearer-end one-directional morphs with refitted rotations
    outside (module docstring).  The two one-directional morphs are built on the first
    extrapolated frame.  Offers ``__call__``, ``frames``, ``flipped`` like the interpolator."""

    def __init__(self, inside: ARAPInterpolator, *, steps: int = REFIT_STEPS):
        self.inside = inside
        self.steps = int(steps)
        self.source, self.target, self.simplices = inside.source, inside.target, inside.simplices
        self.symmetric, self.stretch = inside.symmetric, inside.stretch
        self._ends = None

    def _one_way(self):
        """(source -> target, target -> source) one-directional morphs, built once."""
        if self._ends is None:
            m = self.inside
            kw = dict(weighting=m.weighting, anchor=m.anchor, rotation=m.rotation, solver=m.solver,
                      stretch=m.stretch, kernel=m.kernel, allow_flipped=len(m.flipped_input) > 0)
            fwd = m if not m.symmetric else ARAPInterpolator(m.source, m.target, m.simplices, **kw)
            self._ends = (fwd, ARAPInterpolator(m.target, m.source, m.simplices, **kw))
        return self._ends

    def __call__(self, t):
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite number, got {t}")
        if 0.0 <= t <= 1.0 or self.inside.rotation == "linear":
            return self.inside(t)
        fwd, bwd = self._one_way()
        morph, s = (fwd, t) if t < 0.0 else (bwd, 1.0 - t)
        if not uses_log(morph.stretch, s) or morph.rotation != "polar":
            return morph(s)
        return refit_rotations(morph, s, self.steps)

    def frames(self, ts):
        """V(t) for every t in ts, (k, n, 2); the in-betweens batched by the inside morph."""
        ts = np.asarray(ts, dtype=np.float64).ravel()
        inside = (ts >= 0.0) & (ts <= 1.0)
        out = np.empty((len(ts),) + self.source.shape)
        if inside.any():
            out[inside] = self.inside.frames(ts[inside])
        for i in np.flatnonzero(~inside):
            out[i] = self(ts[i])
        return out

    def flipped(self, t_or_points):
        """Number of triangles flipped relative to the source at t (or for given points)."""
        return self.inside.flipped(self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points)
