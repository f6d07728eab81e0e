"""Frames are evaluated in blocks sized to a memory budget: big meshes in small blocks, small
meshes in blocks of 32, and the blocks together are exactly the frames."""
import sys

import numpy as np


def test_block_size_follows_the_mesh_size(blender):
    fb = sys.modules[f"{blender.module.__name__}.operators.frame_blocks"]
    assert fb.frame_block(500) == fb.MAX_BLOCK
    assert 1 <= fb.frame_block(126_000) <= 3
    assert fb.frame_block(10_000_000) == 1
    assert fb.BYTES_PER_VERTEX_FRAME * 126_000 * fb.frame_block(126_000) <= fb.BLOCK_BUDGET


def test_evaluate_blocks_yields_every_frame_once(blender):
    runner = sys.modules[f"{blender.module.__name__}.operators.runner"]
    fb = sys.modules[f"{blender.module.__name__}.operators.frame_blocks"]

    class Morph:
        def __init__(self, n):
            self.base = np.random.default_rng(0).normal(size=(n, 3))
            self.calls = []

        def frames(self, ts):
            self.calls.append(len(ts))
            return np.asarray(ts)[:, None, None] * self.base[None]
    ts = np.linspace(-0.5, 1.5, 23)
    for n in (100, 200_000):
        m = Morph(n)
        out = np.concatenate(list(runner.evaluate_blocks(m, ts, lambda f, msg: None, lambda: False)))
        np.testing.assert_array_equal(out, ts[:, None, None] * m.base[None])
        step = fb.frame_block(n)
        assert m.calls[0] == 1 and all(c == step for c in m.calls[1:-1]) and sum(m.calls) == len(ts)
