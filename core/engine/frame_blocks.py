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

    with ThreadPoolExecutor(1, thread_name_prefix="arap-rhs") as pool:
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

    with ThreadPoolExecutor(WORKERS, thread_name_prefix="arap-frame") as pool:
        for done in [pool.submit(frame, i) for i in range(len(ts))]:
            done.result()  # re-raises a worker's exception here


def _looped_frames(ts, rhs, finish, out):
    for i, t in enumerate(ts):
        finish(rhs(t), t, out[i : i + 1])


def frames_overlapped_if_faster(ts, rhs, finish, out, overlap=None, concurrent=False):
    """Fill out like overlapped_frames, overlapped or as a plain loop; return the choice.

    concurrent: the solve in finish releases the GIL, so overlap by concurrent_frames (whole
    frames at once) instead of overlapped_frames (right-hand sides only).
    overlap: the choice of an earlier call, or None: measure it on these frames -- two frames
    looped, then four overlapped; overlapping is kept only if clearly (>= 10%) cheaper per frame.
    It pays when a core is free; on a machine whose cores are all busy, handing the GIL between
    the threads costs more than it saves. Returns None while too few frames came to decide.
    """
    overlapped = concurrent_frames if concurrent else overlapped_frames
    if overlap is not None or len(ts) < 6:
        (overlapped if overlap else _looped_frames)(ts, rhs, finish, out)
        return overlap
    t0 = time.perf_counter()
    _looped_frames(ts[:2], rhs, finish, out[:2])
    t1 = time.perf_counter()
    overlapped(ts[2:6], rhs, finish, out[2:6])
    t2 = time.perf_counter()
    overlap = (t2 - t1) / 4 < 0.9 * (t1 - t0) / 2
    (overlapped if overlap else _looped_frames)(ts[6:], rhs, finish, out[6:])
    return overlap
