# SPDX-License-Identifier: GPL-3.0-or-later
"""Shared pieces of the ARAP Morph operators: property items, selection, errors, caches, progress."""
from __future__ import annotations

import hashlib
import os
import tempfile

import bpy
import numpy as np

METHOD_ITEMS = (
    ('ARAP', "As-Rigid-As-Possible", "Closed-form ARAP vertex paths (paper §2.2)"),
    ('ARAP_SYMMETRIC', "ARAP Symmetric", "Symmetric variant (paper §2.3): P→Q at t equals Q→P at 1−t"),
    ('LINEAR', "Linear", "Plain linear vertex blending, for comparison"),
)
MODE_ITEMS = (
    ('VOLUME', "Volume", "Morph the tetrahedralised interior (paper §3.2); needs pytetwild"),
    ('SURFACE', "Surface", "Fast surface-only mode: one tetrahedron per triangle, no tetrahedralisation"),
)
OUTPUT_ITEMS = (
    ('SHAPE_KEYS', "Shape Keys", "In-between shape keys with keyframed values over the frame range"),
    ('POINT_CACHE', "Point Cache", "A .pc2 file next to the .blend, played by a Mesh Cache modifier "
                                   "(long animations, big meshes)"),
)
SPACE_ITEMS = (
    ('WORLD', "World", "Morph the objects where they are in the scene (object transforms applied)"),
    ('LOCAL', "Local", "Morph the objects' local coordinates (transforms ignored)"),
)

#: The extension's top package ("bl_ext.<repo>.arap_morph" when installed).
ADDON_ID = __package__.rpartition(".")[0]


class MorphError(Exception):
    """A user-facing problem: the operator reports the message and cancels."""


class MorphCancelled(Exception):
    """The user cancelled a long step."""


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
# Selection
# --------------------------------------------------------------------------------------------

def _selected_and_active(context):
    active = getattr(context, "active_object", None)
    if active is None and context.view_layer is not None:
        active = context.view_layer.objects.active
    selected = getattr(context, "selected_objects", None)
    if selected is None:
        selected = [o for o in context.view_layer.objects if o.select_get()]
    return list(selected), active


def resolve_pair(context, source_name: str, target_name: str, kinds: tuple[str, ...], what: str):
    """Find the (source, target) objects from names or, when empty, from the selection.

    ``kinds``: accepted ``Object.type`` values; ``what``: "mesh" / "curve" for messages.
    The active object is the source, the other selected object the target.
    """
    def by_name(name, role):
        obj = bpy.data.objects.get(name)
        if obj is None:
            raise MorphError(f"No object named '{name}' (the {role})")
        return obj

    src = by_name(source_name, "source") if source_name else None
    tgt = by_name(target_name, "target") if target_name else None
    if src is None or tgt is None:
        selected, active = _selected_and_active(context)
        if src is None:
            if active is None or active not in selected:
                raise MorphError(f"Select two {what} objects: the target first, then the source "
                                 f"(active), or give both names")
            src = active
        if tgt is None:
            others = [o for o in selected if o != src]
            if len(others) != 1:
                raise MorphError(f"Select exactly two {what} objects (the active one is the source); "
                                 f"{len(selected)} selected")
            tgt = others[0]
    if src == tgt:
        raise MorphError(f"Source and target are the same object '{src.name}'")
    for obj, role in ((src, "source"), (tgt, "target")):
        if obj.type not in kinds:
            raise MorphError(f"The {role} '{obj.name}' is a {obj.type.lower()} object, not a {what}")
    return src, tgt


def check_scale(obj, role: str) -> None:
    m = np.array(obj.matrix_world, dtype=np.float64)[:3, :3]
    det = float(np.linalg.det(m))
    if det < 0:
        raise MorphError(f"The {role} '{obj.name}' has an unapplied negative scale (mirrored); "
                         "apply the scale first (Ctrl+A ▸ Scale)")
    if abs(det) < 1e-12:
        raise MorphError(f"The {role} '{obj.name}' has a zero scale")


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


def key_times(op, fs: int, fe: int):
    """The t values and the frame numbers (floats) of the in-between shapes."""
    count = op.inbetweens if op.inbetweens > 0 else fe - fs + 1
    if count < 2:
        raise MorphError("Need at least 2 in-between shapes")
    s = np.linspace(0.0, 1.0, count)
    ts = op.t_min + (op.t_max - op.t_min) * s
    frames = fs + (fe - fs) * s
    return ts, frames


def cache_times(op, fs: int, fe: int):
    """One t per integer frame of the range (point cache)."""
    frames = np.arange(fs, fe + 1, dtype=np.float64)
    ts = op.t_min + (op.t_max - op.t_min) * (frames - fs) / (fe - fs)
    return ts, frames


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

class Progress:
    """window_manager.progress_* plus status text; ``progress(fraction, text)`` is the core callback."""

    def __init__(self, context, title: str):
        self.wm = context.window_manager
        self.workspace = getattr(context, "workspace", None)
        self.title = title
        self.wm.progress_begin(0, 1000)
        self._last_text = None

    def __call__(self, fraction=None, text=None, *args, **kwargs):
        if isinstance(fraction, str) and text is None:
            fraction, text = None, fraction
        if fraction is not None:
            try:
                self.wm.progress_update(int(1000 * min(max(float(fraction), 0.0), 1.0)))
            except (TypeError, ValueError):
                pass
        if text and text != self._last_text and self.workspace is not None:
            self._last_text = text
            try:
                self.workspace.status_text_set(f"ARAP Morph: {self.title}: {text}")
            except (AttributeError, RuntimeError):
                pass

    def scaled(self, start: float, span: float):
        """A callback for core code: any of (fraction), (text), (fraction, text), (text, fraction),
        mapped into [start, start + span] of the whole operation."""
        def callback(*args, **kwargs):
            frac = next((a for a in args if isinstance(a, (int, float)) and not isinstance(a, bool)), None)
            text = next((a for a in args if isinstance(a, str)), kwargs.get("message"))
            self(None if frac is None else start + span * float(frac), text)
        return callback

    def end(self):
        self.wm.progress_end()
        if self.workspace is not None:
            try:
                self.workspace.status_text_set(None)
            except (AttributeError, RuntimeError):
                pass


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
    """Delete an object and its mesh (used to roll back a failed bake)."""
    data = obj.data
    bpy.data.objects.remove(obj, do_unlink=True)
    if data is not None and data.users == 0:
        if isinstance(data, bpy.types.Mesh):
            bpy.data.meshes.remove(data)
