# SPDX-License-Identifier: GPL-3.0-or-later
"""Which objects a morph runs on, and whether it can: one checker for the panel and the operators.

:func:`check_pair` never raises: it returns a :class:`PairCheck` whose ``problem`` is the exact
message the operator would refuse with (the panel shows it), or whose ``summary`` says what is
ready. The operators call :meth:`PairCheck.require`, so the panel cannot say "Ready" for a pair
that the operator refuses for a reason this module knows. The checks here are cheap (counts and
flags, no mesh reading); the operators read the geometry afterwards and check the rest (vertex
order, planarity).
"""
from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from .curve_outlines import CURVE_TYPES, check_curve
from .errors import MorphError
from .viewport_shapes import check_shown_topology, shown_counts

WHAT = {'MESH': "mesh", 'CURVE': "curve"}
TYPES = {'MESH': {'MESH'}, 'CURVE': CURVE_TYPES}  # a text object morphs as the curves it shows


@dataclass
class PairCheck:
    """The outcome of :func:`check_pair`: the objects found so far, and the problem or the summary."""

    source: bpy.types.Object | None = None
    target: bpy.types.Object | None = None
    problem: str = ""
    summary: str = ""

    @property
    def ok(self) -> bool:
        return not self.problem

    @property
    def message(self) -> str:
        return self.problem or self.summary

    def require(self) -> tuple[bpy.types.Object, bpy.types.Object]:
        """(source, target), or MorphError with the problem."""
        if self.problem:
            raise MorphError(self.problem)
        return self.source, self.target


def selected_and_active(context):
    """(selected objects, active object), also in contexts without ``selected_objects`` (timers)."""
    active = getattr(context, "active_object", None)
    if active is None and context.view_layer is not None:
        active = context.view_layer.objects.active
    selected = getattr(context, "selected_objects", None)
    if selected is None:
        selected = [o for o in context.view_layer.objects if o.select_get()]
    return list(selected), active


def check_pair(context, kind: str, *, space: str = 'WORLD', source_name: str = "", target_name: str = "",
               evaluated: bool = False) -> PairCheck:
    """Find the (source, target) pair of ``kind`` ('MESH' or 'CURVE') and check what can be checked
    cheaply. Empty names: the active object is the source, the other selected object the target.

    ``space``: a negative scale only matters in World space; ``evaluated``: count the meshes the
    viewport shows (see viewport_shapes) instead of the base meshes."""
    check = PairCheck()
    try:
        _find_pair(check, context, kind, source_name, target_name)
        check.summary = _check_objects(check.source, check.target, kind, space, context, evaluated)
    except MorphError as exc:
        check.problem = str(exc)
    return check


def _find_pair(check: PairCheck, context, kind: str, source_name: str, target_name: str) -> None:
    what = WHAT[kind]

    def by_name(name, role):
        obj = bpy.data.objects.get(name)
        if obj is None:
            raise MorphError(f"No object named '{name}' (the {role})")
        return obj

    check.source = by_name(source_name, "source") if source_name else None
    check.target = by_name(target_name, "target") if target_name else None
    if check.source is None or check.target is None:
        selected, active = selected_and_active(context)
        if check.source is None:
            if active is None or active not in selected:
                raise MorphError(f"Select two {what} objects: the target first, then the source "
                                 f"(active), or give both names")
            check.source = active
        if check.target is None:
            others = [o for o in selected if o != check.source]
            if len(others) == 1:
                check.target = others[0]
            else:
                raise MorphError(f"Select exactly two {what} objects (the active one is the source); "
                                 f"{len(selected)} selected")
    if check.source == check.target:
        raise MorphError(f"Source and target are the same object '{check.source.name}'")


def _check_objects(src, tgt, kind: str, space: str, context, evaluated: bool) -> str:
    for obj, role in ((src, "source"), (tgt, "target")):
        if obj.type not in TYPES[kind]:
            raise MorphError(wrong_type_message(obj, role, kind))
    if space == 'WORLD':
        check_scale(src, "source")
        check_scale(tgt, "target")
    if kind == 'CURVE':
        check_curve(src)
        check_curve(tgt)
        return "Ready: two planar shapes of closed outlines"
    if evaluated:
        check_shown_topology(context, src, tgt, space)
        (nva, nfa), (nvb, nfb) = shown_counts(context, src, tgt, space)
    else:
        (nva, nfa), (nvb, nfb) = (len(src.data.vertices), len(src.data.polygons)), \
            (len(tgt.data.vertices), len(tgt.data.polygons))
    check_counts((src.name, nva, nfa), (tgt.name, nvb, nfb))
    return f"Ready: {nva} vertices, {nfa} faces each"


#: How Blender names object types in its UI (Add menu), where that differs from the type's id.
TYPE_NAMES = {'FONT': "text", 'GPENCIL': "grease pencil", 'GREASEPENCIL': "grease pencil",
              'CURVES': "hair curves", 'POINTCLOUD': "point cloud", 'LIGHT_PROBE': "light probe"}


def type_phrase(obj) -> str:
    """'an empty object', 'a text object': the object's type as the UI names it, with its article."""
    name = TYPE_NAMES.get(obj.type, obj.type.lower())
    article = "an" if name[0] in "aeiou" else "a"
    return f"{article} {name} object"


def wrong_type_message(obj, role: str, kind: str) -> str:
    """'The source 'X' is an empty object, not a mesh', with a hint how to convert where there is one."""
    what = WHAT[kind]
    text = f"The {role} '{obj.name}' is {type_phrase(obj)}, not a {what}"
    if obj.type == 'FONT':  # Morph Curves takes text directly (kind 'CURVE' never gets here)
        return text + "; use Morph Curves for two text objects, or convert it with Object ▸ Convert ▸ Mesh"
    if kind == 'MESH' and obj.type in {'CURVE', 'SURFACE', 'META'}:
        return text + "; convert it with Object ▸ Convert ▸ Mesh, or use Morph Curves for two closed curves"
    if kind == 'CURVE' and obj.type == 'MESH':
        return text + "; use Morph Meshes for two meshes"
    return text


def check_counts(source: tuple[str, int, int], target: tuple[str, int, int]) -> None:
    """MorphError unless both meshes (name, vertex count, face count) have faces and equal counts."""
    for name, n_vertices, n_faces in (source, target):
        if n_vertices == 0:
            raise MorphError(f"Mesh '{name}' is empty (no vertices)")
        if n_faces == 0:
            raise MorphError(f"Mesh '{name}' has no faces (only {n_vertices} loose vertices/edges)")
    (a, nva, nfa), (b, nvb, nfb) = source, target
    if nva != nvb:
        raise MorphError(f"Topology differs: source '{a}' has {nva} vertices, target '{b}' has {nvb}")
    if nfa != nfb:
        raise MorphError(f"Topology differs: source '{a}' has {nfa} faces, target '{b}' has {nfb}")


def check_scale(obj, role: str) -> None:
    """MorphError for a mirrored or flattened object transform (World space)."""
    det = float(np.linalg.det(np.array(obj.matrix_world, dtype=np.float64)[:3, :3]))
    if det < 0:
        parent = obj.parent
        if parent is not None and np.linalg.det(np.array(parent.matrix_world, dtype=np.float64)[:3, :3]) < 0:
            raise MorphError(f"The {role} '{obj.name}' is mirrored by its parent '{parent.name}' (negative scale); "
                             f"apply the scale of '{parent.name}' (Ctrl+A ▸ Scale), or clear the parent keeping "
                             "the transform (Alt+P) and apply the scale")
        raise MorphError(f"The {role} '{obj.name}' has an unapplied negative scale (mirrored); "
                         "apply the scale first (Ctrl+A ▸ Scale)")
    if abs(det) < 1e-12:
        raise MorphError(f"The {role} '{obj.name}' has a zero scale")
