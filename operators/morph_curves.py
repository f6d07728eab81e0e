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
    Progress,
    check_scale,
    frame_range,
    import_core,
    link_like,
    make_active,
    remove_object,
    resolve_pair,
)
from .mesh_io import add_uv_map, matrix_np, new_mesh_object, read_curve_outline
from .morph_meshes import MorphOperatorBase, morph_properties_draw

PLANARITY_TOLERANCE = 1e-4  # relative to the outline's bounding-box diagonal


def plane_frame(points: np.ndarray):
    """Best-fit plane of ``points``: (origin, u, v, n, max deviation)."""
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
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
    return c, u, v, n, deviation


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
            from ..core.contours import match_contours as mc
        if ct is None:
            from ..core.compatible import compatible_triangulation as ct
    except ImportError as exc:
        raise MorphError(f"The 2D pipeline is not available in this build ({exc})") from exc
    return mc, ct


class PlanarMorph:
    """A 2D morph lifted into the source's plane: c + x u + y v + t h n."""

    def __init__(self, morph2d, origin, u, v, n, offset):
        self.morph2d = morph2d
        self.origin, self.u, self.v, self.n, self.offset = origin, u, v, n, offset

    def lift(self, xy, t):
        return (self.origin + xy[..., :1] * self.u + xy[..., 1:2] * self.v
                + np.asarray(t).reshape(-1, 1, 1)[..., :1] * self.offset * self.n)

    def frames(self, ts):
        ts = np.asarray(ts, dtype=np.float64).ravel()
        xy = np.asarray(self.morph2d.frames(ts))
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

    def invoke(self, context, event):
        return self.execute(context)

    def execute(self, context):
        new_obj = None
        progress = Progress(context, "Morph Curves")
        t0 = time.perf_counter()
        try:
            src_obj, tgt_obj = resolve_pair(context, self.source, self.target, ('CURVE',), "curve")
            if self.space == 'WORLD':
                check_scale(src_obj, "source")
                check_scale(tgt_obj, "target")
            fs, fe = frame_range(self, context)
            pa, ca, sel_a = read_curve_outline(src_obj, self.space)
            pb, cb, sel_b = read_curve_outline(tgt_obj, self.space)
            diag = float(np.linalg.norm(np.ptp(np.vstack([pa, pb]), axis=0)))
            tol = PLANARITY_TOLERANCE * max(diag, 1e-12)
            origin, u, v, n, dev_a = plane_frame(pa)
            if dev_a > tol:
                raise MorphError(f"Curve '{src_obj.name}' is not planar (points up to {dev_a:.4g} off "
                                 "its plane); flatten it, e.g. scale by 0 along its normal")
            _, _, _, nb, dev_b = plane_frame(pb)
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
            a2 = (pa - origin) @ basis
            b2 = (pb - origin) @ basis
            offset = float(np.mean((pb - origin) @ n))
            anchors = None
            if self.use_anchors:
                ia, ib = _anchor_samples(ca, sel_a), _anchor_samples(cb, sel_b)
                if len(ia) != len(ib):
                    raise MorphError(f"Anchors: select the same number of control points on both curves "
                                     f"(source '{src_obj.name}': {len(ia)}, target '{tgt_obj.name}': {len(ib)})")
                anchors = list(zip(ia, ib)) or None

            core = import_core()
            match_contours, compatible_triangulation = _pipeline_2d(core)
            names = (f"source curve '{src_obj.name}'", f"target curve '{tgt_obj.name}'")
            progress(0.05, "boundary correspondence")
            try:
                a3, b3 = match_contours(a2, b2, anchors=anchors, names=names)
                progress(0.15, "compatible triangulation")
                size2 = float(np.linalg.norm(np.ptp(a2, axis=0)))
                max_edge = self.max_edge * size2 if self.max_edge > 0 else None
                ct = compatible_triangulation(a3, b3, max_edge=max_edge, smooth=self.smooth, names=names)
            except ValueError as exc:
                raise MorphError(str(exc)) from exc
            sp = np.asarray(ct.source_points, dtype=np.float64)
            tp = np.asarray(ct.target_points, dtype=np.float64)
            tris = np.asarray(ct.triangles, dtype=np.int64)
            progress(0.3, "factorising")
            if self.method == 'LINEAR':
                morph2d = Linear2D(sp, tp)
            else:
                try:
                    morph2d = core.ARAPInterpolator(sp, tp, tris, symmetric=self.method == 'ARAP_SYMMETRIC')
                except ValueError as exc:
                    raise MorphError(f"Cannot morph the triangulation: {exc}") from exc
            morph = PlanarMorph(morph2d, origin, u, v, n, offset)
            t_pre = time.perf_counter() - t0

            to_world = matrix_np(src_obj.matrix_world)
            inv = np.linalg.inv(to_world)
            if self.space == 'WORLD':
                def to_local(c):
                    return c @ inv[:3, :3].T + inv[:3, 3]
            else:
                def to_local(c):
                    return c
            base = to_local(morph.lift(sp[None], [0.0])[0])
            name = f"{src_obj.name}_ARAP_{tgt_obj.name}"
            new_obj = new_mesh_object(name, base, tris, matrix=src_obj.matrix_world.copy())
            mesh = new_obj.data
            for mat in src_obj.data.materials:
                mesh.materials.append(mat)

            def bounds_uv(p):
                lo, hi = p.min(axis=0), p.max(axis=0)
                return (p - lo) / np.where(hi - lo > 0, hi - lo, 1.0)
            add_uv_map(mesh, "UVMap", bounds_uv(sp))
            add_uv_map(mesh, "UVMap Target", bounds_uv(tp))
            mesh.uv_layers.active_index = 0
            link_like(new_obj, src_obj, context)
            new_obj["arap_morph"] = {
                "source": src_obj.name, "target": tgt_obj.name, "method": self.method,
                "t_min": self.t_min, "t_max": self.t_max, "frame_start": fs, "frame_end": fe,
                "space": self.space, "boundary_vertices": int(len(a3)),
            }
            what = self._bake(context, new_obj, morph, to_local, fs, fe, progress)
        except MorphCancelled:
            if new_obj is not None:
                remove_object(new_obj)
            self.report({'WARNING'}, "Morph cancelled; nothing was changed")
            return {'CANCELLED'}
        except MorphError as exc:
            if new_obj is not None:
                remove_object(new_obj)
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        except Exception:
            if new_obj is not None:
                remove_object(new_obj)
            raise
        finally:
            progress.end()
        make_active(context, new_obj)
        self.report({'INFO'}, f"'{new_obj.name}': {len(sp)} vertices, {len(tris)} triangles; {what}; "
                              f"setup {t_pre:.2f} s, total {time.perf_counter() - t0:.2f} s")
        return {'FINISHED'}


classes = (ARAP_MORPH_OT_morph_curves,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
