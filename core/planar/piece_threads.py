"""The independent piece triangulations of a multi-island shape, run side by side.

The pieces of every island (:mod:`.hole_cuts`) are triangulated on their own, from their own
seeds, so running them in threads gives the same meshes as running them in turn.  Most of a
piece's time is spent in the compiled kernels (smoothing, flip passes, the joint refit), which
release the GIL, so two threads on two cores finish a pair like "Tea" -> "Top" in about the time
of its slowest pieces.
"""
from __future__ import annotations

import os
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

__all__ = ["MAX_THREADS", "run_jobs", "thread_count"]

#: at most this many piece triangulations at once (the pieces of a word rarely keep more busy)
MAX_THREADS = 4


def thread_count(threads=None):
    """Threads for the pieces: ``threads`` if given (>= 1), else min(MAX_THREADS, cores)."""
    if threads is None:
        return max(1, min(MAX_THREADS, os.cpu_count() or 1))
    if int(threads) != threads or threads < 1:
        raise ValueError(f"threads must be a whole number >= 1, got {threads!r}")
    return int(threads)


def run_jobs(fn, jobs, sizes, threads=None, on_done=None):
    """[fn(job) for job in jobs], the largest ``sizes`` first on up to :func:`thread_count`
    threads.  An exception of fn is raised for the first job in input order that raised one
    (as running them in turn would), after all jobs have run.  ``on_done(k)``, if given, is
    called in the calling thread each time k jobs have finished; an exception it raises (a
    cancellation) drops the jobs not started yet and is raised once the running ones end."""
    n = thread_count(threads)
    if n == 1 or len(jobs) < 2:
        out = []
        for job in jobs:
            out.append(fn(job))
            if on_done is not None:
                on_done(len(out))
        return out
    order = sorted(range(len(jobs)), key=lambda i: -sizes[i])
    with ThreadPoolExecutor(min(n, len(jobs)), thread_name_prefix="arap-pieces") as pool:
        futures = {i: pool.submit(fn, jobs[i]) for i in order}
        pending = set(futures.values())
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                if on_done is not None:
                    on_done(len(jobs) - len(pending))
        except BaseException:
            for f in pending:
                f.cancel()
            raise
    return [futures[i].result() for i in range(len(jobs))]
