# SPDX-License-Identifier: GPL-3.0-or-later
"""Give the memory freed by the numerics back to the system between the steps of a bake.

The precompute and the frame evaluation allocate and free hundreds of MB of arrays. glibc's malloc
keeps freed blocks of its heaps (above its adaptive mmap threshold, arrays of up to 32 MB land
there) for reuse; fragmented, they cannot serve the next step's larger arrays, so the process grows
by the sum of the steps instead of their maximum. ``malloc_trim`` returns the free pages of every
heap. Elsewhere (macOS, Windows, musl) this is a no-op: their allocators return large blocks
themselves.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import sys

_TRIM = None


def _malloc_trim():
    global _TRIM
    if _TRIM is None:
        _TRIM = False
        if sys.platform.startswith("linux"):
            try:
                _TRIM = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").malloc_trim
            except (OSError, AttributeError):  # not glibc
                pass
    return _TRIM


def release_free_memory() -> None:
    """Return the allocator's free heap pages to the system (glibc ``malloc_trim(0)``)."""
    trim = _malloc_trim()
    if trim:
        trim(0)
