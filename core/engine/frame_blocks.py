"""How many frames share one back-substitution (paper §2.2: H is factored once, each frame is
one right-hand side): measured, because whether solving several right-hand sides per call pays
depends on the factorisation and the machine.

Used by ARAPInterpolator.frames and ARAPSequence.frames. With the compiled right-hand side,
a FrameSchedule picks by measurement among: a plain loop; the next frame's right-hand side built
on the second core while this one is back-substituted (overlapped_frames); frames in pairs, two
right-hand sides solved in one pass over the factor (which streams it from memory once for both);
and, when the factor's solve releases the GIL too (the supernodal factor), two whole frames or
pairs computed at once (concurrent_frames).
"""
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from .core_use import using_second_core

__all__ = ["frames_in_blocks", "looped_frames", "overlapped_frames", "concurrent_frames", "FrameSchedule"]

#: frames in flight at once in concurrent_frames
WORKERS = 2


def frames_in_blocks(ts, solve_block, out, widest, width=None):
    """Fill out[i] = V(ts[i]) with solve_block(chunk) -> (len(chunk), n, d); return the block width.

    width: the frames per call found by an earlier call, or None: measure it on these frames --
    two frames alone, then blocks of 2, 4, ... frames (up to `widest`) for as long as each is
    clearly (>= 20%) cheaper per frame than the best so far. Returns the width found (1: a loop
    of single frames), or None while too few frames came to decide. A block that loses costs at
    most as much as the frames it holds.
    """
    if widest <= 1:
        width = 1
    trial = [1, 1, 2] if width is None else []  # the measurement, extended while blocks win
    start, best, best_width = 0, np.inf, 1
    while start < len(ts):
        w = trial.pop(0) if trial else (width or best_width)
        chunk = ts[start : start + w]
        t0 = time.perf_counter()
        out[start : start + len(chunk)] = solve_block(chunk)
        per_frame = (time.perf_counter() - t0) / len(chunk)
        if width is None and len(chunk) == w:
            if w == 1:
                best = min(best, per_frame)
            elif per_frame < 0.8 * best:  # a block must win clearly: noise must not pick it
                best, best_width = per_frame, w
                if 2 * w <= widest:
                    trial = [2 * w]
            if not trial:
                width = best_width
        start += len(chunk)
    return width


def _stacked(rhs, ts):
    """The right-hand sides of the frames ts side by side (n, len(ts) d): one solver call."""
    if len(ts) == 1:
        return rhs(ts[0])
    first = rhs(ts[0])
    b = np.empty((first.shape[0], len(ts) * first.shape[1]))
    d = first.shape[1]
    b[:, :d] = first
    for i in range(1, len(ts)):
        b[:, i * d : (i + 1) * d] = rhs(ts[i])
    return b


def looped_frames(ts, rhs, finish, out, width=1):
    """Fill out[i] in chunks of `width` frames: finish(b, chunk, out[chunk]) with b their
    right-hand sides rhs(t) side by side (finish writes the chunk's frames)."""
    for i in range(0, len(ts), width):
        chunk = ts[i : i + width]
        finish(_stacked(rhs, chunk), chunk, out[i : i + len(chunk)])


def overlapped_frames(ts, rhs, finish, out, width=1):
    """Fill out[i] by finish(rhs(ts[i]), ts[i : i + 1], out[i : i + 1]) (which writes its frame
    there), building the right-hand side of frame i + 1 in a worker thread while frame i is
    back-substituted and placed (frames one by one: width must be 1).

    The two overlap only if rhs releases the GIL for its work (the compiled pass does, and the
    factor's solve keeps the GIL for its whole call): the worker signals when it has started, so
    that the main thread enters the solve only once the worker is inside the compiled pass.
    Same numbers as a loop of single frames.
    """
    if width != 1:
        raise ValueError("overlapped_frames computes frames one by one")
    if len(ts) == 0:
        return

    def started_rhs(t, started):
        started.set()
        return rhs(t)

    with using_second_core(), ThreadPoolExecutor(1, thread_name_prefix="arap-rhs") as pool:
        pending = pool.submit(rhs, ts[0])
        for i in range(len(ts)):
            b = pending.result()
            if i + 1 < len(ts):
                started = threading.Event()
                pending = pool.submit(started_rhs, ts[i + 1], started)
                started.wait()
            finish(b, ts[i : i + 1], out[i : i + 1])


def concurrent_frames(ts, rhs, finish, out, width=1):
    """Fill out like looped_frames, WORKERS chunks of `width` frames computed at once in worker
    threads, each chunk whole (right-hand sides, solve and placement). Pays only if both rhs and
    the solve in finish release the GIL; finish must be safe to run in two threads at once (its
    own scratch per thread). Same numbers as a loop of single frames."""
    if len(ts) == 0:
        return

    def chunk(i):
        part = ts[i : i + width]
        finish(_stacked(rhs, part), part, out[i : i + len(part)])

    with using_second_core(), ThreadPoolExecutor(WORKERS, thread_name_prefix="arap-frame") as pool:
        for done in [pool.submit(chunk, i) for i in range(0, len(ts), width)]:
            done.result()  # re-raises a worker's exception here


#: the ways a FrameSchedule chooses from: name -> (function, frames per chunk)
WAYS = {
    "loop": (looped_frames, 1),
    "overlapped": (overlapped_frames, 1),
    "pairs": (looped_frames, 2),
    "concurrent": (concurrent_frames, 1),
    "concurrent pairs": (concurrent_frames, 2),
}
#: the trials in order: (trial, way, frames measured: two chunks, or two rounds of WORKERS chunks
#: at once so that the first round's start-up is spread; fewer, down to one round or one chunk,
#: when a call has no more). One unmeasured frame first pays for first-touch costs; the loop is
#: measured before and after the others and counts its cheaper run, so that neither warm-up nor a
#: drift of the machine's load favours a way.
TRIALS = (("warm-up", "loop", 1), ("loop", "loop", 2), ("overlapped", "overlapped", 2), ("pairs", "pairs", 4),
          ("concurrent", "concurrent", 4), ("concurrent pairs", "concurrent pairs", 8), ("loop again", "loop", 2))
_CONCURRENT = ("concurrent", "concurrent pairs")
#: overlapped frames dearer than this times the loop: the second core is taken
BUSY = 1.15
#: a trial whose first half costs more than this times the loop per frame is not run further
ABANDON = 1.25
#: a way replaces another (a trial's best the loop, or the loop a checked choice) only if it
#: costs less than this times the other per frame: noise must not decide
CLEARLY = 0.9
#: a way chosen over the loop is measured again in checks of this many frames, doubling up to
#: CHECK_WIDEST; a check dearer per frame than the loop's latest measurement measures the loop
#: once more (RECHECK frames), and if the loop is clearly cheaper now, it becomes the choice
CHECK_FIRST, CHECK_WIDEST, RECHECK = 8, 32, 2


@dataclass
class FrameSchedule:
    """How frames() computes its frames with the compiled right-hand side: the way of WAYS that
    measured cheapest per frame on the first frames, as long as it stays cheaper than the loop.

    The trials (TRIALS) run in order over the first frames of one call or of several (a call
    too short for the next trial loops its frames meanwhile): a loop, overlapped, pairs and -- if
    `concurrent` (the solve releases the GIL) and the second core proved free -- concurrent
    frames and concurrent pairs, then the loop again. A trial is measured in two halves and
    stops after the first when that is clearly dearer than the loop (ABANDON), so that the ways
    that lose cost few frames. The cheapest is chosen if it is clearly (>= 10%) cheaper per frame
    than the loop. Overlapping and concurrency pay when a core is free; on a machine whose cores
    are all busy, handing the GIL between threads costs more than it saves, and only pairs may
    still win.

    A way chosen over the loop goes on being measured (checks of CHECK_FIRST .. CHECK_WIDEST
    frames): when a check is dearer than the loop, the loop is measured again, and the choice
    falls back to the loop if that is clearly (CLEARLY) cheaper now (a trial misled by a burst of
    load, or a core taken since). So frames() is never much slower than a loop of single frames.
    """

    concurrent: bool = False
    choice: str | None = None
    cost: dict = field(default_factory=dict)
    #: per trial under way: (seconds, frames) measured so far
    spent: dict = field(default_factory=dict)
    #: frames in the next check of the choice
    check: int = CHECK_FIRST

    @property
    def trials(self):
        """The trials still to run, (trial, way, frames). Overlapped frames clearly dearer than the
        loop (BUSY) mean the second core is busy: the concurrent ways, which need it too, are
        skipped."""
        second_core = "overlapped" not in self.cost or self.cost["overlapped"] < BUSY * self.cost["loop"]
        skip = () if self.concurrent and second_core else _CONCURRENT
        return [trial for trial in TRIALS if trial[0] not in self.cost and trial[0] not in skip]

    @property
    def width(self):
        """Frames per solver call of the choice (1 while undecided)."""
        return WAYS[self.choice][1] if self.choice else 1

    @property
    def loop_cost(self):
        """The loop's cost per frame in the trials: its cheaper run."""
        return min(self.cost["loop"], self.cost["loop again"])

    def _measure(self, way, ts, rhs, finish, out):
        """Seconds per frame of `way` over the frames ts (filling out)."""
        fn, width = WAYS[way]
        t0 = time.perf_counter()
        fn(ts, rhs, finish, out, width)
        return (time.perf_counter() - t0) / len(ts)

    def _run_trials(self, ts, rhs, finish, out):
        """Run the trials on the first frames of ts; returns how many frames they filled."""
        start = 0
        while self.choice is None and self.trials:
            trial, way, k = self.trials[0]
            fn, width = WAYS[way]
            quantum = width * (WORKERS if fn is concurrent_frames else 1)  # one round or one chunk
            seconds, done = self.spent.get(trial, (0.0, 0))
            half = k // 2 // quantum * quantum
            part = k - done if done or half < max(quantum, 2) else half  # the first half, or the rest
            part = min(part, (len(ts) - start) // quantum * quantum)
            if part < max(quantum, 2 if trial != "warm-up" else 1):
                break  # the next call goes on
            seconds += part * self._measure(way, ts[start : start + part], rhs, finish, out[start : start + part])
            done += part
            start += part
            per_frame = seconds / done
            if done >= k or (way != "loop" and "loop" in self.cost and per_frame > ABANDON * self.cost["loop"]):
                self.cost[trial] = per_frame
                self.spent.pop(trial, None)
            else:
                self.spent[trial] = (seconds, done)
        if self.choice is None and not self.trials:
            loop = self.loop_cost
            ways = {w: c for w, c in self.cost.items() if w in WAYS and w != "loop"}
            best = min(ways, key=ways.get)
            self.choice = best if ways[best] < CLEARLY * loop else "loop"
        return start

    def _run_checked(self, ts, rhs, finish, out):
        """Fill out by the choice, measured in checks; returns how many frames it filled. Falls
        back to the loop when that is cheaper now (its latest measurement is the yardstick)."""
        start = 0
        while start < len(ts) and self.choice != "loop":
            fn, width = WAYS[self.choice]
            quantum = width * (WORKERS if fn is concurrent_frames else 1)
            part = min(self.check, len(ts) - start) // quantum * quantum
            if part == 0:
                break
            cost = self._measure(self.choice, ts[start : start + part], rhs, finish, out[start : start + part])
            start += part
            self.check = min(2 * self.check, CHECK_WIDEST)
            if cost <= self.cost.get("loop check", self.loop_cost) or len(ts) - start < RECHECK:
                continue
            end = start + RECHECK
            self.cost["loop check"] = self._measure("loop", ts[start:end], rhs, finish, out[start:end])
            start = end
            if self.cost["loop check"] < CLEARLY * cost:
                self.choice = "loop"
        return start

    def run(self, ts, rhs, finish, out):
        """Fill out[i] = frame ts[i]: finish(b, chunk, out[chunk]) gets the chunk's right-hand
        sides rhs(t) side by side (rhs and finish as for looped_frames)."""
        start = self._run_trials(ts, rhs, finish, out)
        if self.choice is not None and "loop again" in self.cost:  # a choice given without trials is kept
            start += self._run_checked(ts[start:], rhs, finish, out[start:])
        fn, width = WAYS[self.choice or "loop"]
        fn(ts[start:], rhs, finish, out[start:], width)
