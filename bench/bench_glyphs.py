"""Benchmark of shapes with islands and holes: glyph pairs of Blender's built-in font
(tests/data/2d/glyphs.npz, made by scripts/dump_glyphs.py).

    .venv/bin/python bench/bench_glyphs.py [--resolutions 4,12] [--pairs i:j,O:Q] [--baseline]

Per pair: outlines and holes, boundary vertices of the matched outlines, mesh vertices and
triangles, CPU time of ``compatible_islands`` (classification, matching, cuts, triangulation,
welding; the pieces of all islands run side by side on up to one thread per core, so the wall
time is what a user waits for) and the CPU time spent in the single-polygon triangulation of
the pieces, the smallest angle in both shapes and the most flipped triangles of the ARAP morph
at t = 0.1 ... 0.9, one-directional and as Morph Curves morphs by default (flip-free: the symmetric
variant when the one-directional morph flips).  Target: <= 2 s (wall) per pair and 0 flips
(misses flagged with '!'); ``--threads 1`` runs the pieces in turn.
``--baseline`` adds rows without the splitting of long outline edges (outlines passed to the
piece triangulation as matched), measured in the same run.  ``--kernel`` picks the vertex
smoothing (``CompatibleOptions.kernel``; default "auto"); ``--kernel-cache DIR`` keeps compiled
kernels in DIR as the add-on does in its user folder (loading or compiling them, all of them with
``core.planar.warm_up``, is timed apart, before the first pair: a Blender session loads them once).
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time
import warnings

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from glyph_data import glyph_outlines  # noqa: E402

import core.planar.islands as islands_module  # noqa: E402
from core.engine import jit  # noqa: E402
from core.planar import CompatibleOptions, compatible_triangulation, flip_free_interpolator, warm_up  # noqa: E402

PAIRS = [("i", "j"), ("O", "Q"), ("A", "R"), ("B", "8"), ("mix", "nit"), ("Tea", "Top"), ("bad", "pod")]
TARGET_S = 2.0


def run(a, b, res, options=None, threads=None):
    src, tgt = glyph_outlines(a, res), glyph_outlines(b, res)
    t0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = islands_module.compatible_islands(src, tgt, options=options, threads=threads)
    dt, wall = time.process_time() - c0, time.perf_counter() - t0
    choice = flip_free_interpolator(r.source_points, r.target_points, r.triangles)
    flips = choice.one_way_flips
    flips_default = choice.chosen_flips
    nb = sum(len(lp) for isl in r.islands for lp in isl.loops)
    holes = sum(len(isl.source_holes) for isl in r.islands)
    return dict(outlines=f"{len(src)}/{len(tgt)}", islands=len(r.islands), holes=holes, boundary=nb,
                vertices=len(r.source_points), triangles=len(r.triangles), time=dt, wall=wall,
                pieces=r.stats["time_triangulate"], angle=r.min_angle(), flips=flips,
                flips_default=flips_default)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--resolutions", default="4,12")
    ap.add_argument("--pairs", default=",".join(f"{a}:{b}" for a, b in PAIRS))
    ap.add_argument("--baseline", action="store_true")
    ap.add_argument("--kernel", default="auto", choices=jit.KERNELS)
    ap.add_argument("--kernel-cache", default=None, metavar="DIR")
    ap.add_argument("--threads", type=int, default=None, help="pieces at once (default: one per core, up to 4)")
    args = ap.parse_args(argv)
    if args.kernel_cache:
        jit.configure(args.kernel_cache)
    options = CompatibleOptions(kernel=args.kernel)
    t0 = time.perf_counter()
    if args.kernel_cache and args.kernel != "numpy":   # what a Blender session has loaded after its first morph
        warm_up.compile_kernels()
        what = "core.planar.warm_up: compiles or loads every 2D kernel"
    else:
        compatible_triangulation([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 0], [2, 0], [2, 1], [0, 1]], options=options)
        what = f"a square; compiles or loads the kernels of kernel={args.kernel!r}"
    print(f"warm-up ({what}): {time.perf_counter() - t0:.2f} s\n")
    pairs = [tuple(p.split(":")) for p in args.pairs.split(",")]
    variants = [("split", islands_module._subdivide)]
    if args.baseline:
        variants.append(("as matched", lambda a, b, ha, hb: (a, b)))
    print("| pair | res | outlines | islands | holes | outline split | boundary | vertices | triangles | "
          "CPU time (s) | wall (s) | of it pieces (CPU, s) | min angle | flips | flips (flip-free default) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for res in (int(r) for r in args.resolutions.split(",")):
        for a, b in pairs:
            for label, fn in variants:
                islands_module._subdivide = fn
                try:
                    s = run(a, b, res, options, args.threads)
                except (ValueError, RuntimeError) as exc:
                    print(f"| {a} -> {b} | {res} | | | | {label} | error: {exc} |")
                    continue
                finally:
                    islands_module._subdivide = variants[0][1]
                t_flag = "!" if s["wall"] > TARGET_S else ""
                f_flag = "!" if s["flips_default"] else ""
                print(f"| {a} -> {b} | {res} | {s['outlines']} | {s['islands']} | {s['holes']} | {label} | "
                      f"{s['boundary']} | {s['vertices']} | {s['triangles']} | {s['time']:.2f} | "
                      f"{s['wall']:.2f}{t_flag} | {s['pieces']:.2f} | {s['angle']:.1f} | {s['flips']} | "
                      f"{s['flips_default']}{f_flag} |", flush=True)


if __name__ == "__main__":
    main()
