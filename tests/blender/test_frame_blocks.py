"""Frames are evaluated in blocks sized to a memory budget: big meshes in small blocks, small
meshes in blocks of 32, and the blocks together are exactly the frames."""
import sys

import numpy as np


def test_block_size_follows_the_mesh_size(blender):
    fb = sys.modules[f"{blender.module.__name__}.operators.frame_blocks"]
    assert fb.frame_block(500) == fb.MAX_BLOCK
    assert 4 <= fb.frame_block(126_000) < fb.MAX_BLOCK  # long enough to overlap right-hand sides and solves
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


def test_point_cache_check_reuses_the_streamed_frames_and_measures_the_same(blender):
    runner = sys.modules[f"{blender.module.__name__}.operators.runner"]
    core = sys.modules[f"{blender.module.__name__}.core"]

    class Arc:  # points turning about z: the midpoints are off the chords
        base = np.random.default_rng(2).normal(size=(50, 3))

        def __init__(self):
            self.evaluated = 0

        def frames(self, ts):
            self.evaluated += len(ts)
            c, s = np.cos(2.0 * np.asarray(ts)), np.sin(2.0 * np.asarray(ts))
            rot = np.zeros((len(ts), 3, 3))
            rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
            return np.einsum("kij,nj->kni", rot, self.base)
    ts = np.linspace(0.0, 1.0, 40)
    path = Arc()
    pick = core.measured_intervals(len(ts), runner.MEASURED_CACHE_INTERVALS)
    kept = runner.KeptFrames(np.union1d(pick, pick + 1))
    streamed = [kept.keep(b) for b in runner.evaluate_blocks(path, ts, lambda f, msg: None, lambda: False)]
    np.testing.assert_array_equal(np.concatenate(streamed), path.frames(ts))  # passed on unchanged
    path.evaluated = 0
    reused = core.measure_midpoints(path, ts, diagonal=1.0, max_measured=runner.MEASURED_CACHE_INTERVALS, shapes=kept)
    assert path.evaluated == len(pick)  # only the midpoints
    again = core.measure_midpoints(path, ts, diagonal=1.0, max_measured=runner.MEASURED_CACHE_INTERVALS)
    assert path.evaluated == 4 * len(pick) and reused == again and reused[0] > 0


def test_blocked_frames_asks_for_budget_sized_blocks_and_returns_every_frame(blender):
    fb = sys.modules[f"{blender.module.__name__}.operators.frame_blocks"]

    class Morph:
        def __init__(self, n):
            self.base = np.random.default_rng(1).normal(size=(n, 3))
            self.calls = []

        def __call__(self, t):
            return t * self.base

        def frames(self, ts):
            self.calls.append(len(ts))
            return np.asarray(ts)[:, None, None] * self.base[None]
    ts = np.linspace(-0.25, 1.25, 17)
    for n in (100, 200_000):
        m = Morph(n)
        blocked = fb.BlockedFrames(m, n)
        np.testing.assert_array_equal(blocked.frames(ts), ts[:, None, None] * m.base[None])
        assert max(m.calls) == min(fb.frame_block(n), len(ts)) and sum(m.calls) == len(ts)
        np.testing.assert_array_equal(blocked(0.5), 0.5 * m.base)


def test_release_free_memory_gives_freed_heap_pages_back(blender):
    heap = sys.modules[f"{blender.module.__name__}.operators.heap"]
    if not sys.platform.startswith("linux"):
        heap.release_free_memory()  # a no-op elsewhere
        return

    def rss_kb():
        with open("/proc/self/status") as f:
            return next(int(line.split()[1]) for line in f if line.startswith("VmRSS"))
    # a freed 16 MB array raises glibc's adaptive mmap threshold above 1 MB: the 1 MB arrays then
    # come from the heap, and every other one freed leaves holes that only a trim returns
    np.ones(2 << 20)
    arrays = [np.ones(1 << 17) for _ in range(300)]
    keep = arrays[1::2]
    del arrays
    before = rss_kb()
    heap.release_free_memory()
    assert rss_kb() < before - 100_000, "trimming should return most of the 150 MB freed"
    assert len(keep) == 150
