"""Morph Curves on text objects, end to end in Blender (the built extension, headless bpy).

    .venv/bin/python bench/bench_morph_curves.py [--resolutions 4,12] [--pairs i:j,O:Q]

Per pair and text resolution (points per Bézier segment; 12 is Blender's default): parts and
holes, mesh vertices, the operator's wall time (reading the text through the depsgraph,
compatible triangulation, morph, bake of 11 shape keys), the default method's choice (one-way =
the one-directional ARAP morph was flip-free; symmetric = it flipped, the symmetric variant was
used; ", log": with the log stretch; ", uniform": with the paper's uniform weights, see
``core.planar.flip_free.VARIANTS``) and how many baked shapes have flipped triangles.  The
baseline rows run the same pair with Method = ARAP Symmetric (always symmetric), in the same
process, for the cost ratio.
The 2D kernels are compiled first, timed apart (``core.planar.warm_up``, what the add-on runs in
the background in a session with a window; the cache is the extension's user folder, new for
every run of this benchmark), then a warm-up morph ("B" -> "8" at each resolution).
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))

import extension_env  # noqa: E402

PAIRS = [("i", "j"), ("O", "Q"), ("A", "R"), ("B", "8"), ("mix", "nit"), ("Tea", "Top"), ("bad", "pod"), ("e", "o")]


def text_object(bpy, name, body, resolution, location=(0, 0, 0)):
    cu = bpy.data.curves.new(name, 'FONT')
    cu.body = body
    cu.resolution_u = resolution
    ob = bpy.data.objects.new(name, cu)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def run(bpy, a, b, res, method):
    bpy.ops.wm.read_homefile(use_empty=True)
    text_object(bpy, "Src", a, res)
    text_object(bpy, "Tgt", b, res, location=(2.5, 0.3, 0))
    t0 = time.perf_counter()
    out = bpy.ops.arap_morph.morph_curves(source="Src", target="Tgt", method=method, output='SHAPE_KEYS',
                                          frame_start=1, frame_end=11, inbetweens=11)
    dt = time.perf_counter() - t0
    if out != {'FINISHED'}:
        return None
    new = bpy.context.view_layer.objects.active
    rec = new["arap_morph"]
    return dict(parts=rec["islands"], holes=rec["holes"], vertices=len(new.data.vertices), time=dt,
                variant=("symmetric" if rec["symmetric"] else "one-way") + ", log" * (rec["stretch"] == "log")
                + ", uniform" * (rec["weighting"] == "uniform"), flipped=rec["flipped_shapes"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="4,12")
    ap.add_argument("--pairs", default=",".join(f"{a}:{b}" for a, b in PAIRS))
    args = ap.parse_args(argv)
    bpy = extension_env.start_blender(pathlib.Path(tempfile.mkdtemp(prefix="arap_bench_curves_")))
    warm_up = sys.modules[f"{extension_env.MODULE}.core.planar.warm_up"]
    print(f"compiling the 2D kernels into an empty cache: {warm_up.compile_kernels():.1f} s")
    t0 = time.perf_counter()
    for res in (int(r) for r in args.resolutions.split(",")):
        run(bpy, "B", "8", res, 'ARAP')
    print(f"warm-up morphs: {time.perf_counter() - t0:.1f} s\n")
    print("| pair | res | method | parts | holes | vertices | time (s) | variant | shapes with flips |")
    print("|---|---|---|---|---|---|---|---|---|")
    for res in (int(r) for r in args.resolutions.split(",")):
        for a, b in (p.split(":") for p in args.pairs.split(",")):
            for method in ('ARAP', 'ARAP_SYMMETRIC'):
                r = run(bpy, a, b, res, method)
                if r is None:
                    print(f"| {a} → {b} | {res} | {method} | refused |")
                    continue
                print(f"| {a} → {b} | {res} | {method} | {r['parts']} | {r['holes']} | {r['vertices']} | "
                      f"{r['time']:.2f} | {r['variant']} | {r['flipped']} |")


if __name__ == "__main__":
    sys.exit(main())
