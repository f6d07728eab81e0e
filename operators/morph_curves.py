# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Curves: two closed planar outlines → a compatibly triangulated mesh morphing from the source
shape into the target shape (paper §3.1), with UV maps from both shapes."""
from __future__ import annotations

import time

import bpy
import numpy as np
from bpy.props import BoolProperty, FloatProperty

from .common import (
    MorphCancelled,
    MorphError,
    check_scale,
    frame_range,
    import_core,
    link_like,
    make_active,
    resolve_pair,
)
from .mesh_io import add_uv_map, matrix_np, new_mesh_object, read_curve_outline
from .runner import Job, MorphOperatorBase, morph_properties_draw

PLANARITY_TOLERANCE = 1e-4  # relative to the outline's bounding-box diagonal


def plane_frame(points: np.ndarray):
    """Best-fit plane of ``points``: (origin, u, v, n, max deviation, in-plane extent).

    The extent is the second singular value over the first: about 0 when the points lie on a line."""
    c = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[2] / np.linalg.norm(vt[2])
    axes = np.eye(3)
    # u: the world X axis in the plane (Y when the plane is perpendicular to X)
    e = axes[0] if abs(n[0]) < 0.9 else axes[1]
    u = e - (e @ n) * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    up = axes[2] if abs(n[2]) < 0.9 else axes[1]
    if v @ up < 0:  # keep the picture upright: v points "up"
        n, v = -n, -v
    deviation = float(np.max(np.abs((points - c) @ n)))
    flatness = float(sv[1] / sv[0]) if sv[0] > 0 else 0.0
    return c, u, v, n, deviation, flatness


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


def _pipeline_2d(core):
    """core.match_contours / core.compatible_triangulation (or their modules before export)."""
    mc = getattr(core, "match_contours", None)
    ct = getattr(core, "compatible_triangulation", None)
    try:
        if mc is None:
            from ..core.planar.contours import match_contours as mc
        if ct is None:
            from ..core.planar.compatible import compatible_triangulation as ct
    except ImportError as exc:
        raise MorphError(f"The 2D pipeline is not available in this build ({exc})") from exc
    return mc, ct


class PlanarMorph:
    """A 2D morph lifted into the source's plane: c + x u + y v + t h n.

    With ``triangles`` it also counts, per evaluated frame, the triangles that are flipped or
    degenerate (ARAP does not guarantee none): ``flipped`` maps t -> count."""

    def __init__(self, morph2d, origin, u, v, n, offset, triangles=None):
        self.morph2d = morph2d
        self.origin, self.u, self.v, self.n, self.offset = origin, u, v, n, offset
        self.triangles = triangles
        self.flipped = {}

    def lift(self, xy, t):
        return (self.origin + xy[..., :1] * self.u + xy[..., 1:2] * self.v
                + np.asarray(t).reshape(-1, 1, 1)[..., :1] * self.offset * self.n)

    def frames(self, ts):
        ts = np.asarray(ts, dtype=np.float64).ravel()
        xy = np.asarray(self.morph2d.frames(ts))
        if self.triangles is not None:
            a, b, c = (xy[:, self.triangles[:, i]] for i in range(3))
            area2 = ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                     - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
            bad = np.count_nonzero(~(area2 > 0), axis=1)
            for t, k in zip(ts, bad):
                if k:
                    self.flipped[float(t)] = int(k)
        return self.lift(xy, ts)


class Linear2D:
    def __init__(self, a, b):
        self.a, self.b = a, b

    def frames(self, ts):
        ts = np.asarray(ts, dtype=np.float64).reshape(-1, 1, 1)
        return (1 - ts) * self.a[None] + ts * self.b[None]


class ARAP_MORPH_OT_morph_curves(MorphOperatorBase, bpy.types.Operator):
    """Morph the active closed planar curve into the other selected one: a new mesh (the source's \
compatible triangulation) animated as rigidly as possible, with UV maps of both shapes"""

    bl_idname = "arap_morph.morph_curves"
    bl_label = "Morph Curves (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    use_anchors: BoolProperty(
        name="Anchors from Selection",
        description=("Make the selected control points correspond, in order (the k-th selected point "
                     "of the source ↔ the k-th of the target); between them the matching is automatic"),
        default=False,
    )
    max_edge: FloatProperty(
        name="Max Edge",
        description="Longest triangle edge relative to the shape's bounding-box diagonal "
                    "(0 = automatic)",
        default=0.0,
        min=0.0,
        soft_max=0.5,
        precision=3,
    )
    smooth: BoolProperty(
        name="Smooth",
        description="Compatible mesh smoothing (better triangle shapes, slower)",
        default=True,
    )

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        morph_properties_draw(self, self.layout, mesh=False)
        col = self.layout.column()
        col.prop(self, "use_anchors")
        col.prop(self, "max_edge")
        col.prop(self, "smooth")

    def prepare(self, context) -> Job:
        src_obj, tgt_obj = resolve_pair(context, self.source, self.target, ('CURVE',), "curve")
        if self.space == 'WORLD':
            check_scale(src_obj, "source")
            check_scale(tgt_obj, "target")
        fs, fe = frame_range(self, context)
        pa, ca, sel_a = read_curve_outline(src_obj, self.space)
        pb, cb, sel_b = read_curve_outline(tgt_obj, self.space)
        diag = float(np.linalg.norm(np.ptp(np.vstack([pa, pb]), axis=0)))
        tol = PLANARITY_TOLERANCE * max(diag, 1e-12)
        origin, u, v, n, dev_a, width_a = plane_frame(pa)
        _, _, _, nb, dev_b, width_b = plane_frame(pb)
        for ob, width in ((src_obj, width_a), (tgt_obj, width_b)):
            if width < 1e-9:
                raise MorphError(f"Curve '{ob.name}' encloses no area (its points lie on a line or "
                                 "coincide)")
        if dev_a > tol:
            raise MorphError(f"Curve '{src_obj.name}' is not planar (points up to {dev_a:.4g} off "
                             "its plane); flatten it, e.g. scale by 0 along its normal")
        if dev_b > tol:
            raise MorphError(f"Curve '{tgt_obj.name}' is not planar (points up to {dev_b:.4g} off "
                             "its plane); flatten it, e.g. scale by 0 along its normal")
        if abs(float(n @ nb)) < 1 - 1e-6:
            angle = np.degrees(np.arccos(min(1.0, abs(float(n @ nb)))))
            raise MorphError(f"Curves '{src_obj.name}' and '{tgt_obj.name}' lie in planes {angle:.1f}° "
                             "apart; they must be parallel")
        eps = 1e-9 * max(diag, 1e-12)
        pa, ca = _dedup(pa, ca, eps)
        pb, cb = _dedup(pb, cb, eps)
        basis = np.stack([u, v], axis=1)
        anchors = None
        if self.use_anchors:
            ia, ib = _anchor_samples(ca, sel_a), _anchor_samples(cb, sel_b)
            if len(ia) != len(ib):
                raise MorphError(f"Anchors: select the same number of control points on both curves "
                                 f"(source '{src_obj.name}': {len(ia)}, target '{tgt_obj.name}': {len(ib)})")
            anchors = list(zip(ia, ib)) or None
        job = Job(kind="curve", src_name=src_obj.name, tgt_name=tgt_obj.name, method=self.method,
                  space=self.space, a2=(pa - origin) @ basis, b2=(pb - origin) @ basis,
                  plane=(origin, u, v, n), offset=float(np.mean((pb - origin) @ n)), anchors=anchors,
                  max_edge=self.max_edge, smooth=self.smooth)
        job.to_local = (np.linalg.inv(matrix_np(src_obj.matrix_world)) if self.space == 'WORLD' else None)
        self.prepare_output(context, job, fs, fe, f"{src_obj.name}_ARAP_{tgt_obj.name}")
        _pipeline_2d(import_core())  # fail early when the 2D pipeline is missing
        return job

    @staticmethod
    def compute(job, progress, is_cancelled):
        t0 = time.perf_counter()
        match_contours, compatible_triangulation = _pipeline_2d(import_core())
        names = (f"source curve '{job.src_name}'", f"target curve '{job.tgt_name}'")
        progress(0.02, "boundary correspondence")
        try:
            a3, b3 = match_contours(job.a2, job.b2, anchors=job.anchors, names=names)
            progress(0.08, "compatible triangulation")
            size2 = float(np.linalg.norm(np.ptp(job.a2, axis=0)))
            max_edge = job.max_edge * size2 if job.max_edge > 0 else None
            ct = compatible_triangulation(a3, b3, max_edge=max_edge, smooth=job.smooth, names=names)
        except ValueError as exc:
            raise MorphError(str(exc)) from exc
        if is_cancelled():
            raise MorphCancelled()
        sp = np.asarray(ct.source_points, dtype=np.float64)
        tp = np.asarray(ct.target_points, dtype=np.float64)
        job.triangles = np.asarray(ct.triangles, dtype=np.int64)
        job.source_points, job.target_points = sp, tp
        job.n_boundary = int(len(a3))
        progress(0.45, "factorising")
        if job.method == 'LINEAR':
            morph2d = Linear2D(sp, tp)
        else:
            core = import_core()
            try:
                morph2d = core.ARAPInterpolator(sp, tp, job.triangles, symmetric=job.method == 'ARAP_SYMMETRIC')
            except ValueError as exc:
                raise MorphError(f"Cannot morph the triangulation: {exc}") from exc
        morph = PlanarMorph(morph2d, *job.plane, job.offset, triangles=job.triangles)
        base = morph.lift(sp[None], [0.0])[0]
        inv = job.to_local
        job.base = base if inv is None else base @ inv[:3, :3].T + inv[:3, 3]
        job.n_vertices = len(sp)
        job.info = {"precompute": time.perf_counter() - t0}
        MorphOperatorBase.compute_frames(job, morph, lambda f, s=None: progress(0.5 + 0.5 * f, s),
                                         is_cancelled)
        job.flipped = dict(morph.flipped)
        if morph.flipped:
            worst_t = max(morph.flipped, key=morph.flipped.get)
            hint = "" if job.method == 'LINEAR' else "; try a larger Max Edge or a lower curve resolution"
            job.messages.append(('WARNING', f"{len(morph.flipped)} of {len(job.ts)} baked shapes have flipped "
                                            f"or degenerate triangles (up to {morph.flipped[worst_t]} at "
                                            f"t = {worst_t:.3f}){hint}"))

    def finish(self, context, job) -> str:
        src_obj = bpy.data.objects.get(job.src_name)
        if src_obj is None:
            raise MorphError(f"The source '{job.src_name}' was removed during the morph")
        new_obj = new_mesh_object(job.new_name, job.base, job.triangles, matrix=src_obj.matrix_world.copy())
        job.new_obj = new_obj
        mesh = new_obj.data
        for mat in src_obj.data.materials:
            mesh.materials.append(mat)

        def bounds_uv(p):
            lo, hi = p.min(axis=0), p.max(axis=0)
            return (p - lo) / np.where(hi - lo > 0, hi - lo, 1.0)
        add_uv_map(mesh, "UVMap", bounds_uv(job.source_points))
        add_uv_map(mesh, "UVMap Target", bounds_uv(job.target_points))
        mesh.uv_layers.active_index = 0
        link_like(new_obj, src_obj, context)
        new_obj["arap_morph"] = {
            "source": job.src_name, "target": job.tgt_name, "method": job.method,
            "t_min": self.t_min, "t_max": self.t_max, "frame_start": job.fs, "frame_end": job.fe,
            "space": job.space, "boundary_vertices": job.n_boundary,
            "flipped_shapes": len(getattr(job, "flipped", {})),
        }
        what = self.bake_into(new_obj, job)
        make_active(context, new_obj)
        return f"{job.n_vertices} vertices, {len(job.triangles)} triangles; {what}"


classes = (ARAP_MORPH_OT_morph_curves,)

register, unregister = bpy.utils.register_classes_factory(classes)
