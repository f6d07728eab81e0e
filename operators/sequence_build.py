# SPDX-License-Identifier: GPL-3.0-or-later
"""The sequence path through the keys, built from plain data (no bpy calls: it runs in the worker thread):
core.VolumeSequence (or the piecewise-linear baseline), Mode Auto's choice, and the last sequence
kept for a redo."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .common import import_core, pair_key, volume_mode_available
from .errors import MorphError
from .role_names import name_keys
from .runner import PrecomputeInfo, Work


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


def auto_mode(keys: np.ndarray, faces: np.ndarray) -> tuple[str, str]:
    """(mode, why) for Mode Auto before tetrahedralising, by the rule that Morph Meshes uses
    (:func:`core.volume.mode_choice.first_choice`) on the first key."""
    from ..core.volume.mesh_checks import edge_topology
    from ..core.volume.mode_choice import first_choice, hole_fraction
    choice = first_choice(edge_topology(faces, len(keys[0])), hole_fraction(keys[0], faces),
                          volume_mode_available())
    return choice.mode.upper(), choice.reason


def build_auto(work: SequenceWork, progress):
    """build_sequence(); for Mode Auto also the report line saying which mode was used and why:
    Volume falls back to Surface when the tetrahedralisation fails or leaves more than
    1% of the surface vertices far outside its tet mesh (a thin part it dropped; the rule of
    :func:`core.volume.mode_choice.outside_reason`)."""
    if work.auto_reason is None:
        return build_sequence(work, progress), []
    reason = work.auto_reason
    if work.mode == 'VOLUME':
        try:
            path, info = build_sequence(work, progress)
        except MorphError as exc:
            reason = f"Volume mode failed ({exc.__cause__ or exc})"
        else:
            from ..core.volume.mode_choice import outside_reason
            misfit = outside_reason(int(path.embedding.clamped.sum()), work.keys.shape[1])
            if misfit is None:
                return (path, info), [('INFO', f"Auto mode used Volume mode: {reason}")]
            reason = misfit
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
        raise MorphError(f"Cannot morph this sequence: {name_keys(str(exc), work.names)}{hint}") from exc
    _LAST.clear()
    if work.use_cache:
        _LAST[key] = seq
    return seq, info
