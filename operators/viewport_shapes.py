# SPDX-License-Identifier: GPL-3.0-or-later
"""What the viewport shows: the meshes a morph starts and ends on, and what the result keeps.

By default a morph goes from the source *as shown* to the target *as shown*: shape keys, deforming
modifiers (Simple Deform, Lattice, Armature with its pose, ...) are part of the two shapes, so the
result must not apply them again. Modifiers that change the topology (Subdivision Surface, Mirror,
Array, ...) are handled like this:

- both objects end their stacks with the same such modifiers (same types and settings, e.g. one
  Subdivision Surface each): the morph runs on the *cages* (the meshes before them) and the result
  keeps the source's copies, so it is subdivided like the two ends. The result runs them in the
  source's frame, so this needs modifiers that commute with any affine map (subdivision), or two
  objects placed alike (or Local space): a Mirror mirrors about each object's own origin;
- otherwise the morph runs on the fully evaluated meshes, which then need one topology; when they
  differ, the error names the modifier and what to do.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from .errors import MorphError

#: Modifier types that may change the vertex count or order (Blender's Generate category, and the
#: physics and cache modifiers that create geometry). Geometry Nodes counts as one: it may.
TOPOLOGY_MODIFIERS = frozenset({
    'ARRAY', 'BEVEL', 'BOOLEAN', 'BUILD', 'DECIMATE', 'EDGE_SPLIT', 'NODES', 'MASK', 'MIRROR',
    'MESH_TO_VOLUME', 'MULTIRES', 'REMESH', 'SCREW', 'SKIN', 'SOLIDIFY', 'SUBSURF', 'TRIANGULATE',
    'VOLUME_TO_MESH', 'WELD', 'WIREFRAME', 'EXPLODE', 'FLUID', 'OCEAN', 'PARTICLE_INSTANCE',
    'MESH_SEQUENCE_CACHE',
})

#: Topology modifiers that commute with every affine map of their input (subdivision: the new
#: points are affine combinations of the cage's), so on the cages they give each end's look
#: wherever the two objects are.
AFFINE_MODIFIERS = frozenset({'SUBSURF'})

#: Modifier properties that do not change the geometry (ignored when comparing two modifiers).
_PRESENTATION = frozenset({"rna_type", "name", "show_viewport", "show_render", "show_in_editmode",
                           "show_on_cage", "show_expanded", "is_active", "is_override_data",
                           "use_pin_to_last", "use_apply_on_spline", "persistent_uid", "execution_time"})


def viewport_modifiers(obj) -> list:
    return [m for m in obj.modifiers if m.show_viewport]


def topology_tail(obj) -> list:
    """The viewport modifiers from the first topology-changing one to the end of the stack."""
    mods = viewport_modifiers(obj)
    for i, mod in enumerate(mods):
        if mod.type in TOPOLOGY_MODIFIERS:
            return mods[i:]
    return []


def _settings(mod) -> dict:
    out = {}
    for prop in mod.bl_rna.properties:
        name = prop.identifier
        if name in _PRESENTATION or prop.type == 'COLLECTION':
            continue
        value = getattr(mod, name)
        if prop.type in {'FLOAT', 'INT', 'BOOLEAN'} and prop.is_array:
            value = tuple(value)
        out[name] = value
    return out


def same_modifiers(a: list, b: list) -> bool:
    """True when two modifier lists have the same types with the same settings, in order."""
    return len(a) == len(b) and all(x.type == y.type and _settings(x) == _settings(y) for x, y in zip(a, b))


def modifier_label(mod) -> str:
    kind = mod.bl_rna.properties["type"].enum_items[mod.type].name
    return f"'{mod.name}' modifier ({kind})"


@dataclass
class ShownPair:
    """How a pair is read for a morph of what the viewport shows."""

    on_cage: bool = False                  # morph the cages, keep the source's tail on the result
    keep_modifiers: list[str] | None = field(default_factory=list)  # source modifiers the result keeps (None: all)
    result_is_base_topology: bool = True   # the morphed source mesh has its base mesh's topology


def placed_alike(src, tgt, space: str) -> bool:
    """True when the morph's frame is the same for both ends: Local space, or the two objects have
    the same world matrix."""
    if space == 'LOCAL':
        return True
    relative = np.linalg.solve(np.array(src.matrix_world, dtype=np.float64), np.array(tgt.matrix_world))
    return bool(np.allclose(relative, np.eye(4), atol=1e-6))


def plan_shown_pair(src, tgt, depsgraph, space: str) -> ShownPair:
    """Decide how to read the pair (see the module docstring). A source outside the view layer
    shows nothing: it is read as its base mesh and the result keeps all its modifiers."""
    if not src.evaluated_get(depsgraph).is_evaluated:
        return ShownPair(keep_modifiers=None)
    tail_a, tail_b = topology_tail(src), topology_tail(tgt)
    if tail_a and same_modifiers(tail_a, tail_b) and (
            all(m.type in AFFINE_MODIFIERS for m in tail_a) or placed_alike(src, tgt, space)):
        return ShownPair(on_cage=True, keep_modifiers=[m.name for m in tail_a])
    return ShownPair(result_is_base_topology=not tail_a)


@contextmanager
def cages_shown(pair: ShownPair, *objs):
    """While active, the objects' topology tails are off in the viewport (when ``pair.on_cage``);
    they are switched back on afterwards, whatever happens."""
    switched = [m for ob in objs for m in topology_tail(ob)] if pair.on_cage else []
    for mod in switched:
        mod.show_viewport = False
    try:
        yield
    finally:
        for mod in switched:
            mod.show_viewport = True


def topology_message(src, tgt, counts: tuple[int, int]) -> str | None:
    """Why the shown meshes of ``src`` and ``tgt`` (vertex counts ``counts``) differ, naming the
    modifier, or None when no topology-changing modifier explains it."""
    for obj, role, other, other_role in ((src, "source", tgt, "target"), (tgt, "target", src, "source")):
        tail, other_tail = topology_tail(obj), topology_tail(other)
        if not tail:
            continue
        mod = tail[0]
        has = ("a different one" if other_tail and other_tail[0].type == mod.type else "none")
        return (f"The {role} '{obj.name}' shows {counts[0] if role == 'source' else counts[1]} vertices, "
                f"the {other_role} '{other.name}' {counts[1] if role == 'source' else counts[0]}: the "
                f"{role}'s {modifier_label(mod)} changes the topology and the {other_role} has {has}. "
                "Give both the same topology modifiers (the morph then runs on the cages), apply them on both, "
                "or turn off Viewport Shapes to morph the base meshes")
    return None


def evaluated_counts(obj, depsgraph) -> tuple[int, int]:
    mesh = obj.evaluated_get(depsgraph).data
    return len(mesh.vertices), len(mesh.polygons)


def shown_counts(context, src, tgt, space: str) -> tuple[tuple[int, int], tuple[int, int]]:
    """(vertices, faces) of the meshes the morph of the shown pair runs on (cheap: no mesh reading)."""
    depsgraph = context.evaluated_depsgraph_get()
    pair = plan_shown_pair(src, tgt, depsgraph, space)
    if pair.on_cage:  # the cages have the base meshes' topology (no topology modifier before the tail)
        return ((len(src.data.vertices), len(src.data.polygons)),
                (len(tgt.data.vertices), len(tgt.data.polygons)))
    return evaluated_counts(src, depsgraph), evaluated_counts(tgt, depsgraph)


def check_shown_topology(context, src, tgt, space: str) -> None:
    """MorphError naming the modifier when the shown meshes' vertex counts differ."""
    (na, _), (nb, _) = shown_counts(context, src, tgt, space)
    if na != nb:
        message = topology_message(src, tgt, (na, nb))
        if message:
            raise MorphError(message)


def shown_depsgraph(context):
    """The evaluated depsgraph, brought up to date (after modifiers were switched)."""
    depsgraph = context.evaluated_depsgraph_get()
    depsgraph.update()
    return depsgraph

