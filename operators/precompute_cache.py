# SPDX-License-Identifier: GPL-3.0-or-later
"""The precompute cache, bounded: morphs kept in memory and as ``.npz`` files, by size, least
recently used first.

Re-baking a pair (other frame settings, small target edits) reuses the tetrahedralisation and the
factorisation. Each edit makes a new entry, so both stores are bounded by the preferences' limits
(:data:`DEFAULT_MEMORY_MB`, :data:`DEFAULT_DISK_MB`); the least recently used entries go first. An
entry larger than the memory limit is not kept in memory (its file still is). Thread-safe: the
worker thread reads and fills the cache while the preferences may show its size.
"""
from __future__ import annotations

import os
import re
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

DEFAULT_MEMORY_MB = 512
DEFAULT_DISK_MB = 256
MB = 1 << 20

#: Precompute files: "<source>__<target>__<16 hex key>.npz" (morph_meshes.precompute_cache_path).
FILE_PATTERN = re.compile(r".+__.+__[0-9a-f]{16}\.npz$")

#: Bytes per unknown of a Cholesky factor whose size cannot be read (cholespy), measured from the
#: process' memory growth on Surface-mode morphs of 10k-60k vertices.
CHOLESKY_BYTES_PER_ROW = 700


@dataclass
class Limits:
    memory_bytes: int = DEFAULT_MEMORY_MB * MB
    disk_bytes: int = DEFAULT_DISK_MB * MB


_lock = threading.Lock()
_memory: "OrderedDict[str, tuple[object, int]]" = OrderedDict()  # key -> (morph, bytes)
limits = Limits()


def set_limits(memory_mb: float, disk_mb: float) -> None:
    """Apply the limits (and evict what no longer fits in memory)."""
    limits.memory_bytes, limits.disk_bytes = int(memory_mb * MB), int(disk_mb * MB)
    with _lock:
        _evict_memory()


def apply_preferences(prefs) -> None:
    """The limits of the add-on preferences (None: the defaults)."""
    if prefs is None:
        set_limits(DEFAULT_MEMORY_MB, DEFAULT_DISK_MB)
    else:
        set_limits(prefs.memory_cache_mb, prefs.disk_cache_mb)


# ------------------------------------------------------------------------------------------------
# size of a morph
# ------------------------------------------------------------------------------------------------

def footprint(obj, _seen=None) -> int:
    """Approximate bytes held by ``obj``: its numpy arrays and sparse matrices, followed through
    the attributes of the add-on's own objects, lists, tuples and dicts; a sparse factorisation
    counts its factor (SuperLU: L and U; cholespy: :data:`CHOLESKY_BYTES_PER_ROW` per unknown)."""
    seen = set() if _seen is None else _seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return obj.nbytes if obj.base is None or id(obj.base) not in seen else 0
    if sp.issparse(obj):
        return sum(footprint(getattr(obj, name), seen) for name in ("data", "indices", "indptr", "row", "col")
                   if hasattr(obj, name))
    if isinstance(obj, (list, tuple)):
        return sum(footprint(x, seen) for x in obj)
    if isinstance(obj, dict):
        return sum(footprint(x, seen) for x in obj.values())
    kind = type(obj).__name__
    if kind == "SuperLU":
        return 12 * (obj.L.nnz + obj.U.nnz)
    if kind == "SPDFactor" and hasattr(obj, "_chol"):
        return footprint(obj.__dict__, seen) + CHOLESKY_BYTES_PER_ROW * obj.shape[0]
    module = type(obj).__module__ or ""
    if hasattr(obj, "__dict__") and (".core." in module or module.startswith("core.")):
        return footprint(obj.__dict__, seen)
    return 0


# ------------------------------------------------------------------------------------------------
# memory
# ------------------------------------------------------------------------------------------------

def _evict_memory() -> None:
    total = sum(size for _, size in _memory.values())
    while _memory and total > limits.memory_bytes:
        _, (_, size) = _memory.popitem(last=False)
        total -= size


def memory_get(key: str):
    with _lock:
        entry = _memory.get(key)
        if entry is None:
            return None
        _memory.move_to_end(key)
        return entry[0]


def memory_put(key: str, morph) -> None:
    size = footprint(morph)
    with _lock:
        _memory.pop(key, None)
        if size <= limits.memory_bytes:
            _memory[key] = (morph, size)
            _evict_memory()


#: Peak bytes per vertex + triangle of building a Surface-mode morph: its temporaries and its factor
#: (measured +446 MB, 1236 per element, for a 126k-vertex Suzanne; what stays, as :func:`footprint`
#: counts it, is about half: 596-623). Volume mode is smaller: its tet mesh does not grow with the
#: surface.
BYTES_PER_ELEMENT = 1300


def make_room(n_vertices: int, n_faces: int) -> None:
    """Before a morph of this size is built: evict the least recently used entries so that it
    fits beside the rest, instead of holding both the old and the new entries at the peak."""
    need = BYTES_PER_ELEMENT * (n_vertices + n_faces)
    with _lock:
        total = sum(size for _, size in _memory.values())
        while _memory and total + need > limits.memory_bytes:
            _, (_, size) = _memory.popitem(last=False)
            total -= size


def memory_usage() -> tuple[int, int]:
    """(entries, bytes) held in memory."""
    with _lock:
        return len(_memory), sum(size for _, size in _memory.values())


def clear_memory() -> None:
    with _lock:
        _memory.clear()


# ------------------------------------------------------------------------------------------------
# disk
# ------------------------------------------------------------------------------------------------

def cache_files(folder: str) -> list[os.DirEntry]:
    """The precompute files in ``folder`` (point caches and other files are never touched)."""
    try:
        with os.scandir(folder) as it:
            return [e for e in it if e.is_file() and FILE_PATTERN.match(e.name)]
    except OSError:
        return []


def touch(path: str) -> None:
    """Mark a file as just used (its modification time orders the eviction)."""
    try:
        os.utime(path)
    except OSError:
        pass


def prune_disk(folder: str, keep: str = "") -> list[str]:
    """Delete the least recently used precompute files of ``folder`` until the rest fit the disk
    limit; ``keep`` (the file just written) is never deleted. Returns the deleted paths."""
    entries = sorted(cache_files(folder), key=lambda e: e.stat().st_mtime)
    total = sum(e.stat().st_size for e in entries)
    removed = []
    for e in entries:
        if total <= limits.disk_bytes:
            break
        if keep and os.path.abspath(e.path) == os.path.abspath(keep):
            continue
        try:
            size = e.stat().st_size
            os.remove(e.path)
        except OSError:
            continue
        total -= size
        removed.append(e.path)
    return removed


def disk_usage(folder: str) -> tuple[int, int]:
    """(files, bytes) of the precompute files in ``folder``."""
    entries = cache_files(folder)
    return len(entries), sum(e.stat().st_size for e in entries)


def clear_disk(folder: str) -> int:
    """Delete every precompute file in ``folder``; returns how many."""
    n = 0
    for e in cache_files(folder):
        try:
            os.remove(e.path)
            n += 1
        except OSError:
            pass
    return n
