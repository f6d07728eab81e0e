# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared pieces of the ARAP Morph operators: preferences, frame times, files, progress, the new object."""
from __future__ import annotations

import hashlib
import os
import tempfile
from typing import Callable

import bpy
import numpy as np

from .errors import MorphError

#: The extension's top package ("bl_ext.<repo>.arap_morph" when installed).
ADDON_ID = __package__.rpartition(".")[0]


def get_prefs(context):
    addon = context.preferences.addons.get(ADDON_ID)
    return addon.preferences if addon is not None else None


_VOLUME_MODE = None  # (available, reason), computed once per session


def volume_mode_status():
    """(available, reason): whether fTetWild (pytetwild) loads on this platform; checked once."""
    global _VOLUME_MODE
    if _VOLUME_MODE is None:
        try:
            from ..core.volume.tetwild_import import load_ftetwild
            load_ftetwild()
            _VOLUME_MODE = (True, "")
        except Exception as exc:  # ImportError, OSError (wrong macOS version), missing scipy
            _VOLUME_MODE = (False, str(exc) or type(exc).__name__)
    return _VOLUME_MODE


def volume_mode_available() -> bool:
    """True when pytetwild (fTetWild) is usable here; otherwise Morph Meshes uses Surface mode."""
    return volume_mode_status()[0]


def import_core():
    """Import the bpy-free core package, with a helpful error when a dependency is missing."""
    try:
        from .. import core
    except ImportError as exc:  # scipy missing: a development build in a Blender without scipy
        raise MorphError(f"ARAP Morph cannot load its numerics ({exc}); install the platform build "
                         "of the extension, which bundles scipy") from exc
    return core


# --------------------------------------------------------------------------------------------
# Frames and time
# --------------------------------------------------------------------------------------------

def frame_range(op, context):
    """(frame_start, frame_end) of the operator; the scene range when the user set neither."""
    props = op.properties
    fs = op.frame_start if props.is_property_set("frame_start") else context.scene.frame_start
    fe = op.frame_end if props.is_property_set("frame_end") else context.scene.frame_end
    if fe <= fs:
        raise MorphError(f"Frame End ({fe}) must be after Frame Start ({fs})")
    # show the range really used in the redo panel (the properties are SKIP_SAVE, so the next run
    # still starts from the scene range)
    op.frame_start, op.frame_end = int(fs), int(fe)
    return int(fs), int(fe)


#: |t| beyond this is no extrapolation anyone wants (the shapes grow without bound and overflow).
T_LIMIT = 10.0


def check_t_range(t_min: float, t_max: float) -> None:
    for name, t in (("T Min", t_min), ("T Max", t_max)):
        if not (np.isfinite(t) and abs(t) <= T_LIMIT):
            raise MorphError(f"{name} ({t:g}) must be a number from {-T_LIMIT:g} to {T_LIMIT:g} "
                             "(0 = source, 1 = target)")
    if t_max <= t_min:
        raise MorphError(f"T Max ({t_max:g}) must be above T Min ({t_min:g}); to play the morph backwards, swap "
                         "the source and the target (or edit the t F-curve after the bake)")


#: Tet Edge Length: 0 (automatic) or this range, relative to the bounding-box diagonal.
TET_DETAIL_RANGE = (1e-3, 1.0)


def check_tet_detail(value: float) -> None:
    low, high = TET_DETAIL_RANGE
    if value != 0 and not low <= value <= high:
        raise MorphError(f"Tet Edge Length ({value:g}) must be 0 (automatic) or from {low:g} to {high:g} "
                         "(relative to the bounding-box diagonal)")


#: Morph Curves: Detail up to this (about 80,000 vertices on a simple shape, half a minute), and Max
#: Edge 0 (from Detail) or this range relative to the bounding-box diagonal.
DETAIL_MAX = 400.0
MAX_EDGE_RANGE = (0.002, 1.0)


def check_curve_detail(detail: float, max_edge: float) -> None:
    if not detail <= DETAIL_MAX:
        raise MorphError(f"Detail ({detail:g}) must be from 1 to {DETAIL_MAX:g} (the triangle count grows with it: "
                         f"{DETAIL_MAX:g} gives about 80,000 vertices on a simple shape)")
    low, high = MAX_EDGE_RANGE
    if max_edge != 0 and not low <= max_edge <= high:
        raise MorphError(f"Max Edge ({max_edge:g}) must be 0 (from Detail) or from {low:g} to {high:g} "
                         "(relative to the bounding-box diagonal)")


#: In-betweens beyond this many shape keys make every frame change slow (each key is a driven blend).
MAX_INBETWEENS = 1000


def check_inbetweens(count: int) -> None:
    if count == 1:
        raise MorphError("In-betweens: need 0 (automatic) or at least 2 shapes (the two ends)")
    if count > MAX_INBETWEENS:
        raise MorphError(f"In-betweens ({count}): at most {MAX_INBETWEENS} shape keys (every one is blended on "
                         "each frame); for one exact shape per frame use Output: Point Cache")


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

def cache_directory(context) -> tuple[str, bool]:
    """Folder for point caches: (path, next_to_blend). Next to the .blend when it is saved,
    otherwise the preferences' cache folder, otherwise the system temporary folder."""
    if bpy.data.filepath:
        return os.path.dirname(bpy.path.abspath(bpy.data.filepath)), True
    return precompute_directory(context), False


def precompute_directory(context) -> str:
    prefs = get_prefs(context)
    folder = bpy.path.abspath(prefs.cache_folder) if prefs is not None and prefs.cache_folder else ""
    if not folder:
        folder = os.path.join(tempfile.gettempdir(), "arap_morph_cache")
    os.makedirs(folder, exist_ok=True)
    return folder


def safe_name(name: str) -> str:
    keep = "".join(c if (c.isalnum() or c in "-_.") else "_" for c in name)
    return keep.strip("._") or "object"


def pair_key(*parts) -> str:
    """A short hash of names, coordinate arrays and options: the precompute cache key."""
    h = hashlib.sha1()
    for p in parts:
        if isinstance(p, np.ndarray):
            h.update(str((p.dtype, p.shape)).encode())
            h.update(np.ascontiguousarray(p).tobytes())
        else:
            h.update(repr(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------

ProgressCallback = Callable[[float, str], None]


class Progress:
    """``window_manager.progress_*`` plus status text, called as ``progress(fraction, message)``."""

    def __init__(self, context, title: str):
        self.wm = context.window_manager
        self.workspace = context.workspace
        self.title = title
        self.wm.progress_begin(0, 1000)
        self._last_message = None

    def __call__(self, fraction: float, message: str) -> None:
        self.wm.progress_update(int(1000 * min(max(float(fraction), 0.0), 1.0)))
        if message and message != self._last_message and self.workspace is not None:
            self._last_message = message
            self.workspace.status_text_set(f"ARAP Morph: {self.title}: {message}")

    def end(self) -> None:
        self.wm.progress_end()
        if self.workspace is not None:
            self.workspace.status_text_set(None)


def scaled(progress: ProgressCallback, start: float, span: float) -> ProgressCallback:
    """``progress`` for a sub-step: its fractions 0..1 map to ``start .. start + span``."""
    def callback(fraction: float, message: str) -> None:
        progress(start + span * float(fraction), message)
    return callback


# --------------------------------------------------------------------------------------------
# Output object
# --------------------------------------------------------------------------------------------

def link_like(new_obj, like_obj, context):
    """Link ``new_obj`` into the first collection of ``like_obj`` (or the scene collection)."""
    cols = [c for c in like_obj.users_collection if c.library is None] if like_obj else []
    collection = cols[0] if cols else context.scene.collection
    collection.objects.link(new_obj)
    return collection


def make_active(context, obj):
    view_layer = context.view_layer
    for o in view_layer.objects:
        if o.select_get():
            o.select_set(False)
    try:
        obj.select_set(True)
    except RuntimeError:  # not in the view layer (excluded collection)
        return
    view_layer.objects.active = obj


def remove_object(obj):
    """Delete an object, its mesh and the actions only they used (rolls back a failed bake)."""
    data = obj.data
    owners = [obj] + ([data.shape_keys] if isinstance(data, bpy.types.Mesh) and data.shape_keys else [])
    actions = [o.animation_data.action for o in owners if o.animation_data and o.animation_data.action]
    bpy.data.objects.remove(obj, do_unlink=True)
    if data is not None and data.users == 0 and isinstance(data, bpy.types.Mesh):
        bpy.data.meshes.remove(data)
    for action in actions:
        if action.users == 0:
            bpy.data.actions.remove(action)
