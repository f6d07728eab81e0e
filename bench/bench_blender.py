"""Benchmark of the Blender extension on a big mesh, through its operators, with default settings.

Suzanne subdivided 4 times (~126k vertices) morphs into a copy twisted 120° about its vertical axis
over 100 frames. Each case runs in a fresh process (bpy can be imported once per process; the built
extension is installed once into a temporary Blender user folder, scripts/extension_env.py, and a
warm-up bake of ~32k vertices compiles the numba kernels, the supernodal factor's among them, into
the extension's user folder, as a user's first bake does: the cases then load them, as every later
session does; ``--cold`` installs afresh for
every case, so each compiles them) and reports: the precompute and the whole operator run (from the
operator's own report; and the process' CPU time of the operator run, steadier than the wall
clock on a shared machine), scrubbing (depsgraph evaluation of the result per frame), the peak memory of
the process (max RSS after the .blend is saved), the size of the saved .blend (and of the .pc2 next
to it), and the largest distance of what Blender plays back (at every frame and half frame) from the
exact ARAP path, relative to the bounding-box diagonal.

    .venv/bin/python bench/bench_blender.py                      # all cases
    .venv/bin/python bench/bench_blender.py --cases surface auto

Targets with the default settings: .blend <= 30 MB, peak memory <= 1 GB.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import re
import resource
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
FRAMES = 100
TWIST_DEGREES = 120.0
#: case -> operator settings beyond the defaults
CASES = {
    "surface": dict(mode='SURFACE'),
    "auto": dict(),
    "surface-pc2": dict(mode='SURFACE', output='POINT_CACHE'),
    # the point-cache case baked again after each of 3 small edits of the target
    "rebake": dict(mode='SURFACE', output='POINT_CACHE'),
    # first use after installing: Suzanne subdivided once, compiling the kernels into the cache
    "warmup": dict(mode='SURFACE'),
}
REBAKES = 3
TARGET_BLEND_MB = 30.0
TARGET_PEAK_MB = 1024.0


def suzanne_pair(bpy, np, levels: int):
    """Suzanne subdivided ``levels`` times (base mesh, modifier applied) and its twisted copy."""
    bpy.ops.mesh.primitive_monkey_add()
    monkey = bpy.context.active_object
    mod = monkey.modifiers.new("Subdivision", 'SUBSURF')
    mod.levels = levels
    dg = bpy.context.evaluated_depsgraph_get()
    mesh = bpy.data.meshes.new_from_object(monkey.evaluated_get(dg))
    old = monkey.data
    monkey.modifiers.clear()
    monkey.data = mesh
    bpy.data.meshes.remove(old)
    monkey.name = mesh.name = "Suzanne"
    n = len(mesh.vertices)
    co = np.empty(3 * n)
    mesh.vertices.foreach_get("co", co)
    co = co.reshape(n, 3)
    z = co[:, 2]
    ang = np.radians(TWIST_DEGREES) * (z - z.min()) / (z.max() - z.min())
    tw = co.copy()
    tw[:, 0] = co[:, 0] * np.cos(ang) - co[:, 1] * np.sin(ang)
    tw[:, 1] = co[:, 0] * np.sin(ang) + co[:, 1] * np.cos(ang)
    twisted = mesh.copy()
    twisted.name = "SuzanneTwisted"
    twisted.vertices.foreach_set("co", tw.ravel())
    twisted.update()
    target = bpy.data.objects.new("SuzanneTwisted", twisted)
    bpy.context.scene.collection.objects.link(target)
    return monkey, target, co, tw


def played_coords(bpy, np, obj, frame: float):
    dg = bpy.context.evaluated_depsgraph_get()
    bpy.context.scene.frame_set(int(frame), subframe=frame - int(frame))
    ob = obj.evaluated_get(dg)
    me = ob.to_mesh()
    try:
        co = np.empty(3 * len(me.vertices), dtype=np.float32)
        me.vertices.foreach_get("co", co)
        return co.reshape(-1, 3).astype(np.float64)
    finally:
        ob.to_mesh_clear()


def run_case(case: str, workdir: pathlib.Path, levels: int, user_resources: pathlib.Path | None) -> dict:
    sys.path.insert(0, str(ROOT / "scripts"))
    import extension_env
    installed = extension_env.install_extension(user_resources or workdir / "user_resources", workdir / "build",
                                                reuse=user_resources is not None)
    bpy = installed.bpy
    import numpy as np

    prefs = bpy.context.preferences.addons[installed.module].preferences
    prefs.cache_folder = str(workdir / "cache")
    bpy.ops.wm.read_homefile(use_empty=True)
    blend = workdir / "shot" / "bench.blend"
    blend.parent.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # caches go next to it
    src, tgt, _, _ = suzanne_pair(bpy, np, levels)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, FRAMES
    t0, c0 = time.perf_counter(), time.process_time()
    res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, **CASES[case])
    run_s, cpu_s = time.perf_counter() - t0, time.process_time() - c0
    if res != {'FINISHED'}:
        raise RuntimeError(f"the operator did not finish: {res}")
    new = bpy.context.view_layer.objects.active
    rebake = {}
    if case == "rebake":
        for i in range(REBAKES):
            tgt.data.vertices[i].co.z += 0.01
            tgt.data.update()
            res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, **CASES[case])
        new = bpy.context.view_layer.objects.active
        npz = sum(p.stat().st_size for p in (workdir / "cache").glob("*.npz")) / 2**20
        rebake = {"npz_mb": npz, "rss_mb": int(open("/proc/self/statm").read().split()[1]) * 4096 / 2**20}
    played = []
    for f in range(1, FRAMES + 1):
        t1 = time.perf_counter()
        played_coords(bpy, np, new, f)
        played.append(time.perf_counter() - t1)
    bpy.ops.wm.save_mainfile()
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    blend_mb = blend.stat().st_size / 2**20
    pc2_mb = sum(p.stat().st_size for p in blend.parent.glob("*.pc2")) / 2**20
    # the exact path: the operator's own precompute (its .npz), evaluated at the same t
    from importlib import import_module
    core = import_module(installed.module + ".core")
    morph = core.VolumeMorph.load(new["arap_morph"]["cache_file"])
    diag = float(np.linalg.norm(np.ptp(morph.source, axis=0)))
    info = new["arap_morph"]
    t_min, t_max = info["t_min"], info["t_max"]
    worst = 0.0
    for f in np.arange(1.0, FRAMES + 0.01, 0.5):
        t = t_min + (t_max - t_min) * (f - 1) / (FRAMES - 1)
        worst = max(worst, float(np.linalg.norm(played_coords(bpy, np, new, f) - morph(t), axis=1).max()))
    return {"case": case, "vertices": len(src.data.vertices), "mode": info["mode"], "run_s": run_s, "cpu_s": cpu_s,
            "scrub_ms": 1000 * float(np.median(played)), "peak_mb": peak_mb, "blend_mb": blend_mb,
            "pc2_mb": pc2_mb, "deviation": worst / diag, **rebake}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", nargs="+", choices=sorted(CASES), default=list(CASES))
    ap.add_argument("--levels", type=int, default=4, help="subdivision levels (4: ~126k vertices; 2 for a quick try)")
    ap.add_argument("--cold", action="store_true",
                    help="install the extension afresh for every case (each compiles the numba kernels)")
    ap.add_argument("--_run", help=argparse.SUPPRESS)
    ap.add_argument("--_user", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args._run:
        with tempfile.TemporaryDirectory(prefix="arap_bench_blender_") as tmp:
            user = pathlib.Path(args._user) if args._user else None
            print("RESULT " + json.dumps(run_case(args._run, pathlib.Path(tmp), args.levels, user)), flush=True)
        return
    with tempfile.TemporaryDirectory(prefix="arap_bench_blender_user_") as user:
        run_cases(args, None if args.cold else user)


def run_cases(args, user: str | None):
    print(f"Suzanne subdivided {args.levels}x, twisted {TWIST_DEGREES:g} deg, {FRAMES} frames, default settings "
          f"unless the case says otherwise (targets: .blend <= {TARGET_BLEND_MB:g} MB, peak <= "
          f"{TARGET_PEAK_MB:g} MB)\n")
    head = (f"{'case':12} {'mode':8} {'verts':>7} {'precompute s':>12} {'operator s':>10} {'cpu s':>6} {'scrub ms':>8} "
            f"{'peak MB':>8} {'.blend MB':>9} {'.pc2 MB':>8} {'deviation':>10}  targets")
    print(head)
    cases = [c for c in args.cases if c != "warmup"]
    for case in (["warmup"] if user else []) + cases:
        levels = min(3, args.levels) if case == "warmup" else args.levels  # 3: ~32k vertices, the supernodal factor
        proc = subprocess.run([sys.executable, __file__, "--_run", case, "--levels", str(levels)]
                              + (["--_user", user] if user else []),
                              capture_output=True, text=True, env=dict(os.environ, PYTHONUNBUFFERED="1"))
        found = [line for line in proc.stdout.splitlines() if line.startswith("RESULT ")]
        if proc.returncode != 0 or not found:
            print(f"{case:12} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}")
            continue
        r = json.loads(found[-1][len("RESULT "):])
        pre = re.findall(r"precompute ([0-9.]+) s", proc.stdout)
        met = r["blend_mb"] <= TARGET_BLEND_MB and r["peak_mb"] <= TARGET_PEAK_MB
        print(f"{case:12} {r['mode']:8} {r['vertices']:>7} {(pre[-1] if pre else '?'):>12} {r['run_s']:>10.1f} "
              f"{r['cpu_s']:>6.1f} "
              f"{r['scrub_ms']:>8.1f} {r['peak_mb']:>8.0f} {r['blend_mb']:>9.1f} {r['pc2_mb']:>8.1f} "
              f"{100 * r['deviation']:>9.3g}%  {'met' if met else 'MISSED'}")
        if "npz_mb" in r:
            print(f"{'':12} after {REBAKES} re-bakes with small target edits: process memory {r['rss_mb']:.0f} MB, "
                  f"precompute .npz files {r['npz_mb']:.1f} MB")
        for line in sorted(set(proc.stdout.splitlines())):
            if line.startswith(("Info: Auto mode", "Warning:")):
                print(f"{'':12} {line}")


if __name__ == "__main__":
    main()
