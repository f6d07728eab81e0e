# SPDX-License-Identifier: GPL-3.0-or-later
"""What the sidebar says about the selected pair before the button is pressed: the checks the
operator runs before its numerics, in its words, so "Ready" means the button will start the morph.

:func:`panel_status` runs :func:`.selection.check_pair` (selection, types, counts), the settings
checks (frame range, t range, In-betweens, Tet Edge Length), and then reads both shapes as the
operator reads them: meshes for vertex order, NaN and area (:func:`.mesh_io.check_same_topology`;
with Viewport Shapes the shown meshes, also where the operator runs on the cages below the same
topology modifiers, whose output has one topology when the cages have), curves and text for
planes, valid outlines and paired parts and holes (:mod:`.curve_pair`). No triangulation, no
tetrahedralisation, no factorisation.

Reading the shapes is the costly part, so its outcome is cached under a cheap key: the two
objects, the settings that change what is read, the frame, and generation numbers that a
depsgraph handler bumps whenever geometry changes (and, for curves in World space, whose planes a
transform moves, whenever an object moves; all on file load, undo, redo)."""
from __future__ import annotations

import bpy
from bpy.app.handlers import persistent

from .common import check_curve_detail, check_inbetweens, check_t_range, check_tet_detail, import_core
from .curve_pair import check_anchors, check_parts, read_curve_pair
from .errors import MorphError
from .mesh_io import check_same_topology, read_mesh_object
from .selection import PairCheck, check_pair

#: Bumped by the depsgraph handler: "geometry" when a mesh or curve changed (edits, modifiers, shape
#: keys, poses), "transform" when an object moved. A mesh's checks need only the first (a transform
#: cannot change vertex order, NaN or area, and a zero or mirroring scale is checked on every draw).
_generation = {"geometry": 0, "transform": 0}
_cache: dict = {}  # key -> problem ("" when none), for the last few keys


def _bump(kinds=tuple(_generation)) -> None:
    for kind in kinds:
        _generation[kind] += 1


@persistent
def _on_depsgraph_update(scene, depsgraph) -> None:
    updates = depsgraph.updates
    _bump([kind for kind, changed in (("geometry", any(u.is_updated_geometry for u in updates)),
                                      ("transform", any(u.is_updated_transform for u in updates))) if changed])


@persistent
def _on_reload(*_args) -> None:
    _bump()


_HANDLERS = ((bpy.app.handlers.depsgraph_update_post, _on_depsgraph_update),
             (bpy.app.handlers.load_post, _on_reload), (bpy.app.handlers.undo_post, _on_reload),
             (bpy.app.handlers.redo_post, _on_reload))


def settings_problem(context, settings, kind: str) -> str:
    """The first setting of ``settings`` (the sidebar's) that the operator would refuse, or ""."""
    scene = context.scene
    fs, fe = (scene.frame_start, scene.frame_end) if settings.use_scene_range else \
        (settings.frame_start, settings.frame_end)
    try:
        if fe <= fs:
            raise MorphError(f"Frame End ({fe}) must be after Frame Start ({fs})")
        if kind == 'MESH' and settings.mode in {'AUTO', 'VOLUME', 'DEFAULT'}:
            check_tet_detail(settings.tet_detail)
        if kind == 'CURVE':
            check_curve_detail(settings.detail, settings.max_edge)
        check_t_range(settings.t_min, settings.t_max)
        if settings.output == 'SHAPE_KEYS':
            check_inbetweens(settings.inbetweens)
    except MorphError as exc:
        return str(exc)
    return ""


def cached_problem(context, key: tuple, check, *, transforms: bool = False, shown: bool = True) -> str:
    """The message of the MorphError that ``check()`` raises ("" when none), computed once per
    ``key``, frame and generation (see the module docstring; ``transforms``: also when an object
    moved, for checks in World space that a transform changes, e.g. the planes of curves; ``shown``:
    the shapes are read as shown, so also when the frame changes). While the
    animation plays, the last outcome for ``key`` is kept (no reading on every frame of the playback)."""
    screen = context.screen
    if screen is not None and screen.is_animation_playing:
        for (*old_key, _, _), problem in reversed(_cache.items()):
            if tuple(old_key) == key:
                return problem
    moved = _generation["transform"] if transforms else 0
    key = key + (context.scene.frame_current if shown else None, (_generation["geometry"], moved))
    if key not in _cache:
        try:
            check()
            problem = ""
        except MorphError as exc:
            problem = str(exc)
        except Exception as exc:  # the operator reports these as unexpected failures: so does the panel
            problem = f"Cannot read the shapes: {type(exc).__name__}: {exc}"
        if len(_cache) >= 8:
            del _cache[next(iter(_cache))]
        _cache[key] = problem
    return _cache[key]


def geometry_problem(context, check: PairCheck, kind: str, settings, space: str, evaluated: bool) -> str:
    """What the operator would refuse after reading the two shapes, or "" (cached)."""
    src, tgt = check.source, check.target

    def read_and_check():
        depsgraph = context.evaluated_depsgraph_get()
        if kind == 'MESH':
            check_same_topology(read_mesh_object(src, depsgraph, evaluated=evaluated, space=space),
                                read_mesh_object(tgt, depsgraph, evaluated=evaluated, space=space))
            return
        core = import_core()
        pair = read_curve_pair(src, tgt, depsgraph, space, mirror=settings.mirror_target, core=core)
        check_parts(pair, settings.pairing.lower(), core)
        if settings.use_anchors:
            check_anchors(pair, src, tgt)
    key = (kind, src.as_pointer(), tgt.as_pointer(), src.name, tgt.name, space, evaluated,
           settings.mirror_target, settings.pairing, settings.use_anchors)
    return cached_problem(context, key, read_and_check, transforms=kind == 'CURVE' and space == 'WORLD',
                          shown=evaluated or kind == 'CURVE')


def panel_status(context, kind: str, settings, *, space: str, evaluated: bool) -> PairCheck:
    """The :class:`PairCheck` of the selected pair with every cheap check of the operator of
    ``kind`` ('MESH' or 'CURVE') and the sidebar's ``settings``: ``ok`` only when its button would
    start the morph (the numerics may still refuse, e.g. a failed tetrahedralisation)."""
    check = check_pair(context, kind, space=space, evaluated=evaluated)
    if check.ok:
        check.problem = settings_problem(context, settings, kind) or \
            geometry_problem(context, check, kind, settings, space, evaluated and kind == 'MESH')
    return check


def register():
    unregister()
    for handlers, fn in _HANDLERS:
        handlers.append(fn)


def unregister():
    """Remove the handlers, also those of an earlier load of this module (matched by module)."""
    for handlers, _ in _HANDLERS:
        for fn in list(handlers):
            if getattr(fn, "__module__", None) == __name__:
                handlers.remove(fn)
    _cache.clear()
