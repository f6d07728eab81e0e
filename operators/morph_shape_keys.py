# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Shape Keys: the ARAP path between two shape keys of one mesh, written as in-between shape
keys of that mesh (relative to the source key) and driven by one Morph control, so that the key's
transition becomes as rigid as possible instead of linear.

The in-betweens of one morph share a name prefix ("ARAP Basis>Smile 001 t=0.250") and are listed in
the object's ``arap_morph_shape_keys`` record, so a re-run replaces them and
``arap_morph.remove_shape_key_morph`` removes them (with their drivers and the control).
"""
from __future__ import annotations

import hashlib
import time
from dataclasses import dataclass

import bpy
import numpy as np
from bpy.props import StringProperty

from . import bake
from .common import (
    check_inbetweens,
    check_t_range,
    check_tet_detail,
    frame_range,
    get_prefs,
    scaled,
    volume_mode_available,
)
from .errors import MorphError
from .mesh_io import check_shape, set_coords, triangle_faces
from .mode_report import report_warnings
from .morph_meshes import build_mesh_morph, precompute_cache_path
from .runner import (
    BakeResult,
    Job,
    MorphRunner,
    OutputPlan,
    Work,
    compute_output,
    playback_message,
)
from .selection import type_phrase
from .settings import PathSettings, VolumeSettings

#: Object custom property: {prefix: {"control": name, "source": key, "keys": [names], "ts": [t of each key]}}
RECORD = "arap_morph_shape_keys"


#: Blender cuts shape-key and custom-property names at 63 bytes; an in-between's name is its
#: morph's prefix plus up to 16 bytes (" 0001 t=-10.000").
NAME_BYTES, INBETWEEN_SUFFIX_BYTES = 63, 16


def fitted_prefix(text: str) -> str:
    """``text``, or when the in-between names made from it would be cut, ``text`` shortened and
    tagged with a short hash of the whole (so two long names that differ at the end stay apart)."""
    budget = NAME_BYTES - INBETWEEN_SUFFIX_BYTES
    if len(text.encode()) <= budget:
        return text
    tag = "~" + hashlib.sha1(text.encode()).hexdigest()[:6]
    cut = text
    while len((cut + tag).encode()) > budget:
        cut = cut[:-1]
    return cut + tag


def morph_prefix(source_key: str, target_key: str) -> str:
    """The shared name prefix of one shape-key morph's in-betweens; also the name of its control."""
    return fitted_prefix(f"ARAP {source_key}>{target_key}")


@dataclass
class ShapeKeyWork(Work):
    """Two shape keys of one mesh read into numpy (local coordinates), and how to morph them."""

    source_key: str = ""
    target_key: str = ""
    mode: str = 'SURFACE'
    use_cache: bool = True
    source_co: np.ndarray | None = None
    target_co: np.ndarray | None = None
    faces: np.ndarray | None = None
    edge_length: float | None = None
    cache_path: str = ""


def key_coords(kb) -> np.ndarray:
    co = np.empty(3 * len(kb.data), dtype=np.float32)
    kb.data.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def check_relative_keys(obj) -> None:
    """MorphError for absolute shape keys: they play by their positions on the evaluation time, so
    a new key would change what the mesh shows (the in-betweens are relative keys)."""
    if not obj.data.shape_keys.use_relative:
        raise MorphError(f"Mesh '{obj.name}' has absolute shape keys (Relative is off in its Shape Keys panel); "
                         "turn Relative on: the ARAP in-betweens are relative shape keys")


def masked_key_message(kb) -> str:
    """A key masked by a vertex group shows only in that group; the morph reads the whole key."""
    return (f"Shape key '{kb.name}' is masked by vertex group '{kb.vertex_group}': the morph goes to the whole "
            "key; clear its Vertex Group to see the same")


def find_keys(context, object_name: str, source_key: str, target_key: str):
    """(object, source key block, target key block), or MorphError saying what is missing.
    Defaults: the active object, its active shape key as the target, that key's reference key
    (usually Basis) as the source."""
    obj = bpy.data.objects.get(object_name) if object_name else context.active_object
    if obj is None:
        raise MorphError(f"No object named '{object_name}'" if object_name else
                         "Select a mesh object with shape keys, or give its name")
    if obj.type != 'MESH':
        raise MorphError(f"'{obj.name}' is {type_phrase(obj)}; Morph Shape Keys needs a mesh")
    keys = obj.data.shape_keys
    if keys is None or len(keys.key_blocks) < 2:
        raise MorphError(f"Mesh '{obj.name}' needs at least two shape keys (Object Data ▸ Shape Keys ▸ +)")
    check_relative_keys(obj)
    blocks = keys.key_blocks

    def block(name, role):
        kb = blocks.get(name)
        if kb is None:
            raise MorphError(f"Mesh '{obj.name}' has no shape key named '{name}' (the {role} key); it has "
                             + ", ".join(f"'{k.name}'" for k in blocks))
        return kb
    tgt = block(target_key, "target") if target_key else obj.active_shape_key
    if not target_key and tgt == blocks[0]:
        raise MorphError(f"The active shape key of '{obj.name}' is its reference key '{tgt.name}'; make the "
                         "key to morph into active, or give the target key's name")
    src = block(source_key, "source") if source_key else tgt.relative_key
    if src == tgt:
        raise MorphError(f"Source and target are the same shape key '{src.name}'; pick two different keys")
    return obj, src, tgt


class ARAP_MORPH_OT_morph_shape_keys(MorphRunner, PathSettings, VolumeSettings, bpy.types.Operator):
    """Make the transition between two shape keys as rigid as possible: ARAP in-between shape keys \
(relative to the source key), all driven by one Morph control t"""

    bl_idname = "arap_morph.morph_shape_keys"
    bl_label = "Morph Shape Keys (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    object: StringProperty(name="Object", description="Mesh object name (empty = the active object)", default="")
    source_key: StringProperty(
        name="Source Key", default="",
        description="Shape key at t = 0 (empty = the target key's reference key, usually Basis)")
    target_key: StringProperty(
        name="Target Key", default="", description="Shape key at t = 1 (empty = the active shape key)")

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        for name in ("object", "source_key", "target_key", "method", "mode", "frame_start", "frame_end",
                     "inbetweens", "max_deviation", "t_min", "t_max"):
            if name == "max_deviation" and self.inbetweens != 0:
                continue
            layout.prop(self, name)

    def prepare(self, context) -> ShapeKeyWork:
        obj, src, tgt = find_keys(context, self.object, self.source_key, self.target_key)
        if self.mode == 'DEFAULT':
            prefs = get_prefs(context)
            self.mode = prefs.default_mode if prefs is not None else 'VOLUME'
        mode = self.mode
        fs, fe = frame_range(self, context)
        check_t_range(self.t_min, self.t_max)
        check_tet_detail(self.tet_detail)
        check_inbetweens(self.inbetweens)
        messages = []
        if self.method != 'LINEAR' and mode == 'VOLUME' and not volume_mode_available():
            messages.append(('WARNING', "pytetwild (fTetWild) is not available on this platform: using Surface mode"))
            mode = 'SURFACE'
        faces = triangle_faces(obj)
        a, b = key_coords(src), key_coords(tgt)
        for kb, co in ((src, a), (tgt, b)):
            check_shape(f"Shape key '{kb.name}' of '{obj.name}'", co, faces)
        messages += [('WARNING', masked_key_message(kb)) for kb in (src, tgt) if kb.vertex_group]
        if src != obj.data.shape_keys.reference_key and src.value != 1.0:
            messages.append(('WARNING', f"The in-betweens are relative to '{src.name}', which is at {src.value:g}: "
                                        "set it to 1 to see the morph start there"))
        if tgt.value != 0.0 and tgt.relative_key == src:
            messages.append(('WARNING', f"'{tgt.name}' is at {tgt.value:g} and adds to the morph; set it to 0 "
                                        "(the in-betweens replace it)"))
        plan = OutputPlan('SHAPE_KEYS', fs, fe, self.t_min, self.t_max, obj.name, inbetweens=self.inbetweens,
                          tolerance=self.max_deviation / 100.0)
        label = f"{obj.name}:{src.name}"
        return ShapeKeyWork(
            source_name=obj.name, target_name=obj.name, method=self.method, space='LOCAL', plan=plan,
            messages=messages, source_key=src.name, target_key=tgt.name, mode=mode,
            use_cache=self.use_precompute_cache, source_co=a, target_co=b, faces=faces,
            edge_length=self.tet_detail if (mode in {'AUTO', 'VOLUME'} and self.tet_detail > 0) else None,
            cache_path=precompute_cache_path(context, label, f"{obj.name}:{tgt.name}", "{key}"))

    @staticmethod
    def compute(job: Job, progress, is_cancelled) -> BakeResult:
        work: ShapeKeyWork = job.work
        t0 = time.perf_counter()
        progress(0.02, "precomputing (tetrahedralisation, factorisation)")
        names = (f"{work.source_name}:{work.source_key}", f"{work.source_name}:{work.target_key}")
        labels = tuple(f"key '{key}' of '{work.source_name}'" for key in (work.source_key, work.target_key))
        morph, info = build_mesh_morph(work.source_co, work.target_co, work.faces, method=work.method,
                                       mode=work.mode, edge_length=work.edge_length, names=names,
                                       cache_path=work.cache_path, use_cache=work.use_cache,
                                       progress=scaled(progress, 0.02, 0.4), labels=labels)
        info.seconds = time.perf_counter() - t0
        messages = report_warnings(morph.report, *labels, work.mode)
        diagonal = float(np.linalg.norm(np.ptp(work.source_co, axis=0)))
        playback = compute_output(job, morph, len(work.source_co), diagonal, scaled(progress, 0.42, 0.58),
                                  is_cancelled)
        messages.append(playback_message(work.plan, playback))
        return BakeResult(n_vertices=len(work.source_co), ts=playback.ts, coords=playback.coords,
                          deviation=playback.deviation, measured=playback.measured, precompute=info,
                          messages=messages)

    def result_name(self) -> str:
        return self._object_name

    def finish(self, context, job: Job) -> str:
        work: ShapeKeyWork = job.work
        result = job.result
        obj, src, tgt = find_keys(context, work.source_name, work.source_key, work.target_key)
        self._object_name = obj.name
        if len(obj.data.vertices) != result.n_vertices:
            raise MorphError(f"The mesh '{obj.name}' changed during the morph (vertex count differs)")
        prefix = morph_prefix(src.name, tgt.name)
        remove_shape_key_morph(obj, prefix)  # a re-run replaces the previous in-betweens
        plan = work.plan
        created = write_inbetweens(self, obj, src, prefix, result.coords, result.ts, plan)
        return (f"{len(created)} in-between shape keys '{prefix} …' relative to '{src.name}', driven by "
                f"['{prefix}'] (t = {plan.t_min:g} to {plan.t_max:g} keyed over frames "
                f"{plan.frame_start}–{plan.frame_end})")


def write_inbetweens(op, obj, src, prefix: str, coords: np.ndarray, ts: np.ndarray, plan: OutputPlan) -> list:
    """The in-betweens of one morph as shape keys relative to ``src``, each driven by the control
    property ``prefix`` of ``obj`` (keyed over the plan's frames). The in-between at t = 0 is the
    source key itself and is not written."""
    names: list[str] = []
    key_ts: list[float] = []

    def remember():  # the record says what to remove (on rollback, re-run or by the user)
        obj[RECORD] = {**(obj[RECORD].to_dict() if RECORD in obj else {}),
                       prefix: {"control": prefix, "source": src.name, "keys": list(names), "ts": list(key_ts)}}
    remember()
    op.on_rollback(lambda: remove_shape_key_morph(obj, prefix))
    bake.add_morph_control(obj, plan.t_min, plan.t_max, plan.frame_start, plan.frame_end, name=prefix)
    path = bake.control_path(prefix)
    width = max(3, len(str(len(ts))))
    created = []
    for i, t in enumerate(ts):
        if t == 0.0:
            continue  # the morph starts exactly at the source shape: the source key itself
        kb = obj.shape_key_add(name=f"{prefix} {i:0{width}d} t={t:.3f}", from_mix=False)
        kb.relative_key = src
        set_coords(kb.data, coords[i])
        kb.slider_min, kb.slider_max, kb.value = 0.0, 1.0, 0.0
        names.append(kb.name)
        key_ts.append(float(t))
        remember()
        bake.drive(kb, "value", obj, bake.hat_expression(ts, i), t_path=path)
        created.append(kb)
    return created


def remove_shape_key_morph(obj, prefix: str) -> int:
    """Remove one shape-key morph of ``obj``: its in-betweens, their drivers, its control property and
    the control's F-curve. Returns the number of shape keys removed (0 when there is no such morph)."""
    record = obj.get(RECORD)
    if record is None or prefix not in record:
        return 0
    entry = record[prefix].to_dict()
    keys = obj.data.shape_keys
    removed = 0
    for name in entry["keys"]:
        kb = keys.key_blocks.get(name) if keys is not None else None
        if kb is None:
            continue
        keys.driver_remove(f'key_blocks["{bpy.utils.escape_identifier(name)}"].value')
        obj.shape_key_remove(kb)
        removed += 1
    control = entry["control"]
    bake.remove_fcurves(obj, bake.control_path(control))
    if control in obj:
        del obj[control]
    rest = {k: v for k, v in record.to_dict().items() if k != prefix}
    if rest:
        obj[RECORD] = rest
    else:
        del obj[RECORD]
    return removed


class ARAP_MORPH_OT_remove_shape_key_morph(bpy.types.Operator):
    """Remove the ARAP in-between shape keys of one Morph Shape Keys run, their drivers and control"""

    bl_idname = "arap_morph.remove_shape_key_morph"
    bl_label = "Remove Shape Key Morph (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    object: StringProperty(name="Object", description="Mesh object name (empty = the active object)", default="")
    morph: StringProperty(name="Morph", description="The morph's name, e.g. 'ARAP Basis>Smile' (empty = all)",
                          default="")

    def execute(self, context):
        obj = bpy.data.objects.get(self.object) if self.object else context.active_object
        if obj is None:
            self.report({'ERROR'}, f"No object named '{self.object}'" if self.object else
                        "No active object; select the object whose shape-key morph to remove, or give its name")
            return {'CANCELLED'}
        if RECORD not in obj:
            self.report({'ERROR'}, f"'{obj.name}' has no ARAP shape-key morph")
            return {'CANCELLED'}
        names = [self.morph] if self.morph else list(obj[RECORD].keys())
        if self.morph and self.morph not in obj[RECORD]:
            self.report({'ERROR'}, f"'{obj.name}' has no shape-key morph '{self.morph}'; it has "
                                   + ", ".join(f"'{n}'" for n in obj[RECORD].keys()))
            return {'CANCELLED'}
        removed = sum(remove_shape_key_morph(obj, name) for name in names)
        self.report({'INFO'}, f"Removed {removed} in-between shape keys of {len(names)} morph(s) from '{obj.name}'")
        return {'FINISHED'}


classes = (ARAP_MORPH_OT_morph_shape_keys, ARAP_MORPH_OT_remove_shape_key_morph)

register, unregister = bpy.utils.register_classes_factory(classes)
