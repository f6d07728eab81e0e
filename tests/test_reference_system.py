"""The shared least-squares system of one reference shape: energy, factor, gauge, back-substitution."""
import threading

import numpy as np
import pytest

from core.engine import jit
from core.engine.affine import rotation_2d
from core.engine.frame_blocks import (
    FrameSchedule,
    concurrent_frames,
    frames_in_blocks,
    looped_frames,
    overlapped_frames,
)
from core.engine.primitives import triangle_grid
from core.engine.reference_system import Placement, ReferenceEnergy, ReferenceSystem, maps_from_factors


def _grid():
    p, t = triangle_grid(7, 4, 3.0, 1.5)
    return p, t


def test_rigid_maps_give_the_rotated_reference_at_its_placement():
    """Maps A_f = R for every simplex: E = 0 at V = R P (eq. 8), placed by the requested centroid."""
    p, t = _grid()
    system = ReferenceSystem(ReferenceEnergy.from_shape(p, t))
    r = rotation_2d(np.array([0.7]))[0]
    target = p @ r.T + [2.0, -1.0]
    maps_t = np.repeat(r.T[None], len(t), axis=0)  # rows of M: A_f^T
    b = system.energy.rhs(maps_t)[system.free]
    v = system.positions(b, [Placement(system.centroids(target))])[0]
    assert np.abs(v - target).max() < 1e-10


def test_anchor_and_centroids_place_each_component():
    """Two separate strips: the anchor's strip by the anchor vertex, the other by its centroid."""
    p, t = _grid()
    p2, t2 = p + [10.0, 0.0], t + len(p)
    pts, tris = np.vstack([p, p2]), np.vstack([t, t2])
    system = ReferenceSystem(ReferenceEnergy.from_shape(pts, tris), anchor=3)
    assert system.ncomp == 2
    x = system.solve(system.energy.rhs(np.repeat(np.eye(2)[None], len(tris), axis=0))[system.free])
    goal = system.centroids(pts) + [[0.0, 0.0], [1.0, 2.0]]
    placed = system.place(x, Placement(goal, anchor=np.array([5.0, 5.0])))
    np.testing.assert_allclose(placed[3], [5.0, 5.0], atol=1e-12)
    np.testing.assert_allclose(placed[len(p):] - pts[len(p):], np.tile([1.0, 2.0], (len(p2), 1)), atol=1e-10)
    np.testing.assert_allclose(placed[: len(p)] - pts[: len(p)], np.tile(placed[3] - pts[3], (len(p), 1)), atol=1e-10)


def test_right_hand_side_from_factors_equals_the_one_from_maps():
    p, t = _grid()
    energy = ReferenceEnergy.from_shape(p, t, weighting="uniform")
    rng = np.random.default_rng(1)
    angles = rng.uniform(-3, 3, len(t))
    s = rng.uniform(0.5, 1.5, (len(t), 2, 2))
    s = 0.5 * (s + np.swapaxes(s, 1, 2))
    expected = energy.rhs(np.swapaxes(maps_from_factors(angles, s), 1, 2))
    np.testing.assert_allclose(energy.rhs_from_factors(angles, s, compiled=False), expected, atol=1e-12)


def test_unknown_weighting_is_a_clear_error():
    p, t = _grid()
    with pytest.raises(ValueError, match="weighting must be one of"):
        ReferenceEnergy.from_shape(p, t, weighting="cotan")


@pytest.mark.parametrize("widest", (1, 4))
def test_frame_blocks_fill_every_frame_and_decide_a_width(widest):
    calls = []

    def solve_block(chunk):
        calls.append(len(chunk))
        return np.asarray(chunk)[:, None, None] * np.ones((1, 3, 2))

    ts = np.linspace(0, 1, 11)
    out = np.empty((len(ts), 3, 2))
    width = frames_in_blocks(ts, solve_block, out, widest)
    np.testing.assert_array_equal(out[:, 0, 0], ts)
    assert sum(calls) == len(ts) and max(calls) <= widest
    assert 1 <= width <= widest
    calls.clear()
    assert frames_in_blocks(ts, solve_block, out, widest, width) == width and set(calls) <= {width, len(ts) % width}
    assert frames_in_blocks(ts[:1], solve_block, out[:1], 4) is None  # too few frames to decide


def test_overlapped_frames_pair_every_right_hand_side_with_its_frame():
    """Frame i gets finish(rhs(t_i), t_i), in order, whatever thread built the right-hand side."""
    ts = np.linspace(-0.5, 1.5, 7)
    out = np.empty((len(ts), 2, 1))

    def finish(b, chunk, row):
        assert len(chunk) == 1
        row[0] = b + chunk[0]

    overlapped_frames(ts, lambda t: np.array([[t], [2.0 * t]]), finish, out)
    np.testing.assert_array_equal(out[:, :, 0], np.column_stack([2.0 * ts, 3.0 * ts]))


def test_overlapped_frames_pass_on_an_error_of_the_worker():
    def rhs(t):
        if t > 0.5:
            raise ValueError("bad frame")
        return np.zeros((1, 1))

    with pytest.raises(ValueError, match="bad frame"):
        overlapped_frames(np.array([0.0, 1.0]), rhs, lambda b, chunk, row: None, np.empty((2, 1, 1)))
    with pytest.raises(ValueError, match="one by one"):
        overlapped_frames(np.array([0.0, 1.0]), rhs, lambda b, chunk, row: None, np.empty((2, 1, 1)), width=2)


@pytest.mark.parametrize("anchor, ncomp", [(None, 3), (3, 3), (None, 1), (3, 1)])
def test_compiled_gauge_agrees_with_numpy(monkeypatch, anchor, ncomp):
    if not jit.available():
        pytest.skip("numba is not installed")
    p, t = _grid()
    pts = np.vstack([p, p + [10.0, 0.0], p * 0.5 + [0.0, 8.0]][:ncomp])
    tris = np.vstack([t, t + len(p), t + 2 * len(p)][:ncomp])
    rng = np.random.default_rng(3)
    x = rng.normal(size=(len(pts), 2))
    goal = Placement(np.array([[0.0, 1.0], [5.0, 5.0], [-2.0, 3.0]][:ncomp]), anchor=np.array([7.0, -1.0]))
    placed = {}
    for compiled in (False, True):
        monkeypatch.setattr(jit, "worth_compiling", lambda size, threshold=None, c=compiled: c)
        system = ReferenceSystem(ReferenceEnergy.from_shape(pts, tris), anchor=anchor)
        assert (system._gauge is not None and system._gauge.compiled) == compiled
        placed[compiled] = system.place(x.copy(), goal)
    np.testing.assert_allclose(placed[True], placed[False], rtol=0, atol=1e-12)
    for c in range(ncomp):
        if anchor is not None and c == system.labels[anchor]:
            np.testing.assert_allclose(placed[True][anchor], goal.anchor, atol=1e-12)
        else:
            np.testing.assert_allclose(system.centroids(placed[True])[c], goal.centroids[c], atol=1e-12)


def _chunk_finish(rows=2):
    """A finish for the frame-schedule functions: each frame i of a chunk gets its right-hand
    side's columns i d .. (i + 1) d plus its t; records the chunk lengths and threads."""
    seen = {"widths": [], "threads": set()}
    lock = threading.Lock()

    def finish(b, chunk, place):
        with lock:
            seen["widths"].append(len(chunk))
            seen["threads"].add(threading.get_ident())
        assert b.shape == (rows, len(chunk)) and place.shape[0] == len(chunk)
        for i, t in enumerate(chunk):
            place[i, :, 0] = b[:, i] + t

    return finish, seen


@pytest.mark.parametrize("width", [1, 2, 3])
def test_concurrent_frames_pair_every_right_hand_side_with_its_frame(width):
    """Whole chunks of frames in two threads: frame i still gets rhs(t_i) + t_i in its own row,
    and both workers really ran (a chunk waits until the other thread has started one)."""
    ts = np.linspace(-0.5, 1.5, 9)
    out = np.full((len(ts), 2, 1), np.nan)
    record, seen = _chunk_finish()
    second = threading.Event()

    def finish(b, chunk, place):
        record(b, chunk, place)
        if len(seen["threads"]) == 2:
            second.set()
        assert second.wait(10), "the frames were not computed in two threads"

    concurrent_frames(ts, lambda t: np.array([[t], [2.0 * t]]), finish, out, width)
    np.testing.assert_array_equal(out[:, :, 0], np.column_stack([2.0 * ts, 3.0 * ts]))
    widths = [width] * (9 // width) + ([9 % width] if 9 % width else [])
    assert len(seen["threads"]) == 2 and sorted(seen["widths"]) == sorted(widths)


def test_concurrent_frames_pass_on_an_error_of_a_worker():
    def finish(b, chunk, row):
        if chunk[0] > 0.5:
            raise ValueError("bad frame")

    with pytest.raises(ValueError, match="bad frame"):
        concurrent_frames(np.array([0.0, 1.0]), lambda t: np.zeros((1, 1)), finish, np.empty((2, 1, 1)))


def test_looped_frames_in_chunks_stack_the_right_hand_sides():
    ts = np.linspace(0.0, 1.0, 7)
    out = np.full((len(ts), 2, 1), np.nan)
    finish, seen = _chunk_finish()
    looped_frames(ts, lambda t: np.array([[t], [2.0 * t]]), finish, out, 2)
    np.testing.assert_array_equal(out[:, :, 0], np.column_stack([2.0 * ts, 3.0 * ts]))
    assert seen["widths"] == [2, 2, 2, 1]


@pytest.mark.parametrize("concurrent", [False, True])
def test_frame_schedule_measures_over_calls_then_keeps_its_choice(concurrent, monkeypatch):
    """The trials (23 frames with concurrency, 11 without) may span calls; every frame is filled
    right on the way; once decided, the choice stays, and only a clear win beats the loop."""
    from core.engine import frame_blocks

    schedule = FrameSchedule(concurrent)
    finish, seen = _chunk_finish(rows=1)
    ts = np.linspace(0.0, 1.0, 5)
    for call in range(9):
        out = np.full((len(ts), 1, 1), np.nan)
        schedule.run(ts + call, lambda t: np.array([[3.0 * t]]), finish, out)
        np.testing.assert_array_equal(out[:, 0, 0], 4.0 * (ts + call))
    assert schedule.choice in frame_blocks.WAYS and not schedule.trials
    free = schedule.cost["overlapped"] < frame_blocks.BUSY * schedule.cost["loop"]  # the second core was free
    tried = {"warm-up", "loop", "overlapped", "pairs", "loop again"}
    assert set(schedule.cost) == tried | ({"concurrent", "concurrent pairs"} if concurrent and free else set())
    assert schedule.width == frame_blocks.WAYS[schedule.choice][1]
    # overlapped frames clearly dearer than the loop: the concurrent ways are not tried
    measured = {"warm-up": 9.0, "loop": 1.0, "pairs": 1.0}
    assert [t for t, _, _ in FrameSchedule(concurrent, cost=dict(measured, overlapped=1.3)).trials] == ["loop again"]
    assert [t for t, _, _ in FrameSchedule(concurrent, cost=dict(measured, overlapped=1.1)).trials] == (
        ["concurrent", "concurrent pairs"] if concurrent else []) + ["loop again"]
    # a way 5% cheaper than the loop does not win; the loop counts its cheaper run
    done = dict(measured, overlapped=1.3, **{"loop again": 1.0, "concurrent": 1.0, "concurrent pairs": 1.0})
    for pairs, loop_again, choice in ((0.95, 1.0, "loop"), (0.5, 1.0, "pairs"), (0.85, 0.9, "loop")):
        decided = FrameSchedule(concurrent, cost=dict(done, pairs=pairs, **{"loop again": loop_again}))
        decided.run(ts[:1], lambda t: np.array([[3.0 * t]]), finish, np.empty((1, 1, 1)))
        assert decided.choice == choice and decided.width == frame_blocks.WAYS[choice][1]
    # too few frames for the next trial: looped, still undecided (after the warm-up frame)
    fresh = FrameSchedule(concurrent)
    fresh.run(ts[:2], lambda t: np.array([[t]]), finish, np.empty((2, 1, 1)))
    assert fresh.choice is None and set(fresh.cost) == {"warm-up"}


class _Clock:
    """A stand-in for time.perf_counter that only a finish advances: frames of chunks of two
    cost `pair` each, single frames `single` (deterministic costs for the schedule's decisions)."""

    def __init__(self, single, pair):
        self.now, self.single, self.pair = 0.0, single, pair

    def perf_counter(self):
        return self.now

    def finish(self, record):
        def finish(b, chunk, place):
            self.now += len(chunk) * (self.pair if len(chunk) == 2 else self.single)
            record(b, chunk, place)

        return finish


def _frames_by(schedule, clock, n):
    """Run the schedule over n frames with the clock's costs: the chunk widths it used."""
    record, seen = _chunk_finish(rows=1)
    ts = np.linspace(0.0, 1.0, n)
    out = np.full((n, 1, 1), np.nan)
    schedule.run(ts, lambda t: np.array([[3.0 * t]]), clock.finish(record), out)
    np.testing.assert_array_equal(out[:, 0, 0], 4.0 * ts)
    return seen["widths"]


def test_frame_schedule_stops_a_losing_trial_after_its_first_half(monkeypatch):
    """Pairs three times dearer than single frames: their trial stops after one chunk of two
    frames (not four), the loop is chosen, and every frame is still filled."""
    from core.engine import frame_blocks

    clock = _Clock(single=1.0, pair=3.0)
    monkeypatch.setattr(frame_blocks, "time", clock)
    schedule = FrameSchedule(False)
    widths = _frames_by(schedule, clock, 20)
    assert widths.count(2) == 1 and sum(widths) == 20
    assert schedule.cost["pairs"] == 3.0 > frame_blocks.ABANDON * schedule.cost["loop"]
    assert schedule.choice == "loop"


def test_frame_schedule_keeps_a_choice_only_while_it_beats_the_loop(monkeypatch):
    """A choice of pairs from trials whose pairs looked cheap: measured dearer than the loop in
    its first check, the loop is measured again and becomes the choice if clearly cheaper;
    cheaper, or the loop not clearly cheaper when measured again, it stays."""
    from core.engine import frame_blocks

    trials = {"warm-up": 1.0, "loop": 1.0, "overlapped": 1.0, "pairs": 0.5, "loop again": 1.0}
    clock = _Clock(single=1.0, pair=1.5)
    monkeypatch.setattr(frame_blocks, "time", clock)
    misled = FrameSchedule(False, choice="pairs", cost=dict(trials))
    widths = _frames_by(misled, clock, 20)
    first = frame_blocks.CHECK_FIRST
    assert widths == [2] * (first // 2) + [1] * (20 - first)
    assert misled.choice == "loop" and misled.cost["loop check"] == 1.0
    clock.pair = 0.5
    kept = FrameSchedule(False, choice="pairs", cost=dict(trials))
    assert _frames_by(kept, clock, 20) == [2] * 10 and kept.choice == "pairs" and "loop check" not in kept.cost
    clock.pair = 1.5  # the loop measured again, no cheaper now: the choice stays
    clock.single = 2.0
    slower = FrameSchedule(False, choice="pairs", cost=dict(trials))
    assert _frames_by(slower, clock, 20) == [2] * (first // 2) + [1] * frame_blocks.RECHECK + [2] * 5
    assert slower.choice == "pairs" and slower.cost["loop check"] == 2.0
    clock.single, clock.pair = 1.0, 1.05  # the loop measured again only 5% cheaper: not clearly, the choice stays
    close = FrameSchedule(False, choice="pairs", cost=dict(trials))
    assert _frames_by(close, clock, 20) == [2] * (first // 2) + [1] * frame_blocks.RECHECK + [2] * 5
    assert close.choice == "pairs" and close.cost["loop check"] == 1.0 > frame_blocks.CLEARLY * 1.05


def test_compiled_assembly_of_h_equals_scipys(monkeypatch):
    """H (eq. 9) assembled by the compiled pass: the same matrix, sorted CSC, on triangles and tets."""
    if not jit.available():
        pytest.skip("numba is not installed")
    from core.engine.primitives import tetra_box

    p2, t2 = _grid()
    for p, t in ((p2, t2), tetra_box(4, 3, 3)):
        mats = {}
        for compiled in (False, True):
            monkeypatch.setattr(jit, "worth_compiling", lambda size, threshold=None, c=compiled: c)
            mats[compiled] = ReferenceEnergy.from_shape(p, t).h
        assert mats[True].has_sorted_indices and mats[True].nnz == mats[False].nnz
        assert abs(mats[True] - mats[False]).max() < 1e-14 * abs(mats[False]).max()
