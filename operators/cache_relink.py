# SPDX-License-Identifier: GPL-3.0-or-later
"""Point caches of an unsaved .blend move next to it when it is saved.

While a .blend is unsaved its caches go to the cache folder (see ``common.cache_directory``). When
it is saved, each cache that this add-on wrote there for an object of the file (its name carries
the object's cache id, :mod:`.cache_ownership`) is placed next to the .blend and the Mesh Cache
modifier is relinked to ``//<name>``:

- ``save_pre`` puts the file next to the .blend (a hard link, or a copy on another drive; an
  existing file there is never replaced) and relinks the modifier, so the saved .blend plays it;
- ``save_post`` removes the cache-folder copy once the .blend is really saved under that name; after
  *Save Copy* (the open file keeps its name) it relinks the modifiers back instead.

Both handlers are persistent (they stay registered when another file is loaded).
"""
from __future__ import annotations

import os
import shutil
from dataclasses import dataclass

import bpy
from bpy.app.handlers import persistent

from .cache_ownership import norm, owned_id
from .common import precompute_directory


@dataclass
class Relinked:
    object_name: str
    modifier_name: str
    old_path: str       # the modifier's path before the save (absolute: the file was unsaved)
    source: str         # the cache in the cache folder
    placed: str         # the file next to the .blend


_pending: list[Relinked] = []


def _place(source: str, folder: str) -> str:
    """``source`` next to the .blend, under its own name unless another file already has it."""
    stem, ext = os.path.splitext(os.path.basename(source))
    dest, i = os.path.join(folder, stem + ext), 1
    while os.path.lexists(dest):
        if os.path.samefile(dest, source):
            return dest
        dest, i = os.path.join(folder, f"{stem}_{i:03d}{ext}"), i + 1
    try:
        os.link(source, dest)
    except OSError:  # another file system: copy under a temporary name, then rename
        partial = dest + ".partial"
        shutil.copyfile(source, partial)
        os.replace(partial, dest)
    return dest


def movable_caches(cache_folder: str):
    """(object, modifier, absolute path) of the caches in ``cache_folder`` owned by their object."""
    folder = norm(cache_folder)
    for ob in bpy.data.objects:
        cache_id = owned_id(ob) if ob.library is None else ""
        if not cache_id:
            continue
        for mod in ob.modifiers:
            if mod.type != 'MESH_CACHE' or not mod.filepath:
                continue
            path = bpy.path.abspath(mod.filepath)
            stem = os.path.splitext(os.path.basename(path))[0]
            if norm(os.path.dirname(path)) == folder and stem.endswith(f"_{cache_id}") and os.path.isfile(path):
                yield ob, mod, path


@persistent
def relink_before_save(filepath, *_args):
    _pending.clear()
    if not filepath:
        return
    folder = os.path.dirname(os.path.abspath(filepath))
    placed: dict[str, str] = {}
    for ob, mod, path in list(movable_caches(precompute_directory(bpy.context))):
        try:
            if path not in placed:
                placed[path] = _place(path, folder)
        except OSError as exc:
            print(f"ARAP Morph: could not place the point cache {path} next to {filepath}: {exc}")
            continue
        _pending.append(Relinked(ob.name, mod.name, mod.filepath, path, placed[path]))
        mod.filepath = "//" + os.path.basename(placed[path])


@persistent
def finish_after_save(filepath, *_args):
    saved_as_open_file = bool(bpy.data.filepath) and norm(bpy.data.filepath) == norm(filepath)
    for item in _pending:
        if saved_as_open_file:
            print(f"ARAP Morph: point cache {item.source} moved next to the .blend: {item.placed}")
            continue
        ob = bpy.data.objects.get(item.object_name)
        mod = ob.modifiers.get(item.modifier_name) if ob is not None else None
        if mod is not None:  # Save Copy: the open file keeps playing the cache folder's file
            mod.filepath = item.old_path
    if saved_as_open_file:
        for source in {item.source for item in _pending}:
            try:
                os.remove(source)
            except OSError:
                pass
    _pending.clear()


def register():
    bpy.app.handlers.save_pre.append(relink_before_save)
    bpy.app.handlers.save_post.append(finish_after_save)


def unregister():
    """Remove the handlers, also those of an earlier load of this module (matched by name)."""
    for handlers in (bpy.app.handlers.save_pre, bpy.app.handlers.save_post):
        for fn in list(handlers):
            if getattr(fn, "__module__", None) == __name__:
                handlers.remove(fn)
