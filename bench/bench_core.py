"""Benchmark of the core engine: old (numpy path, SuperLU baseline) against new (compiled pass), one run.

For each case (in its own subprocess) and configuration, prints set-up time, the parts of a
frame (right-hand side, back-substitution), a single frame (median), frames() per frame once it
has chosen how to compute them (its first call measures that) against a loop of single frames,
and the speed-ups over the straightforward implementation; frames are measured round-robin over
the configurations. Then, for the configuration "auto" picks, a fresh morph's frames(100) with
its trials included against a fresh morph's loop of 100 frames (best of two each). Then the
compiled kernels' warm-up: compiling in a fresh process, and loading them from a disk cache.

    .venv/bin/python bench/bench_core.py            # 90k triangles, 48k-vertex tets, horse surface
    .venv/bin/python bench/bench_core.py --quick    # small sizes (seconds)

Configurations: "plain" = a straightforward implementation independent of the engine
(bench/straightforward.py: numpy, SciPy assembly and SuperLU; the yardstick: the first "x plain"
is its single frame over the configuration's, the second its loop over the configuration's
frames()), "baseline" = the engine's numpy path + SciPy SuperLU, "numpy" = numpy path +
cholespy (the engine before the compiled pass), "cholespy" = one compiled pass per frame +
cholespy, with unknowns private to one simplex condensed out (Surface mode's apexes),
"supernodal" = the same on the compiled supernodal factor; kernels in a disk cache, as the
add-on runs them. The target column marks the configuration that the factor "auto" picks (as the
add-on does). One BLAS thread; medians (the machine is shared).
"""
import argparse
import atexit
import json
import os
import platform
import resource
import shutil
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
#: the straightforward implementation (bench/straightforward.py), independent of the engine
PLAIN = "plain"
CONFIGS = {  # name: (kernel, solver, condense unknowns private to one simplex)
    "baseline": ("numpy", "superlu", False),
    "numpy": ("numpy", "cholesky", False),
    "cholespy": ("compiled", "cholesky", True),
    "supernodal": ("compiled", "supernodal", True),
}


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


def _auto(p, t):
    """The factor that solver="auto" picks for this case (with a disk cache, as in the add-on)."""
    from core.engine.reference_system import ReferenceEnergy, ReferenceSystem

    return ReferenceSystem(ReferenceEnergy.from_shape(p, t), coords=p).factor.backend


def run_case(kind, size, frames):
    """All configurations of one case in one process, frames measured round-robin.

    Interleaving makes the comparison fair on a shared machine: a burst of load from other
    jobs hits every configuration alike. Set-up is timed per configuration, best of two
    (compiling the kernels happens before, on a tiny mesh: see the warm-up table).
    """
    import numpy as np
    from straightforward import StraightforwardARAP

    from core import ARAPInterpolator
    from core.engine import condensation, jit

    p, q, t = build(kind, size)
    share = condensation.MIN_SHARE
    if jit.available():  # compile the kernels before timing, into a disk cache as the add-on does
        cache = tempfile.mkdtemp(prefix="arap-bench-kernels-")
        atexit.register(shutil.rmtree, cache, True)
        jit.configure(cache)
        from core.engine import supernodal

        limits = supernodal.TWO_THREADS_WORK, supernodal.TWO_THREADS_SOLVE
        supernodal.TWO_THREADS_WORK = supernodal.TWO_THREADS_SOLVE = 0  # the two-thread paths too
        warm = ARAPInterpolator(*build("tet", (6, 4, 4)) if p.shape[1] == 3 else build("tri", (12, 8)),
                                kernel="compiled", solver="supernodal", allow_flipped=True)
        warm.frames(np.linspace(0.0, 1.0, 8))
        supernodal.TWO_THREADS_WORK, supernodal.TWO_THREADS_SOLVE = limits
    morphs, res = {}, {}
    auto = _auto(p, t)
    for config, (kernel, solver, condense) in CONFIGS.items():
        if kernel == "compiled" and not jit.available():
            continue
        condensation.MIN_SHARE = share if condense else float("inf")
        setup = []
        for _ in range(2):  # best of two: the first may pay for fresh pages of memory
            morphs.pop(config, None)
            t0 = time.perf_counter()
            morphs[config] = ARAPInterpolator(p, q, t, kernel=kernel, solver=solver, allow_flipped=True)
            setup.append(time.perf_counter() - t0)
        condensation.MIN_SHARE = share
        res[config] = {"setup": min(setup), "backend": morphs[config]._system.factor.backend,
                       "auto": kernel == "compiled" and morphs[config]._system.factor.backend == auto,
                       "rhs": [], "solve": [], "frame": [], "loop": [], "frames": []}
    setup = []
    for _ in range(2):
        plain = None
        t0 = time.perf_counter()
        plain = StraightforwardARAP(p, q, t)
        setup.append(time.perf_counter() - t0)
    res[PLAIN] = {"setup": min(setup), "backend": "superlu", "auto": False,
                  "rhs": [], "solve": [], "frame": [], "loop": [], "frames": []}
    ts = np.linspace(0.05, 0.95, frames)
    rhs = {c: m._rhs_forward(0.3)[m._system.free] for c, m in morphs.items()}
    plain_rhs = plain.rhs(0.3)
    for x in ts:
        for c, m in morphs.items():
            r = res[c]
            t0 = time.perf_counter()
            m._rhs_forward(x)
            t1 = time.perf_counter()
            m._system.solve_free(rhs[c])
            t2 = time.perf_counter()
            m(x)
            t3 = time.perf_counter()
            r["rhs"].append(t1 - t0)
            r["solve"].append(t2 - t1)
            r["frame"].append(t3 - t2)
        r = res[PLAIN]
        t0 = time.perf_counter()
        plain.rhs(x)
        t1 = time.perf_counter()
        plain.solve(plain_rhs, x)
        t2 = time.perf_counter()
        plain(x)
        t3 = time.perf_counter()
        r["rhs"].append(t1 - t0)
        r["solve"].append(t2 - t1)
        r["frame"].append(t3 - t2)
    for m in morphs.values():
        m.frames(ts)  # the first call measures how frames() computes its frames: the columns show the rest
    for _ in range(2):  # frames() against a loop (that keeps its frames too, as a bake does)
        for c, m in morphs.items():
            t0 = time.perf_counter()
            kept = np.empty((len(ts),) + p.shape)
            for i, x in enumerate(ts):
                kept[i] = m(x)
            t1 = time.perf_counter()
            del kept  # each way writes into memory freed by the other (no first-touch cost for one only)
            kept = m.frames(ts)
            t2 = time.perf_counter()
            del kept
            res[c]["loop"].append((t1 - t0) / frames)
            res[c]["frames"].append((t2 - t1) / frames)
        t0 = time.perf_counter()
        kept = np.empty((len(ts),) + p.shape)
        for i, x in enumerate(ts):
            kept[i] = plain(x)
        res[PLAIN]["loop"].append((time.perf_counter() - t0) / frames)
        del kept
    res[PLAIN]["frames"] = res[PLAIN]["loop"]  # it has no frames(): a loop
    # a whole bake in fresh morphs: frames(100), its trials included, against a loop of 100 frames
    # kept in one array (as a bake keeps them); best of two of each, alternated
    bake = {}
    for c, (kernel, solver, condense) in CONFIGS.items():
        if c in morphs and res[c]["auto"]:
            t100, runs = np.linspace(0.0, 1.0, 100), {"frames100": [], "loop100": []}
            for rep in range(2):
                for way in list(runs)[:: 1 - 2 * rep]:
                    condensation.MIN_SHARE = share if condense else float("inf")
                    fresh = ARAPInterpolator(p, q, t, kernel=kernel, solver=solver, allow_flipped=True)
                    condensation.MIN_SHARE = share
                    t0 = time.perf_counter()
                    if way == "frames100":
                        kept = fresh.frames(t100)
                        choice = fresh._schedule.choice if fresh._schedule else "blocks"
                        cost = fresh._schedule.cost if fresh._schedule else {}
                        trials = {k: round(1e3 * v, 2) for k, v in cost.items()}
                    else:
                        kept = np.empty((len(t100),) + p.shape)
                        for i, x in enumerate(t100):
                            kept[i] = fresh(x)
                    runs[way].append(10.0 * (time.perf_counter() - t0))
                    del kept  # freed before the other way allocates its frames: both reuse the same memory
            bake = {"config": c, "choice": choice, "trials": trials, "runs": runs,
                    **{way: min(v) for way, v in runs.items()}}
    out = {}
    for c, r in res.items():
        out[c] = {k: 1e3 * float(np.median(v)) for k, v in r.items() if isinstance(v, list)}
        if c == PLAIN:
            out[c].update(setup=r["setup"], backend=r["backend"], auto=False, block=1, flips=0)
            continue
        schedule = morphs[c]._schedule
        out[c]["trials"] = {k: round(1e3 * v, 2) for k, v in schedule.cost.items()} if schedule else {}
        out[c]["choice"] = schedule.choice if schedule else None
        out[c].update(setup=r["setup"], backend=r["backend"], auto=r["auto"], block=morphs[c]._block_frames,
                      flips=int(morphs[c].flipped(0.5)) - len(morphs[c].flipped_input))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {"n": len(p), "m": len(t), "peak_mb": peak, "configs": out, "bake": bake}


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
ARAPInterpolator(p, p * [2.0, 1.0], t, kernel='compiled')
t2 = time.perf_counter()
p, t = tetra_box(3, 3, 3)
ARAPInterpolator(p, p * [2.0, 1.0, 1.0], t, kernel='compiled')
t3 = time.perf_counter()
from core.volume.mesh_checks import self_intersections
self_intersections(p, [[0, 1, 2], [3, 4, 5]], compiled=True)
t4 = time.perf_counter()
ARAPInterpolator(p, p * [2.0, 1.0, 1.0], t, kernel='compiled', solver='supernodal')(0.5)
t5 = time.perf_counter()
print(t2 - t1, t3 - t2, t4 - t3, t5 - t4)
"""


def warm_up():
    """Seconds to get the 2D pass, the 3D pass, the face-crossing test and the supernodal factor
    (with its solve) ready in a fresh process: compiled (no disk cache), compiled into a cache
    folder, loaded from it."""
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
    args = ap.parse_args()
    if args.case:
        kind, size = json.loads(args.case)
        print(json.dumps(run_case(kind, tuple(size) if size else None, args.frames)))
        return
    from core.engine import jit

    cases = QUICK if args.quick else CASES
    if not os.path.isdir(HORSE):
        cases = {k: v for k, v in cases.items() if v[0] != "horse"}
    print(f"ARAP Morph core benchmark -- {time.strftime('%Y-%m-%d')}, {platform.machine()}, "
          f"{os.cpu_count()} cores, Python {platform.python_version()}, one BLAS thread")
    hdr = (f"{'case':<14} {'config':<10} {'factor':<10} {'setup s':>7} {'rhs ms':>7} {'solve ms':>8} "
           f"{'frame ms':>8} {'x plain':>7} {'loop ms':>7} {'frames()':>8} {'x plain':>7} {'block':>5} {'flips':>5} "
           f"{'target':>14}")
    print(hdr)
    print("-" * len(hdr))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    for name, (kind, size, tset, tframe) in cases.items():
        out = subprocess.run(
            [sys.executable, __file__, "--case", json.dumps([kind, size]), "--frames", str(args.frames)],
            capture_output=True, text=True, check=True, env=env,
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        base, base_loop = r["configs"][PLAIN]["frame"], r["configs"][PLAIN]["loop"]
        for config, c in r["configs"].items():
            target = f"<={tset}s <={tframe:g}ms" if tset and c["auto"] else ""
            print(f"{name:<14} {config:<10} {c['backend']:<10} {c['setup']:>7.2f} {c['rhs']:>7.2f} "
                  f"{c['solve']:>8.2f} {c['frame']:>8.2f} {base / c['frame']:>7.1f} {c['loop']:>7.2f} "
                  f"{c['frames']:>8.2f} {base_loop / c['frames']:>7.1f} {c['block']:>5} {c['flips']:>5} {target:>14}",
                  flush=True)
        print(f"{'':<14} {r['n']} vertices, {r['m']} simplices, peak {r['peak_mb']:.0f} MB (all configurations)")
        if r["bake"]:
            b = r["bake"]
            print(f"{'':<14} {b['config']}, a fresh morph: frames(100) {b['frames100']:.2f} ms per frame, its trials "
                  f"included (chose {b['choice']}), against a loop of 100 frames {b['loop100']:.2f} ms (fresh morphs)")
    if jit.available():
        print("\ncompiled kernels, fresh process: s for the 2D pass / 3D pass / face-crossing test / supernodal factor")
        for label, (a, b, c, e) in warm_up().items():
            print(f"  {label:<24} {a:6.2f} {b:6.2f} {c:6.2f} {e:6.2f}")


if __name__ == "__main__":
    main()
