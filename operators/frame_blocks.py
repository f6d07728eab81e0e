# SPDX-License-Identifier: GPL-3.0-or-later
"""How many frames to evaluate in one call: as many as fit a memory budget.

Each frame of a block is kept until the block is returned, and the engine overlaps one frame's
right-hand side with the previous frame's solve only inside a call: blocks should be long enough for
that, and short enough that their frames stay within :data:`BLOCK_BUDGET`. Blocks are sized from
the vertex count; small meshes get blocks of :data:`MAX_BLOCK`.
"""
from __future__ import annotations

import numpy as np

from .heap import release_free_memory

MAX_BLOCK = 32
BLOCK_BUDGET = 96 << 20
#: Peak bytes per surface vertex and frame in one block (measured at 126k vertices: Surface mode
#: ~24, its frames holding the surface only; Volume mode ~72, the tet frames and the embedding's
#: product; with a margin: 7 frames per block at 126k vertices).
BYTES_PER_VERTEX_FRAME = 100


def frame_block(n_vertices: int) -> int:
    """Frames per evaluation call for a morph of ``n_vertices`` surface vertices."""
    return max(1, min(MAX_BLOCK, BLOCK_BUDGET // max(1, BYTES_PER_VERTEX_FRAME * n_vertices)))


class BlockedFrames:
    """A morph whose ``frames(ts)`` evaluates at most :func:`frame_block` frames per call of the
    wrapped morph's, into one (k, n, d) array: callers that ask for many frames at once (the
    in-between placement, the deviation check) stay within the memory budget too. Same numbers."""

    def __init__(self, morph, n_vertices: int):
        self.morph = morph
        self.step = frame_block(n_vertices)

    def __call__(self, t) -> np.ndarray:
        return self.morph(t)

    def frames(self, ts) -> np.ndarray:
        ts = np.asarray(ts, dtype=np.float64).ravel()
        if len(ts) <= self.step:
            return self.morph.frames(ts)
        first = np.asarray(self.morph.frames(ts[:self.step]), dtype=np.float64)
        out = np.empty((len(ts),) + first.shape[1:])
        out[:self.step] = first
        del first
        for i in range(self.step, len(ts), self.step):
            out[i:i + self.step] = self.morph.frames(ts[i:i + self.step])
            release_free_memory()  # each block's temporaries leave holes the next, larger arrays do not fit
        return out
