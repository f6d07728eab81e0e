"""The flip-free default of the 2D morph: the one-directional ARAP morph (paper §2.2) unless it
flips triangles, then the symmetric variant (§2.3, "blending the optimization problems from both
directions"), with the log stretch, then the same with the paper's uniform weights (:data:`VARIANTS`).

The one-directional morph keeps the paper's method wherever it is already valid; when some
in-between flips a triangle (pairs facing opposite ways, strongly distorted compatible maps) the
symmetric energy usually flips none.  2D meshes are small, so the checks (19 in-betweens) and the
further factorisations cost a fraction of the compatible triangulation.  Frames outside [0, 1]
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

#: The morphs the flip-free default may play, in its order of preference (ARAPInterpolator
#: keywords): the one-directional morph (§2.2), the symmetric variant (§2.3), the symmetric one
#: with the log stretch inside [0, 1] too, then the same three with the paper's plain sum over
#: the triangles (eq. 8, weighting "uniform") instead of area weights.  The plain sum weighs the
#: small triangles of a graded mesh (at the outlines, where in-betweens fold) as much as the large
#: ones inside: "a" -> "o" of "bad" -> "pod" at text resolution 12 flips 158 / 52 / 3 triangles
#: under the first three and none under the last three, which spares the island a rebuild.
VARIANTS = ({"symmetric": False}, {"symmetric": True}, {"symmetric": True, "stretch": "log"},
            {"symmetric": False, "weighting": "uniform"}, {"symmetric": True, "weighting": "uniform"},
            {"symmetric": True, "weighting": "uniform", "stretch": "log"})
#: the callers' settings that leave a variant free to choose (absent: only an absent keyword)
_FREE = {"stretch": "auto"}


def allowed_variants(**kwargs):
    """Indices of the :data:`VARIANTS` open to a caller's ARAPInterpolator keywords: a variant
    may set the stretch only where the caller left it at "auto", the weighting only where the
    caller gave none (an explicit stretch mode or weighting is the user's choice), and a variant
    that would build the same morph as an earlier one is left out."""
    out, seen = [], []
    for v, kw in enumerate(VARIANTS):
        if any(k in kwargs and kwargs[k] not in (_FREE.get(k), value) for k, value in kw.items() if k != "symmetric"):
            continue
        merged = {**kwargs, **kw}
        if merged not in seen:
            seen.append(merged)
            out.append(v)
    return out


def _describe(kw):
    """What a variant changes, in a sentence: "the symmetric variant was used with the paper's
    uniform weights"."""
    what = "the symmetric variant" if kw["symmetric"] else "the one-directional morph"
    extra = [text for key, value, text in (("weighting", "uniform", "the paper's uniform weights"),
                                           ("stretch", "log", "the log stretch inside [0, 1] too"))
             if kw.get(key) == value]
    return f"{what} was used" + (" with " + " and ".join(extra) if extra else "")


@dataclass
class FlipFreeChoice:
    """Which variant :func:`flip_free_interpolator` chose and why: ``variant`` (index into
    :data:`VARIANTS`), ``flips``: the most flipped triangles of any checked in-between for each
    variant in that order as far as checked (None: not checked, e.g. when the variant was known,
    ``flip_free_interpolator(..., variant=)``).  ``morph``: the chosen interpolator for t in
    [0, 1], extrapolated by :class:`ExtrapolatedMorph`."""
    interpolator: ARAPInterpolator
    variant: int
    flips: tuple
    morph: ExtrapolatedMorph = field(init=False)

    def __post_init__(self):
        self.morph = ExtrapolatedMorph(self.interpolator)

    @property
    def symmetric(self) -> bool:
        return VARIANTS[self.variant]["symmetric"]

    @property
    def log_stretch(self) -> bool:
        """The log stretch inside [0, 1] too (the flip-free default took it)."""
        return VARIANTS[self.variant].get("stretch") == "log"

    @property
    def weighting(self) -> str:
        return self.interpolator.weighting

    @property
    def one_way_flips(self) -> int | None:
        """Flips of the one-directional morph (None: known to flip, not counted)."""
        return self.flips[0]

    @property
    def chosen_flips(self) -> int | None:
        """Flips of the chosen morph (0 when it was known to flip none)."""
        return self.flips[self.variant]

    @property
    def message(self) -> str:
        """One sentence for the user, empty when the one-directional morph was kept."""
        if self.variant == 0:
            return ""
        if VARIANTS[self.variant].get("weighting") == "uniform":   # tried after every area-weighted one
            return (f"The ARAP morphs with area weights flip triangles between t = 0.05 and 0.95; "
                    f"{_describe(VARIANTS[self.variant])} ({self.chosen_flips} flipped)")
        many = "" if self.one_way_flips is None else f" up to {self.one_way_flips}"
        return (f"The one-directional ARAP morph flips{many} triangles between t = 0.05 and "
                f"0.95; {_describe(VARIANTS[self.variant])} ({self.chosen_flips} flipped)")


def most_flipped(interpolator, ts=CHECK_TS) -> int:
    """Most flipped triangles (relative to the source) over the in-betweens at ``ts``."""
    return max(interpolator.flipped(v) for v in interpolator.frames(np.asarray(ts, dtype=np.float64)))


def flip_free_interpolator(source, target, triangles, *, ts=CHECK_TS, variant=None, **kwargs) -> FlipFreeChoice:
    """ARAPInterpolator(source, target, triangles, **kwargs) as the first of the :data:`VARIANTS`
    open to ``kwargs`` (:func:`allowed_variants`) under which none of the in-betweens at ``ts``
    flips a triangle: the one-directional morph when it flips none, else the symmetric one, the
    symmetric one with the log stretch (S(t) = exp(t log S) also inside [0, 1],
    core.engine.stretch; dissimilar glyphs such as "e" -> "o"), then the same with uniform
    weights; when every one flips, the one that flips fewest (the earlier on a tie).

    ``variant``: the index into :data:`VARIANTS` of the first of these morphs that is already
    known to flip nothing at ``ts`` (``compatible_islands(...).stats["flip_free_variant"]``, from
    the check of every island, which uses the default stretch and weighting), which is then built
    without checking again."""
    if variant is not None:
        if "weighting" in kwargs or kwargs.get("stretch", "auto") != "auto":
            raise ValueError("a known flip-free variant was checked with the default stretch and weighting")
        morph = ARAPInterpolator(source, target, triangles, **{**kwargs, **VARIANTS[variant]})
        return FlipFreeChoice(morph, variant, tuple(0 if v == variant else None for v in range(len(VARIANTS))))
    flips = [None] * len(VARIANTS)
    best = None
    for v in allowed_variants(**kwargs):
        morph = ARAPInterpolator(source, target, triangles, **{**kwargs, **VARIANTS[v]})
        flips[v] = most_flipped(morph, ts)
        if best is None or flips[v] < flips[best[0]]:
            best = v, morph
        if flips[v] == 0:
            break
    return FlipFreeChoice(best[1], best[0], tuple(flips))
