"""Benchmark of the core engine: old (numpy path, SuperLU baseline) against new (compiled pass), one run.

For each case and configuration, in its own subprocess (its own peak memory), prints set-up
time, the parts of a frame (right-hand side, back-substitution), a single frame, frames() per
frame and a loop of single frames, and the ratio to the baseline. Then the compiled kernels'
warm-up: compiling in a fresh process, and loading them from a disk cache.

    .venv/bin/python bench/bench_core.py            # 90k triangles, 48k-vertex tets, horse surface
    .venv/bin/python bench/bench_core.py --quick    # small sizes (seconds)

Configurations: "baseline" = numpy path + SciPy SuperLU (a straightforward implementation),
"numpy" = numpy path + the default factor, "compiled" = one compiled pass per frame + the
default factor. One BLAS thread; medians (the machine is shared).
"""
import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
HORSE = os.path.join(os.path.dirname(ROOT), "shared", "data", "3d", "sumner_horse_poses")

CASES = {  # name: (builder, size, target set-up s, target ms per frame)
    "tri 90k": ("tri", (900, 100), 0.5, 10.0),
    "tet 48k": ("tet", (100, 22, 22), 1.5, 25.0),
    "horse surface": ("horse", None, 0.25, 2.5),
}
QUICK = {
    "tri 10k": ("tri", (200, 50), None, None),
    "tet 5k": ("tet", (40, 12, 11), None, None),
}
CONFIGS = {"baseline": ("numpy", "superlu"), "numpy": ("numpy", "auto"), "compiled": ("compiled", "auto")}


def build(kind, size):
    """(source, target, simplices) of a benchmark case."""
    import numpy as np

    from core.engine.primitives import bend, tetra_box, triangle_grid, twist

    if kind == "tri":  # a strip bent by 200 degrees
        nx, ny = size
        p, t = triangle_grid(nx, ny, nx / 10.0, ny / 10.0)
        p = p - [0, ny / 20.0]
        return p, bend(p, np.deg2rad(200)), t
    if kind == "tet":  # a bar twisted 90 and bent 120 degrees
        nx, ny, nz = size
        p, t = tetra_box(nx, ny, nz, (nx / 10.0, ny / 10.0, nz / 10.0))
        p = p - [0, ny / 20.0, nz / 20.0]
        return p, bend(twist(p, np.deg2rad(90)), np.deg2rad(120)), t
    from core import read_obj
    from core.volume.surface_tets import surface_tet_mesh

    s, f = read_obj(os.path.join(HORSE, "horse_ref.obj"))
    q, _ = read_obj(os.path.join(HORSE, "horse-03.obj"))
    height = float(np.mean(np.linalg.norm(s[f[:, [1, 2, 0]]] - s[f], axis=2)))  # Surface mode's apex offset
    ps, tets = surface_tet_mesh(s, f, None, 1.0, height)
    pt, _ = surface_tet_mesh(q, f, None, 1.0, height)
    return ps, pt, tets


def _median_ms(fn, reps):
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    ts.sort()
    return 1e3 * ts[len(ts) // 2]


def run_case(kind, size, config, frames):
    import numpy as np

    from core import ARAPInterpolator

    kernel, solver = CONFIGS[config]
    p, q, t = build(kind, size)
    if kernel == "compiled":  # compile outside the timed set-up (measured apart, see warm-up)
        ARAPInterpolator(*build("tet", (3, 3, 3)) if p.shape[1] == 3 else build("tri", (3, 3)), allow_flipped=True)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    m = ARAPInterpolator(p, q, t, kernel=kernel, solver=solver, allow_flipped=True)
    setup = time.perf_counter() - t0
    ts = np.linspace(0.05, 0.95, frames)
    m(0.5)
    it = iter(np.tile(ts, 4))
    rhs = _median_ms(lambda: m._rhs_forward(next(it)), frames)
    b = m._rhs_forward(0.3)[m._free_idx]
    solve = _median_ms(lambda: m._factor.solve(b), frames)
    it = iter(np.tile(ts, 4))
    frame = _median_ms(lambda: m(next(it)), frames)
    t0 = time.perf_counter()
    for x in ts:
        m(x)
    loop = 1e3 * (time.perf_counter() - t0) / frames
    t0 = time.perf_counter()
    m.frames(ts)
    batch = 1e3 * (time.perf_counter() - t0) / frames
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return {
        "n": len(p), "m": len(t), "setup": setup, "rhs": rhs, "solve": solve, "frame": frame,
        "loop": loop, "frames": batch, "block": m._block_frames, "peak_mb": rss1 / 1024.0,
        "delta_mb": (rss1 - rss0) / 1024.0, "backend": m._factor.backend,
        "flips": int(m.flipped(0.5)) - len(m.flipped_input),
    }


_WARM = """
import sys, time
sys.path.insert(0, {root!r})
t0 = time.perf_counter()
from core.engine import jit
{configure}
from core import ARAPInterpolator
from core.engine.primitives import tetra_box, triangle_grid
p, t = triangle_grid(4, 3)
t1 = time.perf_counter()
ARAPInterpolator(p, p * [2.0, 1.0], t)
t2 = time.perf_counter()
p, t = tetra_box(3, 3, 3)
ARAPInterpolator(p, p * [2.0, 1.0, 1.0], t)
t3 = time.perf_counter()
from core.volume.mesh_checks import self_intersections
self_intersections(p, [[0, 1, 2], [3, 4, 5]])
t4 = time.perf_counter()
print(t2 - t1, t3 - t2, t4 - t3)
"""


def warm_up():
    """Seconds to get the 2D pass, the 3D pass and the face-crossing test ready in a fresh process:
    compiled (no disk cache), compiled into a cache folder, loaded from it."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    rows = {}
    with tempfile.TemporaryDirectory() as cache:
        for label, conf in (("compile, no disk cache", ""), ("compile into cache", f"jit.configure({cache!r})"),
                            ("load from cache", f"jit.configure({cache!r})")):
            out = subprocess.run([sys.executable, "-c", _WARM.format(root=ROOT, configure=conf)],
                                 capture_output=True, text=True, check=True, env=env)
            rows[label] = [float(x) for x in out.stdout.split()]
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only (seconds)")
    ap.add_argument("--frames", type=int, default=15)
    ap.add_argument("--case", help=argparse.SUPPRESS)
    ap.add_argument("--config", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.case:
        kind, size = json.loads(args.case)
        print(json.dumps(run_case(kind, tuple(size) if size else None, args.config, args.frames)))
        return
    from core.engine import jit

    cases = QUICK if args.quick else CASES
    if not os.path.isdir(HORSE):
        cases = {k: v for k, v in cases.items() if v[0] != "horse"}
    configs = [c for c in CONFIGS if c != "compiled" or jit.available()]
    print(f"ARAP Morph core benchmark -- {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}, one BLAS thread")
    hdr = (f"{'case':<14} {'config':<9} {'factor':<9} {'verts':>6} {'simplices':>9} {'setup s':>7} "
           f"{'rhs ms':>7} {'solve ms':>8} {'frame ms':>8} {'x base':>6} {'loop ms':>7} {'frames()':>8} "
           f"{'block':>5} {'peak MB':>7} {'target':>14}")
    print(hdr)
    print("-" * len(hdr))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    for name, (kind, size, tset, tframe) in cases.items():
        base = None
        for config in configs:
            out = subprocess.run(
                [sys.executable, __file__, "--case", json.dumps([kind, size]), "--config", config,
                 "--frames", str(args.frames)],
                capture_output=True, text=True, check=True, env=env,
            )
            r = json.loads(out.stdout.strip().splitlines()[-1])
            base = base or r["frame"]
            target = f"<={tset}s <={tframe:g}ms" if tset and config == "compiled" else ""
            print(f"{name:<14} {config:<9} {r['backend']:<9} {r['n']:>6} {r['m']:>9} {r['setup']:>7.2f} "
                  f"{r['rhs']:>7.2f} {r['solve']:>8.2f} {r['frame']:>8.2f} {base / r['frame']:>6.1f} "
                  f"{r['loop']:>7.2f} {r['frames']:>8.2f} {r['block']:>5} {r['peak_mb']:>7.0f} {target:>14}",
                  flush=True)
    if jit.available():
        print("\ncompiled kernels, fresh process: s for the 2D pass / 3D pass / face-crossing test")
        for label, (a, b, c) in warm_up().items():
            print(f"  {label:<24} {a:6.2f} {b:6.2f} {c:6.2f}")


if __name__ == "__main__":
    main()
