"""Benchmark of 2D extrapolation (t = -0.5 and 1.5) and of the distortion of the compatible maps.

    .venv/bin/python bench/bench_extrapolation.py [--limit N] [--no-refit] [--steps 10] [--glyphs]
                                                  [--option NAME=VALUE ...]

On the demo pair (elephant-16 -> elephant-19 rearing up 75 degrees, as scripts/demo.py builds it)
and on the 57 real pairs of bench/bench_2d.py: flipped triangles at t = -0.5 / 1.5 of

- the closed form with the paper's linear stretch and with the log stretch (core.engine.stretch),
  one-directional source -> target (as a one-way morph extrapolates without the wrapper);
- core.planar.ExtrapolatedMorph (the nearer end, rotations refitted) with the linear stretch and
  with the default "auto" (= log outside [0, 1]);

and, unless --no-refit, the same after the flip-free symmetric Dirichlet refit of the finished mesh
(core.planar.distortion.refit_both, angle floor = the mesh's smallest angle): its CPU time, the
median stretch of the maps and the minimum angle before / after.  In-between flips (t = 0.1..0.9,
flip-free default) are counted too.  CPU seconds of this process.  ``--glyphs``: instead, the glyph
pairs of bench/bench_glyphs.py at text resolution 4 and Detail 8 (Morph Curves' defaults, by
core.compatible_islands), without the refit.  ``--option``: a compatible_triangulation option
(e.g. refit=True, the refit before the splitting and smoothing), as in bench/bench_2d.py.
"""
from __future__ import annotations

import argparse
import ast
import pathlib
import sys
import time
import warnings

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
sys.path.insert(0, str(ROOT / "tests"))

from bench_2d import SHARED, _pairs_file, load_polygon  # noqa: E402
from glyph_data import glyph_outlines  # noqa: E402

from core import (  # noqa: E402
    ARAPInterpolator,
    ExtrapolatedMorph,
    compatible_islands,
    compatible_triangulation_from_contours,
)
from core.planar.distortion import refit_both, stretch  # noqa: E402
from core.planar.flip_free import flip_free_interpolator, most_flipped  # noqa: E402
from core.planar.triangulate import triangle_angles  # noqa: E402

OUT = (-0.5, 1.5)
GLYPH_PAIRS = [("i", "j"), ("O", "Q"), ("A", "R"), ("B", "8"), ("mix", "nit"), ("e", "o")]
MODES = ("closed linear", "closed log", "wrapped linear", "default")


def demo_pair():
    d = ROOT / "tests" / "data" / "2d" / "shape_structure_2d"
    a, b = (np.loadtxt(d / f"{n}_points.txt") * 6.0 for n in ("elephant-16", "elephant-19"))
    g = np.deg2rad(-75.0)
    b = (b - b.mean(0)) @ np.array([[np.cos(g), np.sin(g)], [-np.sin(g), np.cos(g)]]) + b.mean(0)
    return a, b


def real_pairs(limit):
    out = []
    for pairs in (SHARED / "PAIRS.txt", SHARED / "shape_structure_more" / "PAIRS.txt"):
        for A, B in _pairs_file(pairs)[:limit]:
            a, b = load_polygon(A), load_polygon(B)
            if a is not None and b is not None:
                out.append((f"{A} -> {B}", a, b))
    return out


def triangulation(a, b, options):
    """(P, Q, T, boundary vertex count) of one outline each, or of lists of glyph outlines (their
    boundary vertices are not numbered first: no count, no refit)."""
    if isinstance(a, list):
        r = compatible_islands(a, b, detail=8.0)
        return r.source_points, r.target_points, r.triangles, None
    ct = compatible_triangulation_from_contours(a, b, **options)
    return ct.source_points, ct.target_points, ct.triangles, len(ct.boundary)


def min_angle(P, Q, T):
    return float(np.degrees(min(triangle_angles(P, T).min(), triangle_angles(Q, T).min())))


def measure(P, Q, T, steps):
    """Extrapolation flips per mode, in-between flips of the flip-free default, distortion."""
    kw = dict(stretch="linear")
    morphs = {"closed linear": ARAPInterpolator(P, Q, T, **kw), "closed log": ARAPInterpolator(P, Q, T, stretch="log"),
              "wrapped linear": ExtrapolatedMorph(ARAPInterpolator(P, Q, T, **kw), steps=steps)}
    choice = flip_free_interpolator(P, Q, T)
    morphs["default"] = ExtrapolatedMorph(choice.interpolator, steps=steps)
    t0 = time.process_time()
    flips = {k: tuple(m.flipped(t) for t in OUT) for k, m in morphs.items()}
    return dict(flips=flips, inner=most_flipped(choice.interpolator), ms=1e3 * (time.process_time() - t0) / 8,
                angle=min_angle(P, Q, T), stretch=float(np.median(stretch(P, Q, T))))


def fmt(f):
    return f"{f[0]} / {f[1]}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--limit", type=int, default=0, help="at most this many pairs per pairs file")
    ap.add_argument("--no-refit", action="store_true")
    ap.add_argument("--steps", type=int, default=10, help="local/global steps of the rotation refit")
    ap.add_argument("--glyphs", action="store_true", help="the glyph pairs instead of the real pairs")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a compatible_triangulation option, e.g. refit=True (repeatable)")
    args = ap.parse_args(argv)
    options = {k: ast.literal_eval(v) for k, _, v in (o.partition("=") for o in args.option)}
    if args.glyphs:
        cases = [(f'"{a}" -> "{b}"', glyph_outlines(a, 4), glyph_outlines(b, 4)) for a, b in GLYPH_PAIRS]
    else:
        cases = [("demo: elephant-16 -> elephant-19 rearing", *demo_pair())] + real_pairs(args.limit or None)
    refit = not (args.no_refit or args.glyphs)
    head = ["pair", "vertices", "triangulation s", "min angle", "median stretch", *MODES, "in-between flips"]
    if refit:
        head += ["refit s", "min angle", "median stretch", "default", "in-between flips"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    rows = []
    for name, a, b in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            t0 = time.process_time()
            try:
                P, Q, T, n = triangulation(a, b, options)
            except ValueError as exc:
                print(f"| {name} | error: {str(exc)[:80]} |")
                continue
        t_tri = time.process_time() - t0
        r = measure(P, Q, T, args.steps)
        r["tri_s"] = t_tri
        cells = [name, len(P), f"{t_tri:.2f}", f"{r['angle']:.1f}", f"{r['stretch']:.2f}",
                 *(fmt(r["flips"][k]) for k in MODES), r["inner"]]
        if refit:
            t0 = time.process_time()
            P2, Q2 = refit_both(P, Q, T, n)
            r["refit_s"] = time.process_time() - t0
            r["after"] = measure(P2, Q2, T, args.steps)
            ra = r["after"]
            cells += [f"{r['refit_s']:.2f}", f"{ra['angle']:.1f}", f"{ra['stretch']:.2f}", fmt(ra["flips"]["default"]),
                      ra["inner"]]
        rows.append(r)
        print("| " + " | ".join(str(c) for c in cells) + " |", flush=True)
    summary(rows, refit)


def summary(rows, refit):
    print()
    print(f"Over {len(rows)} pairs: pairs with 0 flips at t = -0.5 / 1.5, total flipped triangles at -0.5 / 1.5")
    print()
    print("| mode | pairs with 0 flips | flipped triangles |")
    print("|---|---|---|")
    sets = [(k, [r["flips"][k] for r in rows]) for k in MODES]
    if refit:
        sets.append(("default after the refit", [r["after"]["flips"]["default"] for r in rows]))
    for k, f in sets:
        f = np.array(f)
        print(f"| {k} | {fmt((f == 0).sum(axis=0))} | {fmt(f.sum(axis=0))} |")
    inner = sum(r["inner"] > 0 for r in rows)
    print(f"\nin-between flips (flip-free default): {inner} pairs flip; median extrapolated frame "
          f"{np.median([r['ms'] for r in rows]):.1f} ms (mean over the 4 modes)")
    if refit:
        a0 = sum(r["angle"] >= 10.0 for r in rows)
        a1 = sum(r["after"]["angle"] >= 10.0 for r in rows)
        s0 = np.median([r["stretch"] for r in rows])
        s1 = np.median([r["after"]["stretch"] for r in rows])
        red = np.median([1 - r["after"]["stretch"] / r["stretch"] for r in rows])
        inner1 = sum(r["after"]["inner"] > 0 for r in rows)
        print(f"refit: min angle >= 10 deg on {a0} -> {a1} pairs; median of the median stretch {s0:.2f} -> {s1:.2f} "
              f"(median reduction {100 * red:.0f}%); in-between flips on {inner} -> {inner1} pairs; "
              f"refit time median {np.median([r['refit_s'] for r in rows]):.2f} s, "
              f"worst {max(r['refit_s'] for r in rows):.2f} s (triangulation in the same run: median "
              f"{np.median([r['tri_s'] for r in rows]):.2f} s, worst {max(r['tri_s'] for r in rows):.2f} s)")


if __name__ == "__main__":
    main()
