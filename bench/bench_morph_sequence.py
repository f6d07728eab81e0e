"""Benchmark of Morph Sequence in Blender: the horse gallop frames 1, 3, 5, 7 as four keys against the
pair Morph Meshes 1 -> 7 on the same mesh, through the built, installed extension's operators.

Surface mode, shape-key output with automatic in-betweens (Max Deviation 0.1%), precompute cache off,
interleaved, best of --repeat runs, CPU time of this process and wall time (a shared machine: only
the ratios of one run mean something). Columns: seconds per bake, in-betweens written, the measured
deviation of the played-back blend from the exact path (% of the diagonal), and the .blend size.

Usage:  .venv/bin/python bench/bench_morph_sequence.py [--repeat 2]   (needs the bpy module and the shared data)
"""
import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
GALLOP = ROOT.parent / "shared" / "data" / "3d" / "sumner_horse_gallop_cragl"
NAMES = ("0001", "0003", "0005", "0007")


def add_mesh(bpy, name, v, f):
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(v))
    me.vertices.foreach_set("co", v.astype(np.float32).ravel())
    me.loops.add(3 * len(f))
    me.loops.foreach_set("vertex_index", f.astype(np.int32).ravel())
    me.polygons.add(len(f))
    me.polygons.foreach_set("loop_start", np.arange(0, 3 * len(f), 3, dtype=np.int32))
    me.update(calc_edges=True)
    ob = bpy.data.objects.new(name, me)
    bpy.context.scene.collection.objects.link(ob)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    if not GALLOP.is_dir():
        sys.exit(f"the shared horse gallop data is not at {GALLOP}")
    import extension_env

    from core import read_obj

    tmp = pathlib.Path(tempfile.mkdtemp(prefix="bench_morph_sequence_"))
    bpy = extension_env.install_extension(tmp / "user").bpy
    runs = {
        "pair 1->7 (Morph Meshes)": lambda: bpy.ops.arap_morph.morph_meshes(
            source="H0001", target="H0007", mode='SURFACE', frame_start=1, frame_end=7, use_precompute_cache=False),
        "sequence 1,3,5,7 (Morph Sequence)": lambda: bpy.ops.arap_morph.morph_sequence(
            keys=[{"name": f"H{n}", "frame": int(n)} for n in NAMES], mode='SURFACE', use_precompute_cache=False),
    }
    best = {name: (np.inf, np.inf, None) for name in runs}
    for _ in range(args.repeat):
        for name, run in runs.items():
            bpy.ops.wm.read_homefile(use_empty=True)
            for n in NAMES:
                v, f = read_obj(GALLOP / f"{n}.obj")
                add_mesh(bpy, f"H{n}", v, f)
            c0, w0 = time.process_time(), time.perf_counter()
            assert run() == {'FINISHED'}
            cpu, wall = time.process_time() - c0, time.perf_counter() - w0
            record = bpy.context.view_layer.objects.active["arap_morph"]
            path = tmp / "out.blend"
            bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=False)
            size = os.path.getsize(path) / 2**20
            if cpu < best[name][0]:
                best[name] = (cpu, wall, (record["inbetweens"], 100 * record["max_deviation"], size))
    print(f"horse gallop, {8431} vertices, surface mode, best of {args.repeat}")
    print(f"{'run':36s} {'cpu s':>7s} {'wall s':>7s} {'in-betweens':>11s} {'deviation %':>11s} {'.blend MB':>9s}")
    for name, (cpu, wall, (k, dev, size)) in best.items():
        print(f"{name:36s} {cpu:7.2f} {wall:7.2f} {k:11d} {dev:11.3f} {size:9.1f}")


if __name__ == "__main__":
    main()
