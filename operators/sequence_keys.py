# SPDX-License-Identifier: GPL-3.0-or-later
"""Which keys a sequence runs on, in which order and at which frames, and whether they qualify: one
checker for the sidebar list and the operator (:func:`sequence_status` says "Ready" only for keys
the operator does not refuse before its numerics: it also reads the key shapes, cached)."""
from __future__ import annotations

import bpy
import numpy as np

from .errors import MorphError
from .mesh_io import MeshData, check_shape, read_mesh_object, triangle_faces
from .morph_shape_keys import RECORD, check_relative_keys, key_coords
from .pair_status import cached_problem
from .selection import check_scale, selected_and_active, type_phrase
from .viewport_shapes import ShownPair, evaluated_counts, plan_shown_pair, topology_message, topology_tail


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
        raise MorphError(f"'{obj.name}' is {type_phrase(obj)}; a shape-key sequence needs a mesh")
    if obj.data.shape_keys is None or len(obj.data.shape_keys.key_blocks) < 2:
        raise MorphError(f"Mesh '{obj.name}' needs at least two shape keys for a sequence "
                         "(Object Data ▸ Shape Keys ▸ +)")
    check_relative_keys(obj)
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
            raise MorphError(f"'{name}' (key {i + 1}) is {type_phrase(obj)}, not a mesh: every key of a "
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
    check_shape(f"Mesh '{key.name}'", key.co, first.triangles)


def shown_key_counts(context, objs, space: str) -> list[tuple[int, int]]:
    """(vertices, faces) of what the morph of the shown keys runs on (cheap: no mesh reading)."""
    depsgraph = context.evaluated_depsgraph_get()
    if plan_shown_keys(objs, depsgraph, space).on_cage:
        return [(len(o.data.vertices), len(o.data.polygons)) for o in objs]
    return [evaluated_counts(o, depsgraph) for o in objs]


def shown_topology_message(objs, counts):
    """shown_message for check_key_counts: the modifier that makes key i show another vertex count."""
    return lambda i: topology_message(objs[0], objs[i], (counts[0][0], counts[i][0]))


def check_key_shapes(context, objs, space: str, evaluated: bool) -> None:
    """MorphError where a key mesh, read as the operator reads it (with Viewport Shapes: as shown),
    differs from the first key in vertex order, or has NaN coordinates or no area."""
    depsgraph = context.evaluated_depsgraph_get()
    meshes = [read_mesh_object(o, depsgraph, evaluated=evaluated, space=space) for o in objs]
    for m in meshes:
        check_key_topology(meshes[0], m)


def check_shape_key_shapes(obj, blocks, names: list[str]) -> None:
    """MorphError for a shape key (of ``names``) of ``obj`` with NaN coordinates or no area."""
    faces = triangle_faces(obj)
    for name in names:
        check_shape(f"Shape key '{name}' of '{obj.name}'", key_coords(blocks[name]), faces)


def sequence_status(context, seq, space: str, evaluated: bool) -> tuple[bool, str]:
    """Whether the sidebar list ``seq`` qualifies, by the operator's own checks: names, types,
    frames, counts, and the key shapes read as the operator reads them (cached until geometry, a
    transform or the frame changes). Returns (ok, the problem or "Ready: ...")."""
    try:
        items = ordered_keys([(k.name, k.frame) for k in seq.keys])
        names = [n for n, _ in items]
        if seq.key_source == 'SHAPE_KEYS':
            obj = shape_key_object(context, seq.object)
            blocks = shape_key_blocks(obj, names)
            problem = cached_problem(context, ('SHAPE_KEYS', obj.as_pointer(), obj.name, tuple(names)),
                                     lambda: check_shape_key_shapes(obj, blocks, names), shown=False)
            if problem:
                raise MorphError(problem)
            return True, f"Ready: {len(names)} shape keys of '{obj.name}'"
        objs = key_objects(names, space)
        counts = shown_key_counts(context, objs, space) if evaluated else \
            [(len(o.data.vertices), len(o.data.polygons)) for o in objs]
        check_key_counts(names, counts, shown_topology_message(objs, counts) if evaluated else None)
        problem = cached_problem(context, ('OBJECTS', tuple(o.as_pointer() for o in objs), tuple(names), space,
                                           evaluated), lambda: check_key_shapes(context, objs, space, evaluated),
                                 shown=evaluated)
        if problem:
            raise MorphError(problem)
    except MorphError as exc:
        return False, str(exc)
    return True, f"Ready: {len(names)} keys, {counts[0][0]} vertices each"


def plan_shown_keys(objs, depsgraph, space: str) -> ShownPair:
    """How to read the keys as shown: on their cages when every key ends its stack like the first
    (see viewport_shapes); otherwise fully evaluated."""
    plans = [plan_shown_pair(objs[0], o, depsgraph, space) for o in objs[1:]]
    if all(p == plans[0] for p in plans):
        return plans[0]
    return ShownPair(result_is_base_topology=not topology_tail(objs[0]))
