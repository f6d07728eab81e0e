# SPDX-License-Identifier: GPL-3.0-or-later
"""Write a morph into Blender: in-between shape keys with keyframes, or a PC2 point cache played by
a Mesh Cache modifier."""
from __future__ import annotations

import os

import bpy
import numpy as np

from .errors import MorphCancelled
from .mesh_io import set_coords

SHAPE_KEY_PREFIX = "ARAP"
CACHE_MODIFIER_NAME = "ARAP Morph Cache"


def _fcurves_of(id_data):
    """The F-curves of an ID's assigned action (layered actions in 4.4+, Action.fcurves before)."""
    ad = id_data.animation_data
    if ad is None or ad.action is None:
        return []
    try:
        from bpy_extras.anim_utils import animdata_get_channelbag_for_assigned_slot
    except ImportError:
        return list(ad.action.fcurves)
    channelbag = animdata_get_channelbag_for_assigned_slot(ad)
    return list(channelbag.fcurves) if channelbag is not None else []


def bake_shape_keys(obj, coords: np.ndarray, ts: np.ndarray, frames: np.ndarray, progress=None,
                    is_cancelled=None):
    """Add one shape key per in-between (relative to the basis = the object's mesh) and keyframe
    their values so that at frame ``frames[i]`` only key i is fully on, blending linearly between
    neighbours.

    ``coords``: (k, n, 3) local coordinates; ``ts``: (k,) morph parameters (for the key names);
    ``frames``: (k,) increasing frame numbers (need not be integers).
    """
    k = len(coords)
    obj.shape_key_add(name="Basis", from_mix=False)
    keys = []
    width = max(3, len(str(k)))
    for i in range(k):
        kb = obj.shape_key_add(name=f"{SHAPE_KEY_PREFIX} {i:0{width}d} t={ts[i]:.3f}", from_mix=False)
        set_coords(kb.data, coords[i])
        kb.slider_min = 0.0
        kb.slider_max = 1.0
        kb.value = 0.0
        keys.append(kb)
        if progress is not None and i % 8 == 0:
            progress(0.5 * (i + 1) / k, "writing shape keys")
        if is_cancelled is not None and is_cancelled():
            raise MorphCancelled()
    shape_keys = obj.data.shape_keys
    shape_keys.use_relative = True
    for i, kb in enumerate(keys):
        path = kb.path_from_id("value")
        points = []
        if i > 0:
            points.append((frames[i - 1], 0.0))
        points.append((frames[i], 1.0))
        if i < k - 1:
            points.append((frames[i + 1], 0.0))
        for frame, value in points:
            kb.value = value
            shape_keys.keyframe_insert(path, frame=float(frame))
        kb.value = 0.0
        if progress is not None and i % 8 == 0:
            progress(0.5 + 0.5 * (i + 1) / k, "keyframing")
    for fc in _fcurves_of(shape_keys):
        for kp in fc.keyframe_points:
            kp.interpolation = 'LINEAR'
        fc.extrapolation = 'CONSTANT'
        fc.update()
    return keys


def blender_path(path: str) -> str:
    """``path`` relative to the .blend (``//...``) when the file is saved, else absolute."""
    if bpy.data.filepath:
        try:
            return bpy.path.relpath(path)
        except ValueError:  # another drive on Windows
            return path
    return path


def add_mesh_cache_modifier(obj, filepath: str, frame_start: float):
    """A Mesh Cache modifier that plays a PC2 file whose first sample is at ``frame_start``.

    The modifier goes first in the stack (it needs the original vertex count)."""
    mod = obj.modifiers.new(name=CACHE_MODIFIER_NAME, type='MESH_CACHE')
    mod.cache_format = 'PC2'
    mod.filepath = blender_path(filepath)
    mod.play_mode = 'SCENE'
    mod.time_mode = 'FRAME'
    mod.frame_start = float(frame_start)
    mod.frame_scale = 1.0
    mod.deform_mode = 'OVERWRITE'
    mod.interpolation = 'LINEAR'
    mod.forward_axis = 'POS_Y'
    mod.up_axis = 'POS_Z'
    mod.flip_axis = (False, False, False)
    mod.factor = 1.0
    if len(obj.modifiers) > 1:  # no operator: works for objects outside the view layer, too
        obj.modifiers.move(len(obj.modifiers) - 1, 0)
    return mod


def write_point_cache(path: str, frames_iter, vertex_count: int, frame_start: float, progress=None,
                      total=None, is_cancelled=None, cache_formats=None):
    """Stream frames (an iterable of (b, n, 3) blocks) into ``path`` as PC2 (atomic)."""
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    writer = cache_formats.PC2Writer(path, vertex_count, start=float(frame_start), sample_rate=1.0)
    done = 0
    try:
        for block in frames_iter:
            writer.add_frames(block)
            done += len(block)
            if progress is not None and total:
                progress(done / total, f"point cache {done}/{total}")
            if is_cancelled is not None and is_cancelled():
                raise MorphCancelled()
    except BaseException:
        writer.abort()
        raise
    writer.close()
    return path
