# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Meshes: ARAP interpolation between two meshes of identical topology (paper §3.2)."""
from __future__ import annotations

import os
import time
from collections import OrderedDict

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import bake
from .common import (
    METHOD_ITEMS,
    MODE_ITEMS,
    OUTPUT_ITEMS,
    SPACE_ITEMS,
    MorphCancelled,
    MorphError,
    Progress,
    cache_directory,
    cache_times,
    check_scale,
    frame_range,
    get_prefs,
    import_core,
    key_times,
    link_like,
    make_active,
    pair_key,
    precompute_directory,
    remove_object,
    resolve_pair,
    safe_name,
    volume_mode_available,
)
from .mesh_io import check_same_topology, matrix_np, new_mesh_object_from, read_mesh_object

#: In-memory cache of precomputed morphs (key -> morph); the .npz files survive restarts.
_MEMORY_CACHE: "OrderedDict[str, object]" = OrderedDict()
_MEMORY_CACHE_SIZE = 4
FRAME_BLOCK = 32


class LinearMorph:
    """Plain linear vertex blending (for comparison)."""

    def __init__(self, source, target):
        self.source, self.target = source, target
        self.report = None

    def __call__(self, t):
        return (1.0 - t) * self.source + t * self.target

    def frames(self, ts):
        ts = np.asarray(ts, dtype=np.float64).reshape(-1, 1, 1)
        return (1.0 - ts) * self.source[None] + ts * self.target[None]


def _memory_get(key):
    morph = _MEMORY_CACHE.get(key)
    if morph is not None:
        _MEMORY_CACHE.move_to_end(key)
    return morph


def _memory_put(key, morph):
    _MEMORY_CACHE[key] = morph
    _MEMORY_CACHE.move_to_end(key)
    while len(_MEMORY_CACHE) > _MEMORY_CACHE_SIZE:
        _MEMORY_CACHE.popitem(last=False)


def clear_caches():
    _MEMORY_CACHE.clear()


def precompute_cache_path(context, src_name, tgt_name, key) -> str:
    return os.path.join(precompute_directory(context),
                        f"{safe_name(src_name)}__{safe_name(tgt_name)}__{key}.npz")


def build_mesh_morph(context, src, tgt, faces, *, method, mode, edge_length, names, progress=None,
                     use_cache=True):
    """The morph object (``.frames(ts)``) for two same-topology meshes; cached per object pair.

    Returns (morph, info) where info tells whether it came from the cache and where it is stored.
    """
    info = {"cached": False, "cache_file": None, "mode": mode}
    if method == 'LINEAR':
        return LinearMorph(src, tgt), info
    core = import_core()
    volume_cls = getattr(core, "VolumeMorph", None)
    if volume_cls is None:
        raise MorphError("The 3D pipeline (core.VolumeMorph) is not available in this build")
    symmetric = method == 'ARAP_SYMMETRIC'
    key = pair_key(names, src, tgt, faces, mode, symmetric, edge_length, getattr(core, "__version__", ""))
    info["key"] = key
    path = precompute_cache_path(context, names[0], names[1], key)
    info["cache_file"] = path
    if use_cache:
        morph = _memory_get(key)
        if morph is not None:
            info["cached"] = True
            return morph, info
        if os.path.isfile(path):
            try:
                morph = volume_cls.load(path)
            except Exception as exc:  # stale or foreign file: recompute
                print(f"ARAP Morph: ignoring unreadable cache {path}: {exc}")
            else:
                info["cached"] = True
                _memory_put(key, morph)
                return morph, info
    kwargs = dict(mode=mode.lower(), symmetric=symmetric, progress=progress)
    if edge_length:
        kwargs["edge_length"] = edge_length
    try:
        morph = volume_cls(src, tgt, faces, **kwargs)
    except ValueError as exc:
        raise MorphError(f"Cannot morph these meshes: {exc}") from exc
    if use_cache:
        try:
            morph.save(path)
        except Exception as exc:  # a read-only cache folder must not break the bake
            print(f"ARAP Morph: could not save the precompute cache {path}: {exc}")
            info["cache_file"] = None
        _memory_put(key, morph)
    return morph, info


def evaluate_blocks(morph, ts, progress=None, start=0.0, span=1.0):
    """Yield (b, n, 3) blocks of morph frames for the t values ``ts``."""
    k = len(ts)
    for i in range(0, k, FRAME_BLOCK):
        block = np.asarray(morph.frames(ts[i:i + FRAME_BLOCK]), dtype=np.float64)
        if not np.all(np.isfinite(block)):
            raise MorphError("The morph produced non-finite coordinates (degenerate input?)")
        if progress is not None:
            progress(start + span * min(i + FRAME_BLOCK, k) / k, f"frames {min(i + FRAME_BLOCK, k)}/{k}")
        yield block


def morph_properties_draw(op, layout, *, mesh=True):
    layout.use_property_split = True
    layout.use_property_decorate = False
    col = layout.column()
    col.prop(op, "source")
    col.prop(op, "target")
    col = layout.column()
    col.prop(op, "method")
    if mesh:
        col.prop(op, "mode")
        if op.mode == 'VOLUME':
            col.prop(op, "tet_detail")
        col.prop(op, "use_evaluated")
    col.prop(op, "space")
    col = layout.column(align=True)
    col.prop(op, "output")
    col.prop(op, "frame_start")
    col.prop(op, "frame_end")
    if op.output == 'SHAPE_KEYS':
        col.prop(op, "inbetweens")
    col = layout.column(align=True)
    col.prop(op, "t_min")
    col.prop(op, "t_max")


class MorphOperatorBase:
    """Properties and baking shared by Morph Meshes and Morph Curves (stable names for scripts)."""

    source: StringProperty(
        name="Source",
        description="Source object name (empty = the active object)",
        default="",
    )
    target: StringProperty(
        name="Target",
        description="Target object name (empty = the other selected object)",
        default="",
    )
    output: EnumProperty(
        name="Output",
        description="How the animation is stored on the new object",
        items=OUTPUT_ITEMS,
        default='SHAPE_KEYS',
    )
    frame_start: IntProperty(
        name="Frame Start",
        description="Frame where the new object shows the source (t = T Min); default: scene start",
        default=1,
    )
    frame_end: IntProperty(
        name="Frame End",
        description="Frame where the new object shows the target (t = T Max); default: scene end",
        default=250,
    )
    method: EnumProperty(
        name="Method",
        description="Interpolation method",
        items=METHOD_ITEMS,
        default='ARAP',
    )
    inbetweens: IntProperty(
        name="In-betweens",
        description=("Number of in-between shape keys spread evenly over the frame range, "
                     "endpoints included (0 = one exact key per frame)"),
        default=0,
        min=0,
        soft_max=500,
    )
    t_min: FloatProperty(
        name="T Min",
        description="Morph parameter at Frame Start (0 = source; negative extrapolates, e.g. -0.5)",
        default=0.0,
        soft_min=-1.0,
        soft_max=2.0,
    )
    t_max: FloatProperty(
        name="T Max",
        description="Morph parameter at Frame End (1 = target; above 1 extrapolates, e.g. 1.5)",
        default=1.0,
        soft_min=-1.0,
        soft_max=2.0,
    )
    space: EnumProperty(
        name="Space",
        description="Coordinate space in which the two shapes are compared",
        items=SPACE_ITEMS,
        default='WORLD',
    )
    cache_path: StringProperty(
        name="Cache File",
        description="Point cache file to write (empty = next to the .blend, or the cache folder)",
        default="",
        subtype='FILE_PATH',
        options={'SKIP_SAVE'},
    )
    use_precompute_cache: BoolProperty(
        name="Reuse Precompute",
        description="Reuse the cached tetrahedralisation/factorisation of this object pair",
        default=True,
        options={'SKIP_SAVE'},
    )

    # -- shared helpers --------------------------------------------------------------------
    def _bake(self, context, new_obj, morph, to_local, fs, fe, progress):
        """Evaluate the morph and store it on ``new_obj``; returns a report string."""
        if self.output == 'SHAPE_KEYS':
            ts, frames = key_times(self, fs, fe)
            coords = np.concatenate(list(evaluate_blocks(morph, ts, progress, 0.3, 0.4)))
            coords = to_local(coords)
            bake.bake_shape_keys(new_obj, coords, ts, frames, progress=progress.scaled(0.7, 0.3))
            return f"{len(ts)} shape keys over frames {fs}–{fe}"
        ts, frames = cache_times(self, fs, fe)
        if self.cache_path:
            path = bpy.path.abspath(self.cache_path)
            where = ""
        else:
            folder, next_to_blend = cache_directory(context)
            path = os.path.join(folder, f"{safe_name(new_obj.name)}.pc2")
            where = "" if next_to_blend else " (the .blend is unsaved, so the cache went to the cache folder)"
        import_core()
        from ..core import cache_formats
        n = len(new_obj.data.vertices)
        bake.write_point_cache(path, (to_local(b) for b in evaluate_blocks(morph, ts, progress, 0.3, 0.7)),
                               n, fs, cache_formats=cache_formats)
        bake.add_mesh_cache_modifier(new_obj, path, fs)
        return f"point cache of {len(ts)} frames written to {path}{where}"


class ARAP_MORPH_OT_morph_meshes(MorphOperatorBase, bpy.types.Operator):
    """Morph the active mesh into the other selected mesh (same topology) as rigidly as possible, \
baking the animation on a new object"""

    bl_idname = "arap_morph.morph_meshes"
    bl_label = "Morph Meshes (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    mode: EnumProperty(
        name="Mode",
        description="Volume: morph the tetrahedralised interior; Surface: fast, no tetrahedralisation "
                    "(default: the add-on preference)",
        items=MODE_ITEMS,
        default='VOLUME',
    )
    use_evaluated: BoolProperty(
        name="Evaluated Mesh",
        description="Use the meshes with modifiers applied (off: the base meshes, modifiers kept on "
                    "the result)",
        default=False,
    )
    tet_detail: FloatProperty(
        name="Tet Edge Length",
        description="Target tetrahedron edge length relative to the bounding-box diagonal (smaller "
                    "= more detail, slower; 0 = automatic)",
        default=0.0,
        min=0.0,
        soft_max=0.2,
        precision=3,
    )

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        morph_properties_draw(self, self.layout, mesh=True)

    def invoke(self, context, event):
        return self.execute(context)

    def execute(self, context):
        new_obj = None
        progress = Progress(context, "Morph Meshes")
        t0 = time.perf_counter()
        try:
            if not self.properties.is_property_set("mode"):
                prefs = get_prefs(context)
                if prefs is not None:
                    self.mode = prefs.default_mode
            src_obj, tgt_obj = resolve_pair(context, self.source, self.target, ('MESH',), "mesh")
            if self.space == 'WORLD':
                check_scale(src_obj, "source")
                check_scale(tgt_obj, "target")
            fs, fe = frame_range(self, context)
            mode = self.mode
            if self.method != 'LINEAR' and mode == 'VOLUME' and not volume_mode_available():
                self.report({'WARNING'}, "pytetwild (fTetWild) is not available on this platform: "
                                         "using Surface mode")
                mode = 'SURFACE'
            depsgraph = context.evaluated_depsgraph_get()
            progress(0.02, "reading meshes")
            a = read_mesh_object(src_obj, depsgraph, evaluated=self.use_evaluated, space=self.space)
            b = read_mesh_object(tgt_obj, depsgraph, evaluated=self.use_evaluated, space=self.space)
            check_same_topology(a, b)
            # VolumeMorph takes the edge length relative to the bounding-box diagonal, like the UI
            edge_length = self.tet_detail if (mode == 'VOLUME' and self.tet_detail > 0) else None
            progress(0.05, "precomputing (tetrahedralisation, factorisation)")
            morph, info = build_mesh_morph(
                context, a.co, b.co, a.triangles, method=self.method, mode=mode, edge_length=edge_length,
                names=(src_obj.name, tgt_obj.name), use_cache=self.use_precompute_cache,
                progress=progress.scaled(0.05, 0.25))
            t_pre = time.perf_counter() - t0
            report = getattr(morph, "report", None)
            for w in list(getattr(report, "warnings", None) or [])[:3]:
                self.report({'WARNING'}, f"{w}")
            if getattr(report, "inverted_target_tets", 0):
                hint = "; try a larger Tet Edge Length" if mode == 'VOLUME' else ""
                self.report({'WARNING'}, f"{report.inverted_target_tets} target tetrahedra are "
                                         f"inverted{hint}")

            new_obj = new_mesh_object_from(context, src_obj, evaluated=self.use_evaluated,
                                           depsgraph=depsgraph, name=f"{src_obj.name}_ARAP_{tgt_obj.name}")
            if len(new_obj.data.vertices) != len(a.co):
                raise MorphError("Internal error: the copied mesh has a different vertex count")
            link_like(new_obj, src_obj, context)
            if self.space == 'WORLD':
                inv = np.linalg.inv(matrix_np(src_obj.matrix_world))

                def to_local(c):
                    return c @ inv[:3, :3].T + inv[:3, 3]
            else:
                def to_local(c):
                    return c
            new_obj["arap_morph"] = {
                "source": src_obj.name, "target": tgt_obj.name, "method": self.method, "mode": mode,
                "t_min": self.t_min, "t_max": self.t_max, "frame_start": fs, "frame_end": fe,
                "space": self.space, "evaluated": self.use_evaluated,
                "cached": bool(info.get("cached")), "cache_file": info.get("cache_file") or "",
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
        total = time.perf_counter() - t0
        cached = " (precompute reused from cache)" if info.get("cached") else ""
        self.report({'INFO'}, f"'{new_obj.name}': {what}; {mode.lower()} mode, precompute "
                              f"{t_pre:.2f} s{cached}, total {total:.2f} s")
        return {'FINISHED'}


classes = (ARAP_MORPH_OT_morph_meshes,)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
