"""Benchmark of the core engine: setup, per-frame time and peak memory.

Prints a table. Each case runs in its own subprocess so that its peak memory
(ru_maxrss) is its own. Usage:  .venv/bin/python bench/bench_core.py [--quick]
"""
import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

CASES = {
    # name: (builder, size args, target setup s, target frame ms)
    "tri 10k": ("tri", (200, 50), None, None),
    "tri 100k": ("tri", (1000, 100), 2.0, 20.0),
    "tet 50k": ("tet", (100, 22, 22), 3.0, 60.0),
}
QUICK = {"tri 10k": ("tri", (200, 50), None, None), "tet 5k": ("tet", (40, 12, 11), None, None)}


def build(kind, size):
    import numpy as np

    from core.engine.primitives import bend, tetra_box, triangle_grid, twist

    if kind == "tri":
        nx, ny = size
        p, t = triangle_grid(nx, ny, nx / 10.0, ny / 10.0)
        p = p - [0, ny / 20.0]
        return p, bend(p, np.deg2rad(200)), t
    nx, ny, nz = size
    p, t = tetra_box(nx, ny, nz, (nx / 10.0, ny / 10.0, nz / 10.0))
    p = p - [0, ny / 20.0, nz / 20.0]
    return p, bend(twist(p, np.deg2rad(90)), np.deg2rad(120)), t


def run_case(kind, size, solver, frames=15):
    import numpy as np

    from core import ARAPInterpolator

    p, q, t = build(kind, size)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    m = ARAPInterpolator(p, q, t, solver=solver)
    setup = time.perf_counter() - t0
    ts = np.linspace(0.05, 0.95, frames)
    per = []
    for x in ts:
        t0 = time.perf_counter()
        m(x)
        per.append(time.perf_counter() - t0)
    lin = ARAPInterpolator(p, q, t, rotation="linear")
    lper = []
    for x in ts:
        t0 = time.perf_counter()
        lin(x)
        lper.append(time.perf_counter() - t0)
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "n": len(p), "m": len(t), "setup": setup,
        "frame": float(np.median(per)), "linear": float(np.median(lper)),
        "peak_mb": rss1 / 1024.0, "delta_mb": (rss1 - rss0) / 1024.0,
        "flips": int(m.flipped(0.5)), "backend": m._factor.backend,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small sizes only (seconds)")
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--solver", default="auto")
    args = ap.parse_args()
    if args.case:
        kind, size = json.loads(args.case)
        print(json.dumps(run_case(kind, tuple(size), args.solver)))
        return
    from core.engine.linear_solve import available_backends

    cases = QUICK if args.quick else CASES
    print(f"ARAP Morph core benchmark -- {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}")
    hdr = (f"{'case':<9} {'solver':<9} {'verts':>7} {'simplices':>9} {'setup s':>8} {'target':>7} "
           f"{'ARAP ms/frame':>13} {'target':>7} {'linear ms':>9} {'ARAP/lin':>8} {'peak MB':>8} {'flips':>5}")
    print(hdr)
    print("-" * len(hdr))
    for name, (kind, size, tset, tframe) in cases.items():
        for solver in available_backends():
            out = subprocess.run(
                [sys.executable, __file__, "--case", json.dumps([kind, size]), "--solver", solver],
                capture_output=True, text=True, check=True,
            )
            r = json.loads(out.stdout.strip().splitlines()[-1])
            ts = f"{tset:.1f}" if tset else "-"
            tf = f"{tframe:.0f}" if tframe else "-"
            print(f"{name:<9} {solver:<9} {r['n']:>7} {r['m']:>9} {r['setup']:>8.2f} {ts:>7} "
                  f"{r['frame'] * 1e3:>13.1f} {tf:>7} {r['linear'] * 1e3:>9.2f} "
                  f"{r['frame'] / r['linear']:>8.0f} {r['peak_mb']:>8.0f} {r['flips']:>5}")


if __name__ == "__main__":
    main()
