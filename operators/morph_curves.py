# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Curves: two planar curve or text objects (closed outlines: separate parts, holes) → one
compatibly triangulated mesh morphing from the source shape into the target shape (paper §3.1),
with UV maps from both shapes.  The outlines are read by :mod:`.curve_outlines`; one outline each
takes the single-polygon pipeline (with anchors), several take ``core.compatible_islands``."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import bpy
import numpy as np

from .common import check_curve_detail, frame_range, import_core, link_like, make_active, scaled
from .curve_outlines import filled_shape_warning, thickness_plan
from .curve_pair import check_anchors, check_parts, read_curve_pair
from .errors import MorphCancelled, MorphError
from .mesh_io import add_uv_map, matrix_np, new_mesh_object
from .runner import (
    BakeResult,
    Job,
    MorphOperatorBase,
    PrecomputeInfo,
    Work,
    compute_output,
    morph_properties_draw,
    playback_message,
)
from .selection import check_pair
from .settings import CurveSettings, draw_curve_settings

STRETCH = {'AUTO': "auto", 'LINEAR': "linear", 'LOG': "log"}


@dataclass
class CurveWork(Work):
    """The outlines of both shapes in the source's plane, and how to triangulate and morph them."""

    source_xy: list | None = None         # [(k, 2)] source outlines in plane coordinates
    target_xy: list | None = None         # [(l, 2)] target outlines (the same plane frame)
    plane: object = None                  # core.PlaneFrame of the source outlines
    offset: float = 0.0                   # distance of the target's plane along the normal
    anchors: list | None = None           # [(source sample, target sample)] from the selection
    max_edge: float = 0.0
    detail: float = 8.0
    smooth: bool = True
    mirror: bool = False                  # target_xy is the mirror image of the target
    pairing: str = "auto"
    stretch: str = "auto"
    names: tuple = ("source", "target")   # how messages call the two shapes
    thickness: float = 0.0                # > 0: the result gets a Solidify modifier this thick


@dataclass
class CurveMesh:
    """The compatible triangulation of the two shapes, and what the report says about it."""

    source_points: np.ndarray   # (n, 2)
    target_points: np.ndarray   # (n, 2)
    triangles: np.ndarray       # (m, 3), counter-clockwise in both
    n_boundary: int
    n_islands: int = 1
    n_holes: int = 0
    mirror_note: str = ""       # the mirror check's report line, if any
    flip_free_variant: int | None = None   # the default morph's variant that no island flips, if checked


@dataclass
class CurveResult(BakeResult):
    """What the 2D pipeline built, besides the frames."""

    triangles: np.ndarray | None = None       # (m, 3) compatible triangulation
    source_points: np.ndarray | None = None   # (n, 2) its vertices on the source, the target
    target_points: np.ndarray | None = None
    base: np.ndarray | None = None            # (n, 3) the new mesh (source shape, local frame)
    n_boundary: int = 0
    n_islands: int = 1
    n_holes: int = 0
    symmetric: bool = False                   # the symmetric variant was used
    stretch: str = "auto"                     # the stretch it used ("log": the flip-free default took it)
    weighting: str = "area"                   # the simplex weights ("uniform": the flip-free default took them)
    flipped: dict = field(default_factory=dict)  # t -> flipped or degenerate triangles


def mirror_message(info: dict, names: tuple, mirror: bool) -> str:
    """The report line of the mirror check (``match_contours(..., return_info=True)`` on the
    target as morphed), empty when the target as morphed keeps parts in place well enough."""
    if not info["mirror_better"]:
        return ""
    better = f"{1.0 / info['mirror_ratio']:.1f} times better"
    if mirror:
        return (f"The {names[0]} matches the {names[1]} as given much better than its mirror image (parts "
                f"stay in place {better}): turn Mirror Target off")
    return (f"The {names[0]} matches the mirror image of the {names[1]} much better (parts stay in place "
            f"{better}): the shapes face opposite ways; try Mirror Target")


def _largest(outlines: list, items: list):
    """The item of the outline of largest area."""
    def area(p):
        return 0.5 * abs(float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])))
    return items[int(np.argmax([area(p) for p in outlines]))]


class ARAP_MORPH_OT_morph_curves(MorphOperatorBase, CurveSettings, bpy.types.Operator):
    """Morph the active planar curve or text into the other selected one (closed outlines, with holes \
and separate parts): a new mesh (a compatible triangulation) animated as rigidly as possible, with UV maps \
of both shapes"""

    bl_idname = "arap_morph.morph_curves"
    bl_label = "Morph Curves (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        morph_properties_draw(self, self.layout, mesh=False)
        draw_curve_settings(self, self.layout.column())

    def prepare(self, context) -> CurveWork:
        core = import_core()
        check_curve_detail(self.detail, self.max_edge)
        src_obj, tgt_obj = check_pair(context, 'CURVE', space=self.space, source_name=self.source,
                                      target_name=self.target).require()
        fs, fe = frame_range(self, context)
        pair = read_curve_pair(src_obj, tgt_obj, context.evaluated_depsgraph_get(), self.space,
                               mirror=self.mirror_target, core=core)
        check_parts(pair, self.pairing.lower(), core)
        anchors = check_anchors(pair, src_obj, tgt_obj) if self.use_anchors else None
        to_local = np.linalg.inv(matrix_np(src_obj.matrix_world)) if self.space == 'WORLD' else None
        plan = self.output_plan(context, fs, fe, f"{src_obj.name}_ARAP_{tgt_obj.name}", to_local)
        thickness, solid_note = thickness_plan(src_obj, tgt_obj)
        return CurveWork(
            source_name=src_obj.name, target_name=tgt_obj.name, method=self.method, space=self.space,
            plan=plan, source_xy=pair.source_xy, target_xy=pair.target_xy, plane=pair.plane, offset=pair.offset,
            anchors=anchors, max_edge=self.max_edge, detail=self.detail, smooth=self.smooth, mirror=self.mirror_target,
            pairing=self.pairing.lower(), stretch=STRETCH[self.stretch],
            messages=[('WARNING', w) for w in (filled_shape_warning(src_obj, "source"),
                                               filled_shape_warning(tgt_obj, "target"), solid_note) if w],
            thickness=thickness,
            names=pair.names)

    @staticmethod
    def triangulate(work: CurveWork, core, progress=None) -> CurveMesh:
        """The compatible triangulation: one outline each by the single-polygon pipeline (anchors),
        else by ``compatible_islands`` (which reports to ``progress(fraction, text)`` as its pieces
        get done; a MorphCancelled raised there stops it); with the mirror check."""
        names = work.names
        size = float(np.linalg.norm(np.ptp(np.vstack(work.source_xy), axis=0)))
        max_edge = work.max_edge * size if work.max_edge > 0 else None
        if len(work.source_xy) == 1 and len(work.target_xy) == 1:   # one outline each: the §3.1 pipeline
            compiled = core.planar.compatible.uses_compiled(None, len(work.source_xy[0]))
            a3, b3, info = core.match_contours(work.source_xy[0], work.target_xy[0], anchors=work.anchors,
                                               names=names, return_info=True, compiled=compiled)
            ct = core.compatible_triangulation(a3, b3, max_edge=max_edge, names=names, smooth=work.smooth,
                                               detail=work.detail)
            return CurveMesh(ct.source_points, ct.target_points, ct.triangles, int(ct.n_boundary),
                             mirror_note=mirror_message(info, names, work.mirror))
        res = core.compatible_islands(work.source_xy, work.target_xy, pairing=work.pairing, max_edge=max_edge,
                                      detail=work.detail, options=core.planar.CompatibleOptions(smooth=work.smooth),
                                      names=names, progress=progress)
        # the mirror check on the outer outline of the largest island, as cleaned and matched
        loops = [isl.loops[0] for isl in res.islands]
        outer = _largest([res.source_points[lp] for lp in loops], loops)
        _, _, info = core.match_contours(res.source_points[outer], res.target_points[outer], names=names,
                                         return_info=True,
                                         compiled=core.planar.compatible.uses_compiled(None, len(outer)))
        n_boundary = sum(len(lp) for isl in res.islands for lp in isl.loops)
        holes = sum(len(isl.source_holes) for isl in res.islands)
        return CurveMesh(res.source_points, res.target_points, res.triangles, n_boundary, len(res.islands), holes,
                         mirror_message(info, names, work.mirror), res.stats["flip_free_variant"])

    @staticmethod
    def compute(job: Job, progress, is_cancelled) -> CurveResult:
        work: CurveWork = job.work
        core = import_core()
        t0 = time.perf_counter()
        progress(0.02, "compatible triangulation")

        def pieces(fraction, text):
            progress(0.02 + 0.4 * fraction, f"compatible triangulation: {text}")
            if is_cancelled():
                raise MorphCancelled()

        try:
            cm = ARAP_MORPH_OT_morph_curves.triangulate(work, core, pieces)
        except (ValueError, RuntimeError) as exc:
            raise MorphError(str(exc)) from exc
        if is_cancelled():
            raise MorphCancelled()
        sp, tp = np.asarray(cm.source_points, dtype=np.float64), np.asarray(cm.target_points, dtype=np.float64)
        triangles = np.asarray(cm.triangles, dtype=np.int64)
        messages = [('WARNING', cm.mirror_note)] if cm.mirror_note else []
        progress(0.45, "factorising")
        symmetric, stretch, weighting = work.method == 'ARAP_SYMMETRIC', work.stretch, "area"
        try:
            if work.method == 'LINEAR':
                morph2d = core.LinearBlend(sp, tp)
            elif symmetric:
                morph2d = core.ExtrapolatedMorph(core.ARAPInterpolator(sp, tp, triangles, symmetric=True,
                                                                       stretch=work.stretch))
            else:
                # the islands were checked one by one: the variant found is the whole mesh's
                known = cm.flip_free_variant if work.stretch == "auto" else None
                choice = core.flip_free_interpolator(sp, tp, triangles, stretch=work.stretch, variant=known)
                morph2d, symmetric, stretch = choice.morph, choice.symmetric, choice.morph.stretch
                weighting = choice.weighting
                if choice.message:
                    messages.append(('INFO', choice.message))
        except ValueError as exc:
            raise MorphError(f"Cannot morph the triangulation: {exc}") from exc
        morph = core.PlanarMorph(morph2d, work.plane, work.offset, triangles=triangles)
        base = morph.lift(sp[None], [0.0])[0]
        inv = work.plan.to_local
        base = base if inv is None else base @ inv[:3, :3].T + inv[:3, 3]
        info = PrecomputeInfo(seconds=time.perf_counter() - t0)
        diagonal = float(np.linalg.norm(np.ptp(sp, axis=0)))
        playback = compute_output(job, morph, len(sp), diagonal, scaled(progress, 0.5, 0.5), is_cancelled)
        messages.insert(0, playback_message(work.plan, playback))
        if morph.flipped:
            worst_t = max(morph.flipped, key=morph.flipped.get)
            hint = "" if work.method == 'LINEAR' else "; try another Detail, Mirror Target or Pairing"
            messages.append(('WARNING', f"{len(morph.flipped)} of the {morph.evaluated} shapes evaluated along the "
                                        f"path (baked and checked) have flipped or degenerate triangles (up to "
                                        f"{morph.flipped[worst_t]} at t = {worst_t:.3f}){hint}"))
        return CurveResult(n_vertices=len(sp), ts=playback.ts, coords=playback.coords, deviation=playback.deviation,
                           measured=playback.measured, precompute=info, messages=messages,
                           triangles=triangles, source_points=sp, target_points=tp, base=base,
                           n_boundary=cm.n_boundary, n_islands=cm.n_islands, n_holes=cm.n_holes, symmetric=symmetric,
                           stretch=stretch, weighting=weighting, flipped=dict(morph.flipped))

    def finish(self, context, job: Job) -> str:
        work: CurveWork = job.work
        result: CurveResult = job.result
        src_obj = bpy.data.objects.get(work.source_name)
        if src_obj is None:
            raise MorphError(f"The source '{work.source_name}' was removed during the morph")
        new_obj = new_mesh_object(work.plan.new_name, result.base, result.triangles, like=src_obj)
        self.adopt(new_obj)
        mesh = new_obj.data
        for mat in src_obj.data.materials:
            mesh.materials.append(mat)

        def bounds_uv(p):
            lo, hi = p.min(axis=0), p.max(axis=0)
            return (p - lo) / np.where(hi - lo > 0, hi - lo, 1.0)
        add_uv_map(mesh, "UVMap", bounds_uv(result.source_points))
        add_uv_map(mesh, "UVMap Target", bounds_uv(result.target_points))
        mesh.uv_layers.active_index = 0
        link_like(new_obj, src_obj, context)
        plan = work.plan
        new_obj["arap_morph"] = {
            "source": work.source_name, "target": work.target_name, "method": work.method,
            "t_min": self.t_min, "t_max": self.t_max, "frame_start": plan.frame_start, "frame_end": plan.frame_end,
            "space": work.space, "boundary_vertices": result.n_boundary, "flipped_shapes": len(result.flipped),
            "islands": result.n_islands, "holes": result.n_holes, "symmetric": result.symmetric,
            "stretch": result.stretch, "weighting": result.weighting, "mirror_target": work.mirror,
        }
        what = self.bake_into(new_obj, job)
        if work.thickness > 0:  # after a point cache's Mesh Cache, which needs the flat mesh
            solid = new_obj.modifiers.new("Solidify", 'SOLIDIFY')
            solid.thickness, solid.offset, solid.use_even_offset = work.thickness, 0.0, True
        make_active(context, new_obj)
        parts = f"{result.n_islands} part{'s' * (result.n_islands != 1)}, {result.n_holes} " \
                f"hole{'s' * (result.n_holes != 1)}"
        return f"{parts}: {result.n_vertices} vertices, {len(result.triangles)} triangles; {what}"


classes = (ARAP_MORPH_OT_morph_curves,)

register, unregister = bpy.utils.register_classes_factory(classes)
