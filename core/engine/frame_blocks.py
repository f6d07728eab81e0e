"""How many frames share one back-substitution (paper §2.2: H is factored once, each frame is
one right-hand side): measured, because whether solving several right-hand sides per call pays
depends on the factorisation and the machine.

Used by ARAPInterpolator.frames and ARAPSequence.frames. With the compiled right-hand side,
frames are instead overlapped (overlapped_frames): the next frame's right-hand side is built on
the second core while this one is back-substituted -- or, when the factor's solve releases the
GIL too (the supernodal factor), two whole frames are computed at once (concurrent_frames).
"""
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .core_use import using_second_core

__all__ = ["frames_in_blocks", "overlapped_frames", "concurrent_frames", "frames_overlapped_if_faster"]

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


def overlapped_frames(ts, rhs, finish, out):
    """Fill out[i] by finish(rhs(ts[i]), ts[i], out[i : i + 1]) (which writes its frame there),
    building the right-hand side of frame i + 1 in a worker thread while frame i is
    back-substituted and placed.

    The two overlap only if rhs releases the GIL for its work (the compiled pass does, and the
    factor's solve keeps the GIL for its whole call): the worker signals when it has started, so
    that the main thread enters the solve only once the worker is inside the compiled pass.
    Same numbers as a loop of single frames.
    """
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
            finish(b, ts[i], out[i : i + 1])


def concurrent_frames(ts, rhs, finish, out):
    """Fill out[i] by finish(rhs(ts[i]), ts[i], out[i : i + 1]) with WORKERS frames computed at
    once in worker threads, each frame whole (right-hand side, solve and placement). Pays only if
    both rhs and the solve in finish release the GIL; finish must be safe to run in two threads
    at once (its own scratch per thread). Same numbers as a loop of single frames."""
    if len(ts) == 0:
        return

    def frame(i):
        finish(rhs(ts[i]), ts[i], out[i : i + 1])

    with using_second_core(), ThreadPoolExecutor(WORKERS, thread_name_prefix="arap-frame") as pool:
        for done in [pool.submit(frame, i) for i in range(len(ts))]:
            done.result()  # re-raises a worker's exception here


def _looped_frames(ts, rhs, finish, out):
    for i, t in enumerate(ts):
        finish(rhs(t), t, out[i : i + 1])


def frames_overlapped_if_faster(ts, rhs, finish, out, overlap=None, concurrent=False):
    """Fill out like overlapped_frames -- overlapped, concurrent or as a plain loop; return the choice.

    concurrent: the solve in finish releases the GIL, so concurrent_frames (whole frames at once)
    is a candidate too.
    overlap: the choice of an earlier call (False: a loop, True: overlapped_frames, "concurrent":
    concurrent_frames), or None: measure it on these frames -- two frames looped, two overlapped
    (and, if concurrent, two concurrent: 7 frames decide); the cheapest per frame is kept if it is
    clearly (>= 10%) cheaper than the loop. Overlapping pays when a core is free; on a machine
    whose cores are all busy, handing the GIL between threads costs more than it saves. Returns
    None while too few frames came to decide.
    """
    ways = {False: _looped_frames, True: overlapped_frames, "concurrent": concurrent_frames}
    trials = [(False, 2), (True, 2)] + ([("concurrent", 2)] if concurrent else [])
    if overlap is not None or len(ts) < sum(k for _, k in trials) + 1:
        ways[overlap or False](ts, rhs, finish, out)
        return overlap
    start, cost = 0, {}
    for way, k in trials:
        t0 = time.perf_counter()
        ways[way](ts[start : start + k], rhs, finish, out[start : start + k])
        cost[way] = (time.perf_counter() - t0) / k
        start += k
    best = min(cost, key=cost.get)
    overlap = best if cost[best] < 0.9 * cost[False] else False
    ways[overlap](ts[start:], rhs, finish, out[start:])
    return overlap
