"""Benchmark of the 2D pipeline (paper §3.1): correspondence, initial triangulation, overlay,
smoothing/splitting, for the real pairs of ../shared/data/2d/PAIRS.txt and synthetic contours.

    .venv/bin/python bench/bench_2d.py [--quick] [--no-large] [--no-morph]

Prints a markdown table.  Targets: each real pair <= 5 s end to end, 1000-vertex
contours <= 15 s, minimum angle after smoothing >= 10 deg on every real pair, Steiner points
<= 5x the boundary vertex count.  Target misses are flagged with '!'.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core.planar.compatible import compatible_triangulation  # noqa: E402
from core.planar.contours import match_contours  # noqa: E402
from core.planar.overlay import overlay_triangulations  # noqa: E402
from core.planar.triangulate import constrained_delaunay, ear_clipping, min_angle  # noqa: E402

SHARED = ROOT.parent / "shared" / "data" / "2d"
BUNDLED = ROOT / "tests" / "data" / "2d" / "shape_structure_2d"


def pairs():
    txt = SHARED / "PAIRS.txt"
    if not txt.is_file():
        return [("horse-1", "horse-17"), ("elephant-16", "elephant-19"), ("stef-04", "stef-08")]
    out = []
    for line in txt.read_text().splitlines():
        f = line.split()
        if f and f[0].rstrip(".").isdigit() and "->" in f:
            out.append((f[1], f[3]))
    return out


def load_ss(name):
    p = SHARED / "shape_structure_2d" / "polygons" / f"{name}_points.npy"
    if p.is_file():
        return np.load(p)
    q = BUNDLED / f"{name}_points.txt"
    return np.loadtxt(q) if q.is_file() else None


def load_mpeg7(name, full=False):
    p = SHARED / "mpeg7_ce_shape1" / "contours" / (f"{name}.npy" if full else f"{name}_n256.npy")
    return np.load(p) if p.is_file() else None


def synthetic(n, seed):
    """A smooth five-armed blob with n vertices, roughly uniform in angle with 20% jitter; seed 0
    and 1 differ in arm amplitude, phase and aspect ratio."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(-0.2, 0.2, n)) * (2 * np.pi / n)
    arms = 5
    r = 1.0 + (0.35 + 0.1 * seed) * np.cos(arms * t + 0.3 * seed) + 0.1 * np.cos(2 * t + seed)
    return np.column_stack([r * np.cos(t), (1.0 + 0.2 * seed) * r * np.sin(t)])


def count_morph_flips(ct):
    from core import ARAPInterpolator, count_flipped
    morph = ARAPInterpolator(ct.source_points, ct.target_points, ct.triangles)
    return sum(count_flipped(morph(t), ct.triangles) for t in np.linspace(0.1, 0.9, 9))


def run_case(label, a, b, *, count=None, morph=True, real=True, ear=True, **kw):
    t0 = time.perf_counter()
    a2, b2 = match_contours(a, b, count=count)
    t_match = time.perf_counter() - t0
    ct = compatible_triangulation(a2, b2, **kw)
    s = ct.stats
    total = t_match + s["time_total"]
    n = ct.n_boundary
    row = {
        "case": label, "N/M": f"{len(a)}/{len(b)}", "n": n,
        "t_match": t_match, "t_tri": s["time_triangulate"], "t_overlay": s["time_overlay"],
        "t_smooth+split": s["time_smooth"] + s["time_split"], "t_total": total,
        "tris": len(ct.triangles), "steiner_ov": s["steiner_overlay"], "steiner": ct.n_steiner,
        "ang_cdt": s["min_angle_initial"], "ang_ov": s["min_angle_overlay"],
        "ang_smooth": s["min_angle_smoothed"], "ang_final": s["min_angle_final"],
        "min_area_rel": s.get("min_area_relative"), "coarse": s.get("coarse_boundary"),
    }
    # Fig. 7: plain independent CDTs (the paper's scheme) and ear clipping, overlay only
    ov = overlay_triangulations(a2, b2, constrained_delaunay(a2), constrained_delaunay(b2))
    row["cdt_steiner_ov"] = ov.n_steiner
    row["cdt_ang_ov"] = min(min_angle(ov.points_a, ov.triangles), min_angle(ov.points_b, ov.triangles))
    if ear:
        t1 = time.perf_counter()
        ov = overlay_triangulations(a2, b2, ear_clipping(a2), ear_clipping(b2))
        row["ear_steiner_ov"] = ov.n_steiner
        row["ear_ang_ov"] = min(min_angle(ov.points_a, ov.triangles), min_angle(ov.points_b, ov.triangles))
        row["t_ear"] = time.perf_counter() - t1
    row["flips"] = count_morph_flips(ct) if morph else None
    flags = []
    if real and total > 5.0:
        flags.append("time>5s")
    if not real and n <= 1200 and len(a) == 1000 and total > 15.0:
        flags.append("time>15s")
    if real and row["ang_final"] < 10.0:
        flags.append("angle<10")
    if ct.n_steiner > 5 * n:
        flags.append("steiner>5n")
    if row["flips"]:
        flags.append("morph flips")
    if row["min_area_rel"] is not None and row["min_area_rel"] <= 1e-12:
        flags.append("degenerate (engine rejects)")
    row["flags"] = ",".join(flags)
    return row


COLS = [("case", "{}"), ("N/M", "{}"), ("n", "{}"), ("coarse", "{}"), ("t_match", "{:.2f}"), ("t_tri", "{:.2f}"),
        ("t_overlay", "{:.2f}"), ("t_smooth+split", "{:.2f}"), ("t_total", "{:.2f}"),
        ("tris", "{}"), ("steiner_ov", "{}"), ("steiner", "{}"), ("ang_cdt", "{:.2f}"),
        ("ang_ov", "{:.3f}"), ("ang_smooth", "{:.2f}"), ("ang_final", "{:.2f}"),
        ("cdt_steiner_ov", "{}"), ("cdt_ang_ov", "{:.3f}"), ("ear_steiner_ov", "{}"), ("ear_ang_ov", "{:.3f}"),
        ("flips", "{}"), ("min_area_rel", "{:.1e}"), ("flags", "{}")]


def print_header():
    print("| " + " | ".join(c for c, _ in COLS) + " |")
    print("|" + "---|" * len(COLS))


def print_row(row):
    cells = []
    for c, f in COLS:
        v = row.get(c)
        cells.append("-" if v is None else f.format(v))
    print("| " + " | ".join(cells) + " |", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="real shape-structure pairs only")
    ap.add_argument("--no-large", action="store_true", help="skip the 5000-vertex case")
    ap.add_argument("--no-morph", action="store_true", help="skip the ARAP flip check")
    ap.add_argument("--count", type=int, default=200,
                    help="matched vertex count for the MPEG-7 contours (default 200)")
    args = ap.parse_args(argv)
    morph = not args.no_morph
    print_header()
    for A, B in pairs():
        a, b = load_ss(A), load_ss(B)
        if a is not None and b is not None:
            print_row(run_case(f"ss {A}->{B}", a, b, morph=morph))
    if not args.quick:
        for A, B in pairs():
            a, b = load_mpeg7(A), load_mpeg7(B)
            if a is not None and b is not None:
                print_row(run_case(f"mpeg7 {A}->{B} (n256, count={args.count})", a, b,
                                   count=args.count, morph=morph))
        sizes = [100, 1000] + ([] if args.no_large else [5000])
        for n in sizes:
            a, b = synthetic(n, 0), synthetic(n, 1)
            print_row(run_case(f"synthetic {n}", a, b, morph=morph and n <= 1000, real=False,
                               ear=n <= 1000))


if __name__ == "__main__":
    main()
