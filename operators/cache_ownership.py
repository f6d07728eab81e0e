# SPDX-License-Identifier: GPL-3.0-or-later
"""Point caches this add-on owns: a file is only ever written if this add-on wrote it for this object.

Every point-cache bake has a unique id: it is part of the file name (``<object>_<id>.pc2``) and
recorded on the new object (``obj["arap_morph_cache"]``), so two .blend files, or two objects of
one .blend, never share an automatic cache file. A file may be written when it does not exist, or
when it carries the id of the run being repeated (the redo panel re-runs a bake with its id) and no
object in this .blend plays it any more. Any other existing file is left alone: the run takes a new
id instead.
"""
from __future__ import annotations

import os
import uuid

import bpy

#: Custom property of a baked object: {"id": the run's id, "file": the cache file as first written}.
RECORD = "arap_morph_cache"


def new_cache_id() -> str:
    return uuid.uuid4().hex[:8]


def norm(path: str) -> str:
    return os.path.normcase(os.path.realpath(os.path.abspath(path)))


def players(path: str) -> list:
    """The objects of this .blend whose Mesh Cache modifiers play ``path``."""
    key = norm(path)
    return [ob for ob in bpy.data.objects for mod in ob.modifiers
            if mod.type == 'MESH_CACHE' and mod.filepath
            and norm(bpy.path.abspath(mod.filepath, library=ob.library)) == key]


def may_write(path: str, cache_id: str) -> bool:
    """True when writing ``path`` destroys nothing: it does not exist, or it is the file of the run
    ``cache_id`` (its name carries the id) and nothing in this .blend plays it any more."""
    if not os.path.lexists(path):
        return True
    stem = os.path.splitext(os.path.basename(path))[0]
    return bool(cache_id) and stem.endswith(f"_{cache_id}") and not players(path)


def owned_cache_path(folder: str, stem: str, cache_id: str) -> tuple[str, str]:
    """(path, id): ``folder/<stem>_<id>.pc2`` for ``cache_id`` when that may be written, else for a
    fresh id."""
    cache_id = cache_id or new_cache_id()
    while True:
        path = os.path.join(folder, f"{stem}_{cache_id}.pc2")
        if may_write(path, cache_id):
            return path, cache_id
        cache_id = new_cache_id()


def claim(obj, path: str, cache_id: str) -> None:
    """Record on ``obj`` that its cache file was written by this add-on for it."""
    obj[RECORD] = {"id": cache_id, "file": os.path.basename(path)}


def owned_id(obj) -> str:
    """The cache id recorded on ``obj`` ("" when this add-on wrote no cache for it)."""
    record = obj.get(RECORD)
    return str(record["id"]) if record is not None else ""
