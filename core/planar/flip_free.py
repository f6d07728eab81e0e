"""The flip-free default of the 2D morph: the one-directional ARAP morph (paper §2.2) unless it
flips triangles, then the symmetric variant (§2.3, "blending the optimization problems from both
directions").

The one-directional morph keeps the paper's method wherever it is already valid; when some
in-between flips a triangle (pairs facing opposite ways, strongly distorted compatible maps) the
symmetric energy usually flips none.  2D meshes are small, so the check (9 in-betweens) and the
second factorisation cost a fraction of the compatible triangulation.  Frames outside [0, 1]
come from :class:`.extrapolation.ExtrapolatedMorph` (the nearer end, rotations refitted), whichever
variant was chosen.  Pure numpy; no Blender.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..engine import ARAPInterpolator
from .extrapolation import ExtrapolatedMorph

#: The in-betweens checked for flipped triangles: t = 0.05, 0.1, ..., 0.95.  Half steps, since a
#: morph can fold between the tenths only ("e" -> "o" at text resolution 12: 0 flipped triangles
#: at t = 0.1 ... 0.9, one at t = 0.45, which a point cache bakes).
CHECK_TS = tuple(np.arange(1, 20) / 20)

#: The morphs the flip-free default may play, in its order of preference (ARAPInterpolator keywords).
VARIANTS = ({"symmetric": False}, {"symmetric": True}, {"symmetric": True, "stretch": "log"})


@dataclass
class FlipFreeChoice:
    """Which variant :func:`flip_free_interpolator` chose and why: the most flipped triangles of
    any checked in-between for the one-directional morph and (if it was built) the symmetric one;
    ``log_stretch``: the symmetric morph with the log stretch flipped fewer and was taken.
    ``one_way_flips`` is None when the one-directional morph was known to flip and not counted
    (``flip_free_interpolator(..., variant=)``).
    ``morph``: the chosen interpolator for t in [0, 1], extrapolated by :class:`ExtrapolatedMorph`."""
    interpolator: ARAPInterpolator
    symmetric: bool
    one_way_flips: int | None
    symmetric_flips: int | None = None
    log_stretch: bool = False
    morph: ExtrapolatedMorph = field(init=False)

    def __post_init__(self):
        self.morph = ExtrapolatedMorph(self.interpolator)

    @property
    def message(self) -> str:
        """One sentence for the user, empty when the one-directional morph was kept."""
        if not self.symmetric:
            return ""
        log = " with the log stretch inside [0, 1] too" if self.log_stretch else ""
        many = "" if self.one_way_flips is None else f" up to {self.one_way_flips}"
        return (f"The one-directional ARAP morph flips{many} triangles between t = 0.05 and "
                f"0.95; the symmetric variant was used{log} ({self.symmetric_flips} flipped)")


def most_flipped(interpolator, ts=CHECK_TS) -> int:
    """Most flipped triangles (relative to the source) over the in-betweens at ``ts``."""
    return max(interpolator.flipped(v) for v in interpolator.frames(np.asarray(ts, dtype=np.float64)))


def flip_free_interpolator(source, target, triangles, *, ts=CHECK_TS, variant=None, **kwargs) -> FlipFreeChoice:
    """ARAPInterpolator(source, target, triangles, **kwargs), one-directional when none of the
    in-betweens at ``ts`` flips a triangle, else symmetric when that flips fewer.  With the
    default stretch ("auto") and a symmetric morph that still flips, the symmetric morph with the
    log stretch (S(t) = exp(t log S) also inside [0, 1], core.engine.stretch) is tried as well and
    kept when it flips fewer (dissimilar glyphs such as "e" -> "o").

    ``variant``: the index into :data:`VARIANTS` of the first of these morphs that
    is already known to flip nothing at ``ts`` (``compatible_islands(...).stats
    ["flip_free_variant"]``, from the check of every island), which is then built without
    checking again; only with the default stretch."""
    if variant is not None:
        if kwargs.get("stretch", "auto") != "auto":
            raise ValueError("a known flip-free variant is one of the default stretch's morphs")
        morph = ARAPInterpolator(source, target, triangles, **{**kwargs, **VARIANTS[variant]})
        if variant == 0:
            return FlipFreeChoice(morph, False, 0)
        return FlipFreeChoice(morph, True, None, 0, log_stretch=variant == 2)
    one_way = ARAPInterpolator(source, target, triangles, symmetric=False, **kwargs)
    flips = most_flipped(one_way, ts)
    if flips == 0:
        return FlipFreeChoice(one_way, False, 0)
    sym = ARAPInterpolator(source, target, triangles, symmetric=True, **kwargs)
    sym_flips = most_flipped(sym, ts)
    if sym_flips and sym.stretch == "auto":
        log = ARAPInterpolator(source, target, triangles, symmetric=True, **{**kwargs, "stretch": "log"})
        log_flips = most_flipped(log, ts)
        if log_flips < min(sym_flips, flips):
            return FlipFreeChoice(log, True, flips, log_flips, log_stretch=True)
    if sym_flips < flips:
        return FlipFreeChoice(sym, True, flips, sym_flips)
    return FlipFreeChoice(one_way, False, flips, sym_flips)
