# SPDX-License-Identifier: GPL-3.0-or-later
"""How many frames to evaluate in one call: as many as fit a memory budget.

Evaluating k frames at once builds k copies of the per-simplex maps A(t) and of the solution, so a
block of 32 frames of a 126k-vertex Surface-mode morph adds ~550 MB to the peak. Blocks are sized
from the vertex count so that their temporaries stay within :data:`BLOCK_BUDGET`; small meshes keep
blocks of :data:`MAX_BLOCK` (one multi-column back-substitution for many frames).
"""
MAX_BLOCK = 32
BLOCK_BUDGET = 96 << 20
#: Peak bytes per surface vertex and frame in one block (measured: ~35 MB per frame at 126k
#: vertices in Surface mode, two simplices per vertex; Volume and 2D morphs need less).
BYTES_PER_VERTEX_FRAME = 300


def frame_block(n_vertices: int) -> int:
    """Frames per evaluation call for a morph of ``n_vertices`` surface vertices."""
    return max(1, min(MAX_BLOCK, BLOCK_BUDGET // max(1, BYTES_PER_VERTEX_FRAME * n_vertices)))
