# SPDX-License-Identifier: GPL-3.0-or-later
"""The two shapes of a Morph Curves pair, read and checked as far as is cheap (no triangulation):
their outlines in the source's plane, the two planes, and each outline's validity and the parts
and holes paired between the shapes. One reader for the operator and the sidebar's status line,
so both refuse with the same words."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .curve_outlines import SplineOutline, object_word, read_outlines
from .errors import MorphError

PLANARITY_TOLERANCE = 1e-4  # relative to the outline's bounding-box diagonal


@dataclass
class CurvePair:
    """Both shapes' outlines, sampled, and in the plane frame of the source."""

    source: list[SplineOutline]   # in the requested space
    target: list[SplineOutline]
    plane: object                 # core.PlaneFrame of the source outlines
    source_xy: list               # [(k, 2)] source outlines in plane coordinates
    target_xy: list               # [(l, 2)] target outlines, mirrored with Mirror Target
    offset: float                 # distance of the target's plane along the normal
    names: tuple                  # how messages call the two shapes ("source text 'Hello'", ...)


def check_plane(src_obj, tgt_obj, pa: np.ndarray, pb: np.ndarray, core):
    """The plane of the source outlines; MorphError unless both shapes are planar, enclose area and
    lie in parallel planes."""
    diag = float(np.linalg.norm(np.ptp(np.vstack([pa, pb]), axis=0)))
    tol = PLANARITY_TOLERANCE * max(diag, 1e-12)
    plane_a, plane_b = core.plane_frame(pa), core.plane_frame(pb)
    for ob, plane in ((src_obj, plane_a), (tgt_obj, plane_b)):
        if plane.flatness < 1e-9:
            raise MorphError(f"{object_word(ob)} '{ob.name}' encloses no area (its points lie on a line or coincide)")
    for ob, plane in ((src_obj, plane_a), (tgt_obj, plane_b)):
        if plane.deviation > tol:
            raise MorphError(f"{object_word(ob)} '{ob.name}' is not planar (points up to {plane.deviation:.4g} off "
                             "its plane); flatten it, e.g. scale by 0 along its normal")
    cos_angle = abs(float(plane_a.n @ plane_b.n))
    if cos_angle < 1 - 1e-6:
        angle = np.degrees(np.arccos(min(1.0, cos_angle)))
        raise MorphError(f"{object_word(src_obj)} '{src_obj.name}' and {object_word(tgt_obj).lower()} "
                         f"'{tgt_obj.name}' lie in planes {angle:.1f}° apart; they must be parallel")
    return plane_a


def mirrored(outlines: list) -> list:
    """The outlines flipped left to right about the middle of their bounding box."""
    lo, hi = np.min([o.min(axis=0) for o in outlines], axis=0), np.max([o.max(axis=0) for o in outlines], axis=0)
    cx = 0.5 * (lo[0] + hi[0])
    return [np.column_stack([2.0 * cx - o[:, 0], o[:, 1]]) for o in outlines]


def read_curve_pair(src_obj, tgt_obj, depsgraph, space: str, *, mirror: bool, core) -> CurvePair:
    """Both shapes as the viewport shows them, checked for planarity (MorphError otherwise)."""
    sa = read_outlines(src_obj, depsgraph, space)
    sb = read_outlines(tgt_obj, depsgraph, space)
    pb = np.vstack([o.points for o in sb])
    plane = check_plane(src_obj, tgt_obj, np.vstack([o.points for o in sa]), pb, core)
    target_xy = [plane.to_plane(o.points) for o in sb]
    return CurvePair(source=sa, target=sb, plane=plane, source_xy=[plane.to_plane(o.points) for o in sa],
                     target_xy=mirrored(target_xy) if mirror else target_xy,
                     offset=float(np.mean(plane.height(pb))),
                     names=(f"source {object_word(src_obj).lower()} '{src_obj.name}'",
                            f"target {object_word(tgt_obj).lower()} '{tgt_obj.name}'"))


def check_parts(pair: CurvePair, pairing: str, core) -> None:
    """MorphError, in the triangulation's own words, for an outline that is degenerate or crosses
    itself, outlines of one shape that touch, and unequal numbers of parts or of holes in paired
    parts; the checks the triangulation starts with (one outline each: the single-polygon pipeline's)."""
    names = pair.names
    try:
        if len(pair.source_xy) == 1 and len(pair.target_xy) == 1:
            core.planar.clean_polygon(pair.source_xy[0], names[0])
            core.planar.clean_polygon(pair.target_xy[0], names[1])
            return
        src, isl_s = core.planar.island_pairing.classify_outlines(pair.source_xy, names[0])
        tgt, isl_t = core.planar.island_pairing.classify_outlines(pair.target_xy, names[1])
        core.planar.island_pairing.pair_islands(src, isl_s, tgt, isl_t, pairing=pairing, names=names)
    except ValueError as exc:
        raise MorphError(str(exc)) from exc


def _anchor_samples(ctrl: np.ndarray, selected: np.ndarray) -> list[int]:
    out = []
    for c in selected:
        hit = np.flatnonzero(ctrl == c)
        if len(hit):
            out.append(int(hit[0]))
    return out


def check_anchors(pair: CurvePair, src_obj, tgt_obj) -> list | None:
    """Anchors from Selection: [(source sample, target sample)] of the selected control points (None
    when none are selected); MorphError unless each shape has one outline and both the same number
    of selected points."""
    sa, sb = pair.source, pair.target
    if len(sa) != 1 or len(sb) != 1:
        raise MorphError(f"Anchors from Selection needs one outline on each side (source '{src_obj.name}' "
                         f"has {len(sa)}, target '{tgt_obj.name}' has {len(sb)}); turn it off")
    ia, ib = _anchor_samples(sa[0].control, sa[0].selected), _anchor_samples(sb[0].control, sb[0].selected)
    if len(ia) != len(ib):
        raise MorphError(f"Anchors: select the same number of control points on both curves "
                         f"(source '{src_obj.name}': {len(ia)}, target '{tgt_obj.name}': {len(ib)})")
    return list(zip(ia, ib)) or None
