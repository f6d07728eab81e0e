"""Frames of the symmetric variant (paper §2.3), whose matrix changes with t, by factorisation.

Each frame of the symmetric variant factors (1 - t) H_P + t H_Q anew (core/engine/blended_factor.py).
For bent planar grids of 1k-30k unknowns: milliseconds per frame (right-hand side, factor, solve,
placement; best of a few passes over 9 in-betweens) with the compiled supernodal refactorisation
(the first frame's ordering and symbolic analysis reused; what "auto" takes once its kernels are
cached), SuperLU with the first frame's elimination order reused (what "auto" takes otherwise),
and cholespy's fresh factor per frame, measured in the same run.

    .venv/bin/python bench/bench_symmetric_frames.py [--sizes 1000,3000,10000,30000] [--kernel-cache DIR]
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core.engine import ARAPInterpolator, jit  # noqa: E402
from core.engine.linear_solve import available_backends  # noqa: E402
from core.engine.primitives import bend, triangle_grid  # noqa: E402

TS = np.linspace(0.1, 0.9, 9)


def grid(unknowns):
    """A 5:2 triangle grid with about this many vertices, and its bent copy."""
    ny = max(2, int(round(np.sqrt(unknowns / 2.5))))
    p, t = triangle_grid(int(round(2.5 * ny)), ny, 2.5, 1.0)
    return p, bend(p, 1.5), t


def per_frame(p, q, t, solver, passes=3):
    morph = ARAPInterpolator(p, q, t, symmetric=True, solver=solver)
    morph(0.5)                                   # the first frame: ordering, analysis, loading
    best = np.inf
    for _ in range(passes):
        t0 = time.perf_counter()
        morph.frames(TS)
        best = min(best, (time.perf_counter() - t0) / len(TS))
    return 1e3 * best, morph.frames(TS[:1])[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,3000,10000,30000")
    ap.add_argument("--kernel-cache", default=None, metavar="DIR")
    args = ap.parse_args()
    if args.kernel_cache:
        jit.configure(args.kernel_cache)
    solvers = [s for s in ("supernodal", "superlu", "cholesky") if s in available_backends()]
    print(f"| unknowns | {' | '.join(f'{s} ms/frame' for s in solvers)} | superlu / supernodal | max difference |")
    print("|---|" + "---|" * (len(solvers) + 2))
    for size in (int(s) for s in args.sizes.split(",")):
        p, q, t = grid(size)
        results = {s: per_frame(p, q, t, s) for s in solvers}
        ms = [results[s][0] for s in solvers]
        ratio = results["superlu"][0] / results["supernodal"][0] if "supernodal" in results else float("nan")
        diff = max(float(np.abs(results[s][1] - results["superlu"][1]).max()) for s in solvers)
        print(f"| {len(p)} | {' | '.join(f'{m:.2f}' for m in ms)} | {ratio:.2f} | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main()
