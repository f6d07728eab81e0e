# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Curves: two closed planar outlines → a compatibly triangulated mesh morphing from the source
shape into the target shape (paper §3.1), with UV maps from both shapes."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import bpy
import numpy as np

from .common import frame_range, import_core, link_like, make_active, scaled
from .errors import MorphCancelled, MorphError
from .mesh_io import add_uv_map, matrix_np, new_mesh_object, read_curve_outline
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
from .settings import CurveSettings

PLANARITY_TOLERANCE = 1e-4  # relative to the outline's bounding-box diagonal


@dataclass
class CurveWork(Work):
    """Two outlines in the source's plane, and how to triangulate and morph them."""

    source_xy: np.ndarray | None = None   # (k, 2) source outline in plane coordinates
    target_xy: np.ndarray | None = None   # (l, 2) target outline
    plane: object = None                  # core.PlaneFrame of the source outline
    offset: float = 0.0                   # distance of the target's plane along the normal
    anchors: list | None = None           # [(source sample, target sample)] from the selection
    max_edge: float = 0.0
    smooth: bool = True


@dataclass
class CurveResult(BakeResult):
    """What the 2D pipeline built, besides the frames."""

    triangles: np.ndarray | None = None       # (m, 3) compatible triangulation
    source_points: np.ndarray | None = None   # (n, 2) its vertices on the source, the target
    target_points: np.ndarray | None = None
    base: np.ndarray | None = None            # (n, 3) the new mesh (source shape, local frame)
    n_boundary: int = 0
    flipped: dict = field(default_factory=dict)  # t -> flipped or degenerate triangles


def _dedup(points: np.ndarray, ctrl: np.ndarray, eps: float):
    keep = np.linalg.norm(points - np.roll(points, -1, axis=0), axis=1) > eps
    return points[keep], ctrl[keep]


def _anchor_samples(ctrl: np.ndarray, selected: np.ndarray) -> list[int]:
    out = []
    for c in selected:
        hit = np.flatnonzero(ctrl == c)
        if len(hit):
            out.append(int(hit[0]))
    return out


class ARAP_MORPH_OT_morph_curves(MorphOperatorBase, CurveSettings, bpy.types.Operator):
    """Morph the active closed planar curve into the other selected one: a new mesh (the source's \
compatible triangulation) animated as rigidly as possible, with UV maps of both shapes"""

    bl_idname = "arap_morph.morph_curves"
    bl_label = "Morph Curves (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        morph_properties_draw(self, self.layout, mesh=False)
        col = self.layout.column()
        col.prop(self, "use_anchors")
        col.prop(self, "max_edge")
        col.prop(self, "smooth")

    def prepare(self, context) -> CurveWork:
        core = import_core()
        src_obj, tgt_obj = check_pair(context, 'CURVE', space=self.space, source_name=self.source,
                                      target_name=self.target).require()
        fs, fe = frame_range(self, context)
        pa, ca, sel_a = read_curve_outline(src_obj, self.space)
        pb, cb, sel_b = read_curve_outline(tgt_obj, self.space)
        diag = float(np.linalg.norm(np.ptp(np.vstack([pa, pb]), axis=0)))
        tol = PLANARITY_TOLERANCE * max(diag, 1e-12)
        plane_a, plane_b = core.plane_frame(pa), core.plane_frame(pb)
        for ob, plane in ((src_obj, plane_a), (tgt_obj, plane_b)):
            if plane.flatness < 1e-9:
                raise MorphError(f"Curve '{ob.name}' encloses no area (its points lie on a line or "
                                 "coincide)")
        for ob, plane in ((src_obj, plane_a), (tgt_obj, plane_b)):
            if plane.deviation > tol:
                raise MorphError(f"Curve '{ob.name}' is not planar (points up to {plane.deviation:.4g} off "
                                 "its plane); flatten it, e.g. scale by 0 along its normal")
        cos_angle = abs(float(plane_a.n @ plane_b.n))
        if cos_angle < 1 - 1e-6:
            angle = np.degrees(np.arccos(min(1.0, cos_angle)))
            raise MorphError(f"Curves '{src_obj.name}' and '{tgt_obj.name}' lie in planes {angle:.1f}° "
                             "apart; they must be parallel")
        eps = 1e-9 * max(diag, 1e-12)
        pa, ca = _dedup(pa, ca, eps)
        pb, cb = _dedup(pb, cb, eps)
        anchors = None
        if self.use_anchors:
            ia, ib = _anchor_samples(ca, sel_a), _anchor_samples(cb, sel_b)
            if len(ia) != len(ib):
                raise MorphError(f"Anchors: select the same number of control points on both curves "
                                 f"(source '{src_obj.name}': {len(ia)}, target '{tgt_obj.name}': {len(ib)})")
            anchors = list(zip(ia, ib)) or None
        to_local = np.linalg.inv(matrix_np(src_obj.matrix_world)) if self.space == 'WORLD' else None
        plan = self.output_plan(context, fs, fe, f"{src_obj.name}_ARAP_{tgt_obj.name}", to_local)
        return CurveWork(
            source_name=src_obj.name, target_name=tgt_obj.name, method=self.method, space=self.space,
            plan=plan, source_xy=plane_a.to_plane(pa), target_xy=plane_a.to_plane(pb), plane=plane_a,
            offset=float(np.mean(plane_a.height(pb))), anchors=anchors, max_edge=self.max_edge,
            smooth=self.smooth)

    @staticmethod
    def compute(job: Job, progress, is_cancelled) -> CurveResult:
        work: CurveWork = job.work
        core = import_core()
        t0 = time.perf_counter()
        names = (f"source curve '{work.source_name}'", f"target curve '{work.target_name}'")
        progress(0.02, "boundary correspondence")
        try:
            a3, b3 = core.match_contours(work.source_xy, work.target_xy, anchors=work.anchors, names=names)
            progress(0.08, "compatible triangulation")
            size2 = float(np.linalg.norm(np.ptp(work.source_xy, axis=0)))
            max_edge = work.max_edge * size2 if work.max_edge > 0 else None
            ct = core.compatible_triangulation(a3, b3, max_edge=max_edge, smooth=work.smooth, names=names)
        except ValueError as exc:
            raise MorphError(str(exc)) from exc
        if is_cancelled():
            raise MorphCancelled()
        sp = np.asarray(ct.source_points, dtype=np.float64)
        tp = np.asarray(ct.target_points, dtype=np.float64)
        triangles = np.asarray(ct.triangles, dtype=np.int64)
        progress(0.45, "factorising")
        if work.method == 'LINEAR':
            morph2d = core.LinearBlend(sp, tp)
        else:
            try:
                morph2d = core.ARAPInterpolator(sp, tp, triangles, symmetric=work.method == 'ARAP_SYMMETRIC')
            except ValueError as exc:
                raise MorphError(f"Cannot morph the triangulation: {exc}") from exc
        morph = core.PlanarMorph(morph2d, work.plane, work.offset, triangles=triangles)
        base = morph.lift(sp[None], [0.0])[0]
        inv = work.plan.to_local
        base = base if inv is None else base @ inv[:3, :3].T + inv[:3, 3]
        info = PrecomputeInfo(seconds=time.perf_counter() - t0)
        diagonal = float(np.linalg.norm(np.ptp(sp, axis=0)))
        playback = compute_output(job, morph, len(sp), diagonal, scaled(progress, 0.5, 0.5), is_cancelled)
        messages = [playback_message(work.plan, playback)]
        if morph.flipped:
            worst_t = max(morph.flipped, key=morph.flipped.get)
            hint = "" if work.method == 'LINEAR' else "; try a larger Max Edge or a lower curve resolution"
            messages.append(('WARNING', f"{len(morph.flipped)} of the {morph.evaluated} shapes evaluated along the "
                                        f"path (baked and checked) have flipped or degenerate triangles (up to "
                                        f"{morph.flipped[worst_t]} at t = {worst_t:.3f}){hint}"))
        return CurveResult(n_vertices=len(sp), ts=playback.ts, coords=playback.coords, deviation=playback.deviation,
                           measured=playback.measured, precompute=info, messages=messages,
                           triangles=triangles, source_points=sp, target_points=tp, base=base,
                           n_boundary=int(len(a3)), flipped=dict(morph.flipped))

    def finish(self, context, job: Job) -> str:
        work: CurveWork = job.work
        result: CurveResult = job.result
        src_obj = bpy.data.objects.get(work.source_name)
        if src_obj is None:
            raise MorphError(f"The source '{work.source_name}' was removed during the morph")
        new_obj = new_mesh_object(work.plan.new_name, result.base, result.triangles,
                                  matrix=src_obj.matrix_world.copy())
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
        }
        what = self.bake_into(new_obj, job)
        make_active(context, new_obj)
        return f"{result.n_vertices} vertices, {len(result.triangles)} triangles; {what}"


classes = (ARAP_MORPH_OT_morph_curves,)

register, unregister = bpy.utils.register_classes_factory(classes)
