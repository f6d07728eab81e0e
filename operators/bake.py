# SPDX-License-Identifier: GPL-3.0-or-later
"""Write a morph into Blender: in-between shape keys, or a PC2 point cache played by a Mesh Cache
modifier; both driven by one animatable Morph control t on the new object."""
from __future__ import annotations

import os
import shutil

import bpy
import numpy as np

from .errors import MorphCancelled, MorphError
from .mesh_io import set_coords

SHAPE_KEY_PREFIX = "ARAP"
CACHE_MODIFIER_NAME = "ARAP Morph Cache"


def _fcurve_collection(id_data):
    """The F-curves collection of an ID's assigned action (a channelbag with layered actions, 4.4+;
    Action.fcurves before), or None without an action."""
    ad = id_data.animation_data
    if ad is None or ad.action is None:
        return None
    try:
        from bpy_extras.anim_utils import animdata_get_channelbag_for_assigned_slot
    except ImportError:
        return ad.action.fcurves
    channelbag = animdata_get_channelbag_for_assigned_slot(ad)
    return channelbag.fcurves if channelbag is not None else None


def _fcurves_of(id_data) -> list:
    fcurves = _fcurve_collection(id_data)
    return list(fcurves) if fcurves is not None else []


def remove_fcurves(id_data, data_path: str) -> None:
    """Remove the F-curves of ``data_path`` from the ID's assigned action."""
    fcurves = _fcurve_collection(id_data)
    if fcurves is not None:
        for fc in [fc for fc in fcurves if fc.data_path == data_path]:
            fcurves.remove(fc)


#: The one animatable Morph control of a result: an object custom property, t = 0 the source,
#: t = 1 the target. Everything baked follows it through drivers.
T_PROPERTY = "arap_morph_t"
T_PATH = f'["{T_PROPERTY}"]'


def _number(x: float) -> str:
    return repr(float(x))


def control_path(name: str) -> str:
    """The data path of the object custom property ``name``."""
    return f'["{bpy.utils.escape_identifier(name)}"]'


def add_morph_control(obj, t_min: float, t_max: float, frame_start: float, frame_end: float,
                      name: str = T_PROPERTY):
    """The Morph control t (the custom property ``name`` of ``obj``), keyed linearly from t_min at
    ``frame_start`` to t_max at ``frame_end`` (held before and after). Returns its F-curve: the one
    curve to ease, hold or retime."""
    path = control_path(name)
    obj[name] = float(t_min)
    obj.id_properties_ui(name).update(
        description="ARAP morph parameter: 0 = source, 1 = target (the baked range is "
                    f"{t_min:g} to {t_max:g})", soft_min=min(0.0, t_min), soft_max=max(1.0, t_max),
        precision=3, step=1)
    obj.keyframe_insert(path, frame=float(frame_start))
    obj[name] = float(t_max)
    obj.keyframe_insert(path, frame=float(frame_end))
    obj[name] = float(t_min)
    fcurve = next(fc for fc in _fcurves_of(obj) if fc.data_path == path)
    for kp in fcurve.keyframe_points:
        kp.interpolation = 'LINEAR'
    fcurve.extrapolation = 'CONSTANT'
    fcurve.update()
    return fcurve


def drive(id_data, path: str, control, expression: str, t_path: str = T_PATH):
    """A driver on ``id_data.path`` computing ``expression`` of the variable t (the Morph control
    at ``t_path`` of the object ``control``). The expressions used here are simple (``is_simple_expression``),
    so they run without Python: with auto-run disabled and on render farms."""
    fcurve = id_data.driver_add(path)
    for mod in list(fcurve.modifiers):  # a generator modifier is added by default
        fcurve.modifiers.remove(mod)
    driver = fcurve.driver
    driver.type = 'SCRIPTED'
    var = driver.variables.new()
    var.name = "t"
    var.type = 'SINGLE_PROP'
    var.targets[0].id_type = 'OBJECT'
    var.targets[0].id = control
    var.targets[0].data_path = t_path
    driver.expression = expression
    return driver


def hat_expression(ts, i: int) -> str:
    """Weight of in-between i at t: 1 at ts[i], falling linearly to 0 at its neighbours, so that
    neighbouring weights sum to 1 (the blend is piecewise linear in t); the end keys hold outside
    the baked range."""
    rise = f"(t - {_number(ts[i - 1])}) * {_number(1.0 / (ts[i] - ts[i - 1]))}" if i > 0 else None
    fall = f"({_number(ts[i + 1])} - t) * {_number(1.0 / (ts[i + 1] - ts[i]))}" if i < len(ts) - 1 else None
    if rise and fall:
        return f"max(0.0, min({rise}, {fall}))"
    return f"min(1.0, max(0.0, {rise or fall}))"


def bake_shape_keys(obj, coords: np.ndarray, ts: np.ndarray, progress=None):
    """One shape key per in-between (relative to the basis = the object's mesh), each driven by the
    Morph control: key i is fully on at t = ts[i] and blends linearly into its neighbours.

    ``coords``: (k, n, 3) local coordinates; ``ts``: (k,) increasing morph parameters.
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
    shape_keys = obj.data.shape_keys
    shape_keys.use_relative = True
    for i, kb in enumerate(keys):
        drive(kb, "value", obj, hat_expression(ts, i))
    return keys


def mesh_cache_factor_expression(n_frames: int, t_min: float, t_max: float) -> str:
    """Mesh Cache factor of t for a cache of ``n_frames`` samples evenly spread over [t_min, t_max]:
    the modifier plays sample factor x n_frames (clamped to the last), so sample j = (n_frames - 1)
    (t - t_min) / (t_max - t_min) needs the factor j / n_frames."""
    scale = (n_frames - 1) / (n_frames * (t_max - t_min))
    return f"min(1.0, max(0.0, (t - {_number(t_min)}) * {_number(scale)}))"


def blender_path(path: str) -> str:
    """``path`` relative to the .blend (``//...``) when the file is saved, else absolute."""
    if bpy.data.filepath:
        try:
            return bpy.path.relpath(path)
        except ValueError:  # another drive on Windows
            return path
    return path


def add_mesh_cache_modifier(obj, filepath: str, n_frames: int, t_min: float, t_max: float):
    """A Mesh Cache modifier that plays a PC2 file of ``n_frames`` samples (t evenly from t_min to
    t_max) in factor mode, its factor driven by the Morph control t.

    The modifier goes first in the stack (it needs the original vertex count)."""
    mod = obj.modifiers.new(name=CACHE_MODIFIER_NAME, type='MESH_CACHE')
    mod.cache_format = 'PC2'
    mod.filepath = blender_path(filepath)
    mod.play_mode = 'CUSTOM'
    mod.time_mode = 'FACTOR'
    mod.deform_mode = 'OVERWRITE'
    mod.interpolation = 'LINEAR'
    mod.forward_axis = 'POS_Y'
    mod.up_axis = 'POS_Z'
    mod.flip_axis = (False, False, False)
    mod.factor = 1.0
    drive(mod, "eval_factor", obj, mesh_cache_factor_expression(n_frames, t_min, t_max))
    if len(obj.modifiers) > 1:  # no operator: works for objects outside the view layer, too
        obj.modifiers.move(len(obj.modifiers) - 1, 0)
    return mod


def point_cache_bytes(n_frames: int, vertex_count: int) -> int:
    """Size of a PC2 file: a 32-byte header, then three float32 per vertex and frame."""
    return 32 + 12 * int(n_frames) * int(vertex_count)


def check_room(path: str, n_frames: int, vertex_count: int) -> None:
    """MorphError before anything is written when the point cache would not fit on its disk."""
    folder = os.path.dirname(os.path.abspath(path))
    while not os.path.isdir(folder) and os.path.dirname(folder) != folder:
        folder = os.path.dirname(folder)
    need, free = point_cache_bytes(n_frames, vertex_count), shutil.disk_usage(folder).free
    if need > free:
        raise MorphError(f"The point cache '{path}' would take {need / 1e6:,.1f} MB ({n_frames:,} frames of "
                         f"{vertex_count:,} vertices) but only {free / 1e6:,.1f} MB are free there; shorten "
                         "the frame range, free some space, or use Shape Keys")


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
