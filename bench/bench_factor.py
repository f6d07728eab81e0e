"""Factorisation backends on the engine's own matrices: factor and solve measured separately.

For the free block of H (eq. 9) of each bench_core case: the compiled supernodal factor (on two
threads, and on one), cholespy (simplicial LL^T, nested dissection), SciPy SuperLU (minimum
degree on A^T + A) and, when the cvxopt package is installed, its CHOLMOD (simplicial LDL^T or
supernodal LL^T, AMD ordering). Prints the best of
a few runs of the factorisation and of one solve with d right-hand-side columns (one frame).

    .venv/bin/python bench/bench_factor.py [--cases "tri 90k" "horse surface"]
"""
import argparse
import os
import sys
import time

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_core import CASES, HORSE, build  # noqa: E402

from core.engine import supernodal  # noqa: E402
from core.engine.linear_solve import SPDFactor, available_backends  # noqa: E402
from core.engine.reference_system import ReferenceEnergy, ReferenceSystem  # noqa: E402


def best(fn, reps):
    out, t = None, np.inf
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        t = min(t, time.perf_counter() - t0)
    return t, out


def cvxopt_rows(h, b, reps):
    """(label, factor s, solve s) for cvxopt's CHOLMOD, simplicial and supernodal."""
    try:
        import cvxopt
        import cvxopt.cholmod as cholmod
    except ImportError:
        return []
    low = sp.tril(h).tocoo()
    a = cvxopt.spmatrix(low.data, low.row.tolist(), low.col.tolist(), h.shape)
    rows = []
    for label, mode in (("cvxopt simplicial", 0), ("cvxopt supernodal", 2)):
        cholmod.options["supernodal"] = mode

        def factor():
            f = cholmod.symbolic(a)
            cholmod.numeric(a, f)
            return f

        tf, f = best(factor, 1 if mode == 0 and h.shape[0] > 40_000 else reps)

        def solve():
            x = cvxopt.matrix(b)
            cholmod.solve(f, x)
            return x

        ts, _ = best(solve, 5)
        rows.append((label, tf, ts))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=list(CASES))
    ap.add_argument("--reps", type=int, default=2)
    args = ap.parse_args()
    print(f"{'case':<14} {'unknowns':>8} {'nnz(H)':>8}  {'backend':<18} {'factor s':>8} {'solve ms':>8}")
    for name in args.cases:
        kind, size, _, _ = CASES[name]
        if kind == "horse" and not os.path.isdir(HORSE):
            continue
        p, q, t = build(kind, size)
        energy = ReferenceEnergy.from_shape(p, t)
        system = ReferenceSystem(energy, factor=False)
        h, coords = system.free_block(energy.h).tocsc(), p[system.free]
        b = np.random.default_rng(0).normal(size=(h.shape[0], p.shape[1]))
        rows = []
        for backend in available_backends():
            variants = [(backend, {})]
            if backend == "supernodal":
                SPDFactor(h[:500][:, :500], backend=backend)  # compiled before timing
                variants = [("supernodal", {}), ("supernodal 1 thread", {"TWO_THREADS_WORK": np.inf,
                                                                         "TWO_THREADS_SOLVE": np.inf})]
            for label, limits in variants:
                saved = {k: vars(supernodal)[k] for k in limits}
                for k, v in limits.items():
                    setattr(supernodal, k, v)
                tf, f = best(lambda: SPDFactor(h, backend=backend, coords=coords), args.reps)
                ts, _ = best(lambda: f.solve(b), 5)
                for k, v in saved.items():
                    setattr(supernodal, k, v)
                rows.append((label, tf, ts))
        rows += cvxopt_rows(h, b, args.reps)
        for label, tf, ts in rows:
            print(f"{name:<14} {h.shape[0]:>8} {h.nnz:>8}  {label:<18} {tf:>8.3f} {1e3 * ts:>8.2f}", flush=True)


if __name__ == "__main__":
    main()
