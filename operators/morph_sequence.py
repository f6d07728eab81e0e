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
from dataclasses import dataclass, field

import bpy
import numpy as np
from bpy.props import BoolProperty, BoolVectorProperty, CollectionProperty, EnumProperty, IntProperty, StringProperty

from . import bake
from .common import (
    cache_directory,
    check_inbetweens,
    check_t_range,
    frame_range,
    get_prefs,
    import_core,
    link_like,
    make_active,
    pair_key,
    remove_object,
    safe_name,
    scaled,
    volume_mode_available,
)
from .errors import MorphError
from .mesh_io import MeshData, matrix_np, new_mesh_object_from, read_mesh_object
from .morph_shape_keys import RECORD, key_coords, remove_shape_key_morph, write_inbetweens
from .runner import (
    AUTO_SAMPLES,
    MAX_AUTO_INBETWEENS,
    BakeResult,
    Job,
    MorphRunner,
    OutputPlan,
    Playback,
    PrecomputeInfo,
    Work,
    compute_output,
    free_cache_path,
    playback_message,
    unique_object_name,
)
from .selection import check_scale, selected_and_active
from .settings import MeshSettings, MorphSettings, SequenceSettings
from .viewport_shapes import (
    ShownPair,
    cages_shown,
    evaluated_counts,
    modifier_label,
    plan_shown_pair,
    shown_depsgraph,
    topology_message,
    topology_tail,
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


@dataclass
class SequenceWork(Work):
    """The key shapes read into numpy, and how to morph them."""

    kind: str = 'OBJECTS'
    names: list[str] = field(default_factory=list)      # key names, in order
    frames: list[int] = field(default_factory=list)     # their frames, increasing
    times: np.ndarray | None = None                     # (k,) normalised key times, 0 ... 1
    keys: np.ndarray | None = None                      # (k, n, 3) in the chosen space
    faces: np.ndarray | None = None                     # (m, 3) triangles
    mode: str = 'SURFACE'                               # 'VOLUME' or 'SURFACE' (resolved)
    auto_reason: str | None = None                      # Mode Auto: why it chose ``mode`` (None: not Auto)
    spline: str = "cubic"
    edge_length: float | None = None
    use_cache: bool = True
    object_name: str = ""                               # SHAPE_KEYS: the mesh object
    base_co: np.ndarray | None = None                   # OBJECTS: the result's basis (first key, local)
    keep_modifiers: list[str] | None = None
    result_from_evaluated: bool = False


def key_times(frames) -> np.ndarray:
    """t_k = (f_k - f_0) / (f_m - f_0): 0 at the first key, 1 at the last."""
    f = np.asarray(frames, dtype=np.float64)
    return (f - f[0]) / (f[-1] - f[0])


def spread_frames(count: int, fs: int, fe: int) -> list[int]:
    """``count`` frames spread evenly from ``fs`` to ``fe`` (rounded), ends included."""
    if count > fe - fs + 1:
        raise MorphError(f"{count} keys need {count} different frames but Frame Start–End ({fs}–{fe}) has "
                         f"{fe - fs + 1}; widen the frame range or give each key a frame")
    return [int(round(x)) for x in np.linspace(fs, fe, count)]


def ordered_keys(items: list[tuple[str, int]]) -> list[tuple[str, int]]:
    """The keys ordered by frame (stable); two keys on one frame are refused."""
    if len(items) < 2:
        got = f"; got {len(items)}" + (f" ('{items[0][0]}')" if items else "")
        raise MorphError(f"A sequence needs at least two keys{got}. Select two or more meshes of one topology "
                         "(or set Keys From to Shape Keys for the shape keys of one mesh)")
    out = sorted(items, key=lambda kv: kv[1])
    for (a, fa), (b, fb) in zip(out, out[1:]):
        if fa == fb:
            raise MorphError(f"Keys '{a}' and '{b}' are both at frame {fa}; give each key its own frame")
    return out


def moved(items: list[tuple[str, int]], up: list[bool], down: list[bool]) -> list[tuple[str, int]]:
    """The keys with the names of a pressed key and its neighbour swapped (the frames stay in place)."""
    names, frames = [n for n, _ in items], [f for _, f in items]
    for i in range(min(len(names), len(up))):
        j = i - 1 if up[i] else i + 1 if down[i] else None
        if j is not None and 0 <= j < len(names):
            names[i], names[j] = names[j], names[i]
    return list(zip(names, frames))


def default_keys(context, kind: str, obj_name: str) -> list[str]:
    """The keys when none are given: the selected objects by name, or the shape keys of the object
    (without the in-betweens of earlier ARAP morphs)."""
    if kind == 'SHAPE_KEYS':
        obj = shape_key_object(context, obj_name)
        ours = {name for entry in obj.get(RECORD, {}).values() for name in entry["keys"]}
        return [kb.name for kb in obj.data.shape_keys.key_blocks if kb.name not in ours]
    selected, _ = selected_and_active(context)
    return sorted(o.name for o in selected)


def shape_key_object(context, obj_name: str):
    obj = bpy.data.objects.get(obj_name) if obj_name else context.active_object
    if obj is None:
        raise MorphError(f"No object named '{obj_name}'" if obj_name else
                         "Select a mesh object with shape keys, or give its name")
    if obj.type != 'MESH':
        raise MorphError(f"'{obj.name}' is a {obj.type.lower()} object; a shape-key sequence needs a mesh")
    if obj.data.shape_keys is None or len(obj.data.shape_keys.key_blocks) < 2:
        raise MorphError(f"Mesh '{obj.name}' needs at least two shape keys for a sequence "
                         "(Object Data ▸ Shape Keys ▸ +)")
    return obj


def shape_key_blocks(obj, names: list[str]):
    """The key blocks of ``obj``, after checking that every name is one of them."""
    blocks = obj.data.shape_keys.key_blocks
    for name in names:
        if blocks.get(name) is None:
            raise MorphError(f"Mesh '{obj.name}' has no shape key named '{name}'; it has "
                             + ", ".join(f"'{k.name}'" for k in blocks))
    return blocks


def key_objects(names: list[str], space: str) -> list:
    """The key objects, each a mesh (messages name the key and say what to do)."""
    objs = []
    for i, name in enumerate(names):
        obj = bpy.data.objects.get(name)
        if obj is None:
            raise MorphError(f"No object named '{name}' (key {i + 1} of the sequence)")
        if obj.type != 'MESH':
            raise MorphError(f"'{name}' (key {i + 1}) is a {obj.type.lower()} object, not a mesh: every key of a "
                             "sequence is a mesh of one topology; deselect it (or remove it from the list)")
        if space == 'WORLD':
            check_scale(obj, f"key {i + 1}")
        objs.append(obj)
    return objs


def _todo(name: str) -> str:
    return (f"every key must be the first key's mesh in another pose (same vertices and faces, in the same "
            f"order); remove '{name}' from the sequence or give it that mesh")


def check_key_counts(names: list[str], counts: list[tuple[int, int]], shown_message=None) -> None:
    """MorphError unless every key (name, (vertices, faces)) has faces and the first key's counts.
    ``shown_message(i)``: the message naming the modifier when key i shows another vertex count."""
    for name, (nv, nf) in zip(names, counts):
        if nv == 0:
            raise MorphError(f"Mesh '{name}' is empty (no vertices)")
        if nf == 0:
            raise MorphError(f"Mesh '{name}' has no faces (only {nv} loose vertices/edges)")
    for i, (name, count) in enumerate(zip(names[1:], counts[1:]), start=1):
        for what, a, b in (("vertices", counts[0][0], count[0]), ("faces", counts[0][1], count[1])):
            if a != b:
                message = shown_message(i) if shown_message is not None else None
                raise MorphError(message or f"Topology differs: key '{name}' has {b} {what}, the first key "
                                            f"'{names[0]}' has {a}; {_todo(name)}")


def check_key_topology(first: MeshData, key: MeshData) -> None:
    """MorphError saying where ``key``'s faces (same counts) differ from the first key's."""
    if not (np.array_equal(first.poly_sizes, key.poly_sizes) and np.array_equal(first.corner_verts,
                                                                                  key.corner_verts)):
        starts = np.concatenate(([0], np.cumsum(first.poly_sizes)))
        bad = np.flatnonzero(first.poly_sizes != key.poly_sizes)
        if len(bad):
            i = int(bad[0])
        else:
            k = int(np.flatnonzero(first.corner_verts != key.corner_verts)[0])
            i = int(np.searchsorted(starts, k, side="right") - 1)
        raise MorphError(f"Topology differs: face {i} of key '{key.name}' uses other vertices than in the first "
                         f"key '{first.name}'; {_todo(key.name)}")
    if not np.all(np.isfinite(key.co)):
        raise MorphError(f"Mesh '{key.name}' has non-finite vertex coordinates")


def shown_key_counts(context, objs) -> list[tuple[int, int]]:
    """(vertices, faces) of what the morph of the shown keys runs on (cheap: no mesh reading)."""
    depsgraph = context.evaluated_depsgraph_get()
    if plan_shown_keys(objs, depsgraph).on_cage:
        return [(len(o.data.vertices), len(o.data.polygons)) for o in objs]
    return [evaluated_counts(o, depsgraph) for o in objs]


def shown_topology_message(objs, counts):
    """shown_message for check_key_counts: the modifier that makes key i show another vertex count."""
    return lambda i: topology_message(objs[0], objs[i], (counts[0][0], counts[i][0]))


def sequence_status(context, seq, space: str, evaluated: bool) -> tuple[bool, str]:
    """Whether the sidebar list ``seq`` qualifies, by the operator's own checks (the cheap ones:
    names, types, frames, counts). Returns (ok, the problem or "Ready: ...")."""
    try:
        items = ordered_keys([(k.name, k.frame) for k in seq.keys])
        names = [n for n, _ in items]
        if seq.key_source == 'SHAPE_KEYS':
            obj = shape_key_object(context, seq.object)
            shape_key_blocks(obj, names)
            return True, f"Ready: {len(names)} shape keys of '{obj.name}'"
        objs = key_objects(names, space)
        counts = shown_key_counts(context, objs) if evaluated else \
            [(len(o.data.vertices), len(o.data.polygons)) for o in objs]
        check_key_counts(names, counts, shown_topology_message(objs, counts) if evaluated else None)
    except MorphError as exc:
        return False, str(exc)
    return True, f"Ready: {len(names)} keys, {counts[0][0]} vertices each"


def plan_shown_keys(objs, depsgraph) -> ShownPair:
    """How to read the keys as shown: on their cages when every key ends its stack like the first
    (see viewport_shapes); otherwise fully evaluated."""
    plans = [plan_shown_pair(objs[0], o, depsgraph) for o in objs[1:]]
    if all(p == plans[0] for p in plans):
        return plans[0]
    return ShownPair(result_is_base_topology=not topology_tail(objs[0]))


def auto_mode(faces: np.ndarray, n: int) -> tuple[str, str]:
    """(mode, why) for Mode Auto: Volume for a closed manifold surface when fTetWild is available."""
    from ..core.volume.mesh_checks import edge_topology
    topo = edge_topology(faces, n)
    if topo["boundary_edges"]:
        return 'SURFACE', f"the surface is open ({topo['boundary_edges']} boundary edges)"
    if topo["nonmanifold_edges"]:
        return 'SURFACE', f"the surface is non-manifold ({topo['nonmanifold_edges']} edges)"
    if not volume_mode_available():
        return 'SURFACE', "the tetrahedraliser (fTetWild) is not available here"
    return 'VOLUME', "the surface is closed"


#: Mode Auto leaves Volume mode when more than this share of the surface vertices lie far outside the tet mesh
AUTO_MAX_OUTSIDE = 0.01


def build_auto(work: SequenceWork, progress):
    """build_sequence(); for Mode Auto also the report line saying which mode was used and why:
    Volume falls back to Surface when the tetrahedralisation fails or leaves more than
    AUTO_MAX_OUTSIDE of the surface vertices far outside its tet mesh (a thin part it dropped)."""
    if work.auto_reason is None:
        return build_sequence(work, progress), []
    reason = work.auto_reason
    if work.mode == 'VOLUME':
        try:
            path, info = build_sequence(work, progress)
        except MorphError as exc:
            reason = f"Volume mode failed ({exc.__cause__ or exc})"
        else:
            n, outside = work.keys.shape[1], int(path.embedding.clamped.sum())
            if outside <= AUTO_MAX_OUTSIDE * n:
                return (path, info), [('INFO', f"Auto mode used Volume mode: {reason}")]
            reason = f"the tetrahedraliser left {outside} of {n} surface vertices far outside its tet mesh"
        work.mode, work.edge_length = 'SURFACE', None
    return build_sequence(work, progress), [('INFO', f"Auto mode used Surface mode: {reason}")]


#: The last sequence built (key -> morph): a redo with other playback settings reuses it.
_LAST: dict[str, object] = {}


def clear_caches():
    _LAST.clear()


def build_sequence(work: SequenceWork, progress):
    """The path (``.frames(ts)``) through the keys, and PrecomputeInfo. No bpy: thread-safe."""
    core = import_core()
    from ..core.engine.sequence_playback import PiecewiseLinearPath
    info = PrecomputeInfo()
    if work.method == 'LINEAR':
        return PiecewiseLinearPath(work.keys, work.times), info
    key = pair_key(work.kind, work.names, work.keys, work.faces, work.times, work.mode, work.spline,
                   work.edge_length, core.__version__)
    if work.use_cache and key in _LAST:
        info.cached = True
        return _LAST[key], info
    try:
        seq = core.VolumeSequence(list(work.keys), work.faces, work.times, interpolation=work.spline,
                                  mode=work.mode.lower(), edge_length=work.edge_length, progress=progress)
    except (ValueError, RuntimeError) as exc:
        hint = "; try Surface mode" if work.mode == 'VOLUME' else ""
        text = str(exc)
        for i, name in enumerate(work.names):  # the core numbers the keys from 0
            text = text.replace(f"key shape {i}:", f"key '{name}':").replace(f"key shape {i} ", f"key '{name}' ")
        raise MorphError(f"Cannot morph this sequence: {text}{hint}") from exc
    _LAST.clear()
    if work.use_cache:
        _LAST[key] = seq
    return seq, info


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
    object: StringProperty(name="Object", default="",
                           description="Shape Keys: the mesh object (empty = the active object)")
    keys: CollectionProperty(type=ARAP_MORPH_PG_sequence_key, name="Keys",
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
            mode = prefs.default_mode if prefs is not None else 'VOLUME'
        if mode == 'AUTO' and work.method != 'LINEAR':
            mode, work.auto_reason = auto_mode(work.faces, work.keys.shape[1])
        elif mode == 'VOLUME' and work.method != 'LINEAR' and not volume_mode_available():
            work.messages.append(('WARNING', "pytetwild (fTetWild) is not available on this platform: "
                                             "using Surface mode"))
            mode = 'SURFACE'
        work.mode = 'SURFACE' if mode == 'AUTO' else mode

    def prepare(self, context) -> SequenceWork:
        items = self.resolve_keys(context)
        names, frames = [n for n, _ in items], [f for _, f in items]
        check_t_range(self.t_min, self.t_max)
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
        mesh = obj.data
        mesh.calc_loop_triangles()
        faces = np.empty(3 * len(mesh.loop_triangles), dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", faces)
        if len(faces) == 0:
            raise MorphError(f"Mesh '{obj.name}' has no faces")
        work.keys = np.stack([key_coords(blocks[name]) for name in work.names])
        if not np.all(np.isfinite(work.keys)):
            raise MorphError(f"A shape key of '{obj.name}' has non-finite coordinates")
        work.faces = faces.reshape(-1, 3).astype(np.int64)
        work.object_name = obj.name
        first = blocks[work.names[0]]
        if first != blocks[0] and first.value != 1.0:
            work.messages.append(('WARNING', f"The in-betweens are relative to '{first.name}', which is at "
                                             f"{first.value:g}: set it to 1 to see the sequence start there"))
        on = [n for n in work.names[1:] if blocks[n].value != 0.0 and blocks[n].relative_key == first]
        if on:
            work.messages.append(('WARNING', f"'{on[0]}' is at {blocks[on[0]].value:g} and adds to the morph; set "
                                             "it to 0 (the in-betweens replace it)"))
        work.plan = self.output_plan(context, work, obj.name, None, shape_keys=True)

    def read_objects(self, context, work: SequenceWork) -> None:
        objs = key_objects(work.names, self.space)
        if self.use_evaluated:
            shown = plan_shown_keys(objs, context.evaluated_depsgraph_get())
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
        for m in meshes[1:]:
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
            plan.cache_file = free_cache_path(folder, safe_name(new_name))
            plan.cache_note = "" if next_to_blend else " (the .blend is unsaved, so it went to the cache folder)"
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
        messages += [('WARNING', str(w)) for w in (path.report.warnings[:3] if path.report is not None else [])]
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
    return f"ARAP {names[0]}>{names[-1]} ({len(names)} keys)"


classes = (ARAP_MORPH_PG_sequence_key, ARAP_MORPH_OT_morph_sequence)

register, _unregister_classes = bpy.utils.register_classes_factory(classes)


def unregister():
    _unregister_classes()
    clear_caches()
