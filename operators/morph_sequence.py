# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Sequence: one smooth as-rigid-as-possible path through several key meshes (or several
shape keys of one mesh), baked like a pair and played by one Morph control t.

Key times: key k of the keys at frames f_0 < ... < f_m sits at t_k = (f_k - f_0) / (f_m - f_0), so
t runs from 0 (the first key) to 1 (the last) and is keyed linearly at every key's frame, which
lands each key on its frame; retiming the whole run is editing that one F-curve (moving one of its
keyframes moves that key in time). The in-betweens always include every key, so the result is
exact at the keys.

Keys are given as a list of (name, frame) items (``keys``), ordered by frame; empty: the selected
meshes in name order (or the shape keys of the object, in their order) spread evenly over the
frame range, or the sidebar's list with ``from_list``.
"""
from __future__ import annotations

import time

import bpy
import numpy as np
from bpy.props import BoolProperty, BoolVectorProperty, CollectionProperty, EnumProperty, IntProperty, StringProperty

from . import bake, cache_ownership
from .common import (
    cache_directory,
    check_inbetweens,
    check_t_range,
    check_tet_detail,
    frame_range,
    get_prefs,
    import_core,
    link_like,
    make_active,
    remove_object,
    safe_name,
    scaled,
    volume_mode_available,
)
from .errors import MorphError
from .mesh_io import check_shape, matrix_np, new_mesh_object_from, read_mesh_object, triangle_faces
from .morph_shape_keys import (
    fitted_prefix,
    key_coords,
    masked_key_message,
    remove_shape_key_morph,
    write_inbetweens,
)
from .role_names import name_keys
from .runner import (
    AUTO_SAMPLES,
    MAX_AUTO_INBETWEENS,
    BakeResult,
    Job,
    MorphRunner,
    OutputPlan,
    Playback,
    compute_output,
    playback_message,
    unique_object_name,
)
from .sequence_build import SequenceWork, auto_mode, build_auto, clear_caches
from .sequence_keys import (
    check_key_counts,
    check_key_topology,
    default_keys,
    key_objects,
    key_times,
    moved,
    ordered_keys,
    plan_shown_keys,
    shape_key_blocks,
    shape_key_object,
    shown_topology_message,
    spread_frames,
)
from .settings import MeshSettings, MorphSettings, SequenceSettings
from .viewport_shapes import (
    cages_shown,
    modifier_label,
    shown_depsgraph,
)

KEY_SOURCE_ITEMS = (
    ('OBJECTS', "Objects", "Several mesh objects of one topology: the result is a new object"),
    ('SHAPE_KEYS', "Shape Keys", "Several shape keys of one mesh: in-between shape keys of that mesh"),
)
#: keys that get up/down buttons in the redo panel
MOVABLE_KEYS = 32
#: key_spline -> the core's interpolation name
SPLINES = {'CUBIC': "cubic", 'CATMULL_ROM': "catmull-rom", 'LINEAR': "linear"}


class ARAP_MORPH_PG_sequence_key(bpy.types.PropertyGroup):
    """One key of a sequence: a mesh object's (or a shape key's) name and its frame."""

    name: StringProperty(name="Key", description="Mesh object name (or shape key name)")
    frame: IntProperty(name="Frame", description="Frame where the result shows this key (all 0: spread "
                                                 "evenly over Frame Start to Frame End)", default=0)


def key_sequence_control(obj, name: str, times, frames, t_min: float, t_max: float):
    """The Morph control ``name`` keyed t_k at frame f_k for every key (linear, held outside); its
    slider covers the baked range t_min ... t_max."""
    bake.remove_fcurves(obj, bake.control_path(name))
    fcurve = bake.add_morph_control(obj, times[0], times[-1], frames[0], frames[-1], name=name)
    for t, f in zip(times[1:-1], frames[1:-1]):
        fcurve.keyframe_points.insert(float(f), float(t)).interpolation = 'LINEAR'
    fcurve.update()
    obj.id_properties_ui(name).update(
        description=f"ARAP sequence parameter: 0 = the first key, 1 = the last, keyed at each key's frame (the "
                    f"baked range is {t_min:g} to {t_max:g})", soft_min=min(0.0, t_min), soft_max=max(1.0, t_max))
    return fcurve


class ARAP_MORPH_OT_morph_sequence(MorphRunner, MorphSettings, MeshSettings, SequenceSettings,
                                   bpy.types.Operator):
    """One smooth as-rigid-as-possible path through several meshes of one topology (or several shape \
keys of one mesh), each key at its frame, all played by one Morph control t"""

    bl_idname = "arap_morph.morph_sequence"
    bl_label = "Morph Sequence (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    key_source: EnumProperty(name="Keys From", items=KEY_SOURCE_ITEMS, default='OBJECTS',
                             description="Mesh objects, or shape keys of one mesh")
    # the keys are not remembered between runs: the next run starts from the selection again
    object: StringProperty(name="Object", default="", options={'SKIP_SAVE'},
                           description="Shape Keys: the mesh object (empty = the active object)")
    keys: CollectionProperty(type=ARAP_MORPH_PG_sequence_key, name="Keys", options={'SKIP_SAVE'},
                             description="Keys in order with their frames (empty = the selected meshes by name, "
                                         "or all shape keys, spread evenly over Frame Start to Frame End)")
    from_list: BoolProperty(name="From Sidebar List", default=False, options={'SKIP_SAVE'},
                            description="Take the keys from the sidebar's Morph Sequence list")
    # the redo panel's up/down buttons: a pressed button is one True entry, applied once by the re-run
    move_up: BoolVectorProperty(name="Move Up", size=MOVABLE_KEYS, options={'SKIP_SAVE', 'HIDDEN'},
                                description="Move this key earlier (the frames stay in place)")
    move_down: BoolVectorProperty(name="Move Down", size=MOVABLE_KEYS, options={'SKIP_SAVE', 'HIDDEN'},
                                  description="Move this key later (the frames stay in place)")

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.prop(self, "key_source")
        if self.key_source == 'SHAPE_KEYS':
            layout.prop(self, "object")
        col = layout.column(align=True)
        for i, item in enumerate(self.keys):
            row = col.row(align=True)
            row.prop(item, "name", text="")
            row.prop(item, "frame", text="")
            if i < MOVABLE_KEYS:
                row.prop(self, "move_up", index=i, text="", icon='TRIA_UP', toggle=True)
                row.prop(self, "move_down", index=i, text="", icon='TRIA_DOWN', toggle=True)
        col = layout.column()
        for name in ("method", "key_spline", "mode", "tet_detail", "use_evaluated", "space", "output",
                     "inbetweens", "max_deviation", "t_min", "t_max"):
            if (name == "tet_detail" and self.mode != 'VOLUME') or (name == "max_deviation" and self.inbetweens):
                continue
            if self.key_source == 'SHAPE_KEYS' and name in ("use_evaluated", "space", "output"):
                continue
            col.prop(self, name)

    # -- prepare ---------------------------------------------------------------------------------
    def resolve_keys(self, context) -> list[tuple[str, int]]:
        """The keys in order with their frames; shown so in the redo panel."""
        if self.from_list:
            listed = context.scene.arap_morph_sequence
            self.key_source, self.object = listed.key_source, listed.object
            self.keys.clear()
            for src in listed.keys:
                item = self.keys.add()
                item.name, item.frame = src.name, src.frame
            self.from_list = False  # a redo uses the keys as the redo panel shows (and edits) them
        items = moved([(k.name, k.frame) for k in self.keys], list(self.move_up), list(self.move_down))
        self.move_up = self.move_down = (False,) * MOVABLE_KEYS
        if not items:
            items = [(name, 0) for name in default_keys(context, self.key_source, self.object)]
        if len(items) >= 2 and all(f == 0 for _, f in items):
            fs, fe = frame_range(self, context)
            items = list(zip([n for n, _ in items], spread_frames(len(items), fs, fe)))
        items = ordered_keys(items)
        self.keys.clear()
        for name, frame in items:
            item = self.keys.add()
            item.name, item.frame = name, frame
        return items

    def resolve_mode(self, context, work: SequenceWork) -> None:
        """work.mode ('VOLUME' or 'SURFACE'), and for Mode Auto work.auto_reason; the Default mode is
        the preference."""
        mode = self.mode
        if mode == 'DEFAULT':
            prefs = get_prefs(context)
            mode = prefs.default_mode if prefs is not None else 'AUTO'
        if mode == 'AUTO' and work.method != 'LINEAR':
            mode, work.auto_reason = auto_mode(work.keys, work.faces)
        elif mode == 'VOLUME' and work.method != 'LINEAR' and not volume_mode_available():
            work.messages.append(('WARNING', "pytetwild (fTetWild) is not available on this platform: "
                                             "using Surface mode"))
            mode = 'SURFACE'
        work.mode = 'SURFACE' if mode == 'AUTO' else mode

    def prepare(self, context) -> SequenceWork:
        items = self.resolve_keys(context)
        names, frames = [n for n, _ in items], [f for _, f in items]
        check_t_range(self.t_min, self.t_max)
        check_tet_detail(self.tet_detail)
        check_inbetweens(self.inbetweens)
        messages, method = [], self.method
        if method == 'ARAP_SYMMETRIC':
            messages.append(('INFO', "ARAP Symmetric is a pair method: the sequence uses As-Rigid-As-Possible"))
            method = 'ARAP'
        work = SequenceWork(source_name=names[0], target_name=names[-1], method=method, space='LOCAL',
                            plan=None, messages=messages, kind=self.key_source, names=names, frames=frames,
                            times=key_times(frames), spline=SPLINES[self.key_spline],
                            use_cache=self.use_precompute_cache)
        if self.key_source == 'SHAPE_KEYS':
            self.read_shape_keys(context, work)
        else:
            self.read_objects(context, work)
        self.resolve_mode(context, work)
        work.edge_length = self.tet_detail if (work.mode == 'VOLUME' and self.tet_detail > 0) else None
        import_core()  # fail early, in the main thread, when the numerics cannot load
        return work

    def read_shape_keys(self, context, work: SequenceWork) -> None:
        obj = shape_key_object(context, self.object)
        blocks = shape_key_blocks(obj, work.names)
        faces = triangle_faces(obj)
        work.keys = np.stack([key_coords(blocks[name]) for name in work.names])
        work.faces = faces
        for name, co in zip(work.names, work.keys):
            check_shape(f"Shape key '{name}' of '{obj.name}'", co, work.faces)
        work.object_name = obj.name
        first = blocks[work.names[0]]
        if first != blocks[0] and first.value != 1.0:
            work.messages.append(('WARNING', f"The in-betweens are relative to '{first.name}', which is at "
                                             f"{first.value:g}: set it to 1 to see the sequence start there"))
        work.messages += [('WARNING', masked_key_message(blocks[n])) for n in work.names if blocks[n].vertex_group]
        on = [n for n in work.names[1:] if blocks[n].value != 0.0 and blocks[n].relative_key == first]
        if on:
            work.messages.append(('WARNING', f"'{on[0]}' is at {blocks[on[0]].value:g} and adds to the morph; set "
                                             "it to 0 (the in-betweens replace it)"))
        work.plan = self.output_plan(context, work, obj.name, None, shape_keys=True)

    def read_objects(self, context, work: SequenceWork) -> None:
        objs = key_objects(work.names, self.space)
        if self.use_evaluated:
            shown = plan_shown_keys(objs, context.evaluated_depsgraph_get(), self.space)
            with cages_shown(shown, *objs):
                depsgraph = shown_depsgraph(context)
                meshes = [read_mesh_object(o, depsgraph, evaluated=True, space=self.space) for o in objs]
            if shown.on_cage:
                shown_depsgraph(context)  # the tails are back on
                labels = ", ".join(modifier_label(objs[0].modifiers[n]) for n in shown.keep_modifiers)
                work.messages.append(('INFO', f"The morph ran on the cages; the result keeps the first key's {labels}"))
            work.keep_modifiers, work.result_from_evaluated = shown.keep_modifiers, not shown.result_is_base_topology
        else:
            depsgraph = context.evaluated_depsgraph_get()
            meshes = [read_mesh_object(o, depsgraph, evaluated=False, space=self.space) for o in objs]
        counts = [(len(m.co), len(m.poly_sizes)) for m in meshes]
        check_key_counts(work.names, counts, shown_topology_message(objs, counts) if self.use_evaluated else None)
        for m in meshes:
            check_key_topology(meshes[0], m)
        work.keys = np.stack([m.co for m in meshes])
        work.faces = meshes[0].triangles
        work.base_co = meshes[0].local_co
        work.space = self.space
        to_local = np.linalg.inv(matrix_np(objs[0].matrix_world)) if self.space == 'WORLD' else None
        work.plan = self.output_plan(context, work, unique_object_name(f"{objs[0].name}_ARAP_Sequence"), to_local)

    def output_plan(self, context, work: SequenceWork, new_name: str, to_local, shape_keys=False) -> OutputPlan:
        output = 'SHAPE_KEYS' if shape_keys else self.output
        plan = OutputPlan(output, work.frames[0], work.frames[-1], self.t_min, self.t_max, new_name, to_local,
                          inbetweens=self.inbetweens, tolerance=self.max_deviation / 100.0)
        if output == 'POINT_CACHE':
            folder, next_to_blend = cache_directory(context)
            plan.cache_file, plan.cache_id = cache_ownership.owned_cache_path(folder, safe_name(new_name), "")
            plan.cache_note = "" if next_to_blend else \
                (" (the .blend is unsaved, so it is in the cache folder for now;"
                 " saving the .blend moves it next to the .blend)")
        return plan

    # -- compute ---------------------------------------------------------------------------------
    @staticmethod
    def compute(job: Job, progress, is_cancelled) -> BakeResult:
        from ..core.engine.sequence_playback import inbetweens_through_keys, sequence_knots
        work: SequenceWork = job.work
        plan = work.plan
        t0 = time.perf_counter()
        progress(0.02, "precomputing the sequence (tetrahedralisation, key fits, factorisation)")
        (path, info), messages = build_auto(work, scaled(progress, 0.02, 0.4))
        info.seconds = time.perf_counter() - t0
        messages += [('WARNING', name_keys(str(w), work.names))
                     for w in (path.report.warnings[:3] if path.report is not None else [])]
        n = work.keys.shape[1]
        diagonal = float(np.linalg.norm(np.ptp(work.keys[0], axis=0)))
        if plan.output == 'SHAPE_KEYS':
            try:
                ib = inbetweens_through_keys(path, sequence_knots(work.times, plan.t_min, plan.t_max),
                                             diagonal=diagonal, tolerance=plan.tolerance, count=plan.inbetweens,
                                             samples=AUTO_SAMPLES, max_keys=MAX_AUTO_INBETWEENS,
                                             progress=scaled(progress, 0.42, 0.58))
            except ValueError as exc:
                raise MorphError(f"The morph produced unusable coordinates ({exc}; degenerate input?)") from exc
            shapes = np.asarray(ib.shapes, dtype=np.float64)
            if plan.to_local is not None:
                shapes = shapes @ plan.to_local[:3, :3].T + plan.to_local[:3, 3]
            playback = Playback(ib.ts, shapes, ib.deviation, ib.measured)
        else:
            playback = compute_output(job, path, n, diagonal, scaled(progress, 0.42, 0.58), is_cancelled)
        messages.append(playback_message(plan, playback))
        return BakeResult(n_vertices=n, ts=playback.ts, coords=playback.coords, deviation=playback.deviation,
                          measured=playback.measured, precompute=info, messages=messages)

    # -- finish ----------------------------------------------------------------------------------
    def result_name(self) -> str:
        return self._result_name

    def finish(self, context, job: Job) -> str:
        work: SequenceWork = job.work
        keys = ", ".join(f"'{n}' @ {f}" for n, f in zip(work.names, work.frames))
        what = self.finish_shape_keys(job) if work.kind == 'SHAPE_KEYS' else self.finish_object(context, job)
        return f"{what}; keys {keys}; {work.mode.lower()} mode"

    def finish_object(self, context, job: Job) -> str:
        work: SequenceWork = job.work
        plan, result = work.plan, job.result
        first = bpy.data.objects.get(work.names[0])
        if first is None:
            raise MorphError(f"The first key '{work.names[0]}' was removed during the morph")
        new_obj = new_mesh_object_from(first, name=plan.new_name, base_co=work.base_co,
                                       keep_modifiers=work.keep_modifiers, from_evaluated=work.result_from_evaluated,
                                       depsgraph=context.evaluated_depsgraph_get())
        self._result_name = new_obj.name
        self.on_rollback(lambda: remove_object(new_obj))
        if len(new_obj.data.vertices) != result.n_vertices:
            raise MorphError(f"The first key '{first.name}' changed during the morph (vertex count differs)")
        link_like(new_obj, first, context)
        new_obj["arap_morph"] = {
            "keys": list(work.names), "frames": list(work.frames), "method": work.method, "mode": work.mode,
            "between_keys": work.spline, "t_min": plan.t_min, "t_max": plan.t_max, "space": work.space,
            "inbetweens": len(result.ts), "max_deviation": result.deviation,
        }
        key_sequence_control(new_obj, bake.T_PROPERTY, work.times, work.frames, plan.t_min, plan.t_max)
        if plan.output == 'SHAPE_KEYS':
            bake.bake_shape_keys(new_obj, result.coords, result.ts)
            what = f"{len(result.ts)} shape keys driven by t"
        else:
            bake.add_mesh_cache_modifier(new_obj, plan.cache_file, len(result.ts), plan.t_min, plan.t_max)
            cache_ownership.claim(new_obj, plan.cache_file, plan.cache_id)
            what = f"point cache of {len(result.ts)} frames written to {plan.cache_file}{plan.cache_note}, played by t"
        make_active(context, new_obj)
        return f"{what}; t keyed at each key's frame ({plan.frame_start}–{plan.frame_end})"

    def finish_shape_keys(self, job: Job) -> str:
        work: SequenceWork = job.work
        plan, result = work.plan, job.result
        obj = bpy.data.objects.get(work.object_name)
        if obj is None or obj.data.shape_keys is None:
            raise MorphError(f"The object '{work.object_name}' or its shape keys were removed during the morph")
        self._result_name = obj.name
        if len(obj.data.vertices) != result.n_vertices:
            raise MorphError(f"The mesh '{obj.name}' changed during the morph (vertex count differs)")
        blocks = obj.data.shape_keys.key_blocks
        first = blocks.get(work.names[0])
        if first is None:
            raise MorphError(f"The shape key '{work.names[0]}' was removed during the morph")
        prefix = sequence_prefix(work.names)
        remove_shape_key_morph(obj, prefix)  # a re-run replaces the previous in-betweens
        created = write_inbetweens(self, obj, first, prefix, result.coords, result.ts, plan)
        key_sequence_control(obj, prefix, work.times, work.frames, plan.t_min, plan.t_max)
        return (f"{len(created)} in-between shape keys '{prefix} …' relative to '{first.name}', driven by "
                f"['{prefix}'] keyed at each key's frame")


def sequence_prefix(names: list[str]) -> str:
    """The name prefix of a shape-key sequence's in-betweens, also its control's name."""
    return fitted_prefix(f"ARAP {names[0]}>{names[-1]} ({len(names)} keys)")


classes = (ARAP_MORPH_PG_sequence_key, ARAP_MORPH_OT_morph_sequence)

register, _unregister_classes = bpy.utils.register_classes_factory(classes)


def unregister():
    _unregister_classes()
    clear_caches()
