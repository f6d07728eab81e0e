"""Benchmark of the 2D pipeline (paper §3.1): boundary correspondence, compatible triangulation and
the ARAP morph of the result, on the shared pairs, simple hand-made outlines, full-resolution
pixel contours and synthetic contours.

    .venv/bin/python bench/bench_2d.py [--set shared,more,simple,dense,synthetic] [--no-morph]
                                       [--case "deer-4 -> deer-8"] [--option kernel="compiled"]

Prints one markdown row per case, then a table of the targets with the measured figures:

- shared + more pairs (7 + 50 real pairs, 100-300 boundary points): every pair valid or a
  specific message; 0 flipped triangles at t = 0.1 ... 0.9 (one-directional and symmetric
  morph, paper §2.3); minimum angle >= 10 deg in both shapes on >= 95% of the pairs (also
  counted against the sharpest outline corner and against :func:`fan_bound`, the most any
  triangulation of the matched outlines can reach); <= 2 s
  median and <= 5 s worst; Steiner points <= 5x the boundary count;
- simple outlines: U -> T <= 1 s, >= 10 deg, <= 800 vertices; I -> L and square -> quad
  <= 0.5 s and <= 300 vertices;
- full-resolution MPEG-7 contours (2,000-4,400 points): <= 10 s, 0 flips, >= 10 deg.

``--option kernel="compiled"`` measures the compiled vertex smoothing (what the add-on runs, its
kernels cached on disk); it is compiled in a warm-up before the first case.
Times are CPU seconds of this process (``time.process_time``), so that runs on a shared machine
stay comparable; the wall time is printed beside them.
"""
from __future__ import annotations

import argparse
import ast
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from core import ARAPInterpolator, count_flipped  # noqa: E402
from core.planar.compatible import check_compatible, compatible_triangulation  # noqa: E402
from core.planar.contours import match_contours  # noqa: E402

SHARED = ROOT.parent / "shared" / "data" / "2d"
BUNDLED = ROOT / "tests" / "data" / "2d" / "shape_structure_2d"
TS = np.linspace(0.1, 0.9, 9)

SIMPLE = {
    "I": [[0, 0], [1, 0], [1, 4], [0, 4]],
    "L": [[0, 0], [3, 0], [3, 1], [1, 1], [1, 4], [0, 4]],
    "square": [[0, 0], [1, 0], [1, 1], [0, 1]],
    "quad": [[0, 0], [2, 0.3], [1.6, 1.5], [0.2, 1.1]],
    "U": [[0, 0], [3, 0], [3, 4], [2, 4], [2, 1], [1, 1], [1, 4], [0, 4]],
    "T": [[1, 0], [2, 0], [2, 3], [3.5, 3], [3.5, 4], [-0.5, 4], [-0.5, 3], [1, 3]],
}
SIMPLE_TARGETS = {("I", "L"): (0.5, 300, None), ("square", "quad"): (0.5, 300, None),
                  ("U", "T"): (1.0, 800, 10.0)}


def _pairs_file(path):
    out = []
    if not path.is_file():
        return out
    for line in path.read_text().splitlines():
        f = line.split()
        if "->" in f:
            k = f.index("->")
            out.append((f[k - 1], f[k + 1]))
    return out


def load_polygon(name):
    for p in (SHARED / "shape_structure_2d" / "polygons" / f"{name}_points.npy",
              SHARED / "shape_structure_more" / "polygons" / f"{name}_points.npy"):
        if p.is_file():
            return np.load(p)
    q = BUNDLED / f"{name}_points.txt"
    return np.loadtxt(q) if q.is_file() else None


def load_mpeg7(name):
    p = SHARED / "mpeg7_ce_shape1" / "contours" / f"{name}.npy"
    return np.load(p) if p.is_file() else None


def synthetic(n, seed):
    """A smooth five-armed blob with n vertices, roughly uniform in angle with 20% jitter; seed 0
    and 1 differ in arm amplitude, phase and aspect ratio."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(-0.2, 0.2, n)) * (2 * np.pi / n)
    r = 1.0 + (0.35 + 0.1 * seed) * np.cos(5 * t + 0.3 * seed) + 0.1 * np.cos(2 * t + seed)
    return np.column_stack([r * np.cos(t), (1.0 + 0.2 * seed) * r * np.sin(t)])


def sharpest_corner(*outlines):
    """Smallest interior angle (degrees) of the outlines' corners: no triangulation of the
    outlines has a larger minimum angle."""
    out = 180.0
    for p in outlines:
        p = np.asarray(p, float)
        u, v = np.roll(p, -1, axis=0) - p, np.roll(p, 1, axis=0) - p
        ang = np.degrees(np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], (u * v).sum(1))) % 360.0
        if ang.sum() > 180.0 * len(p):      # clockwise: the interior is on the other side
            ang = 360.0 - ang
        out = min(out, float(ang.min()))
    return out


def fan_bound(a, b):
    """Largest minimum angle (degrees) any compatible triangulation of the matched outlines can
    have: the k triangles at boundary vertex i are the same in both shapes and split its corner
    angles c_a, c_b, each piece below 180 deg, so k >= floor(c / 180) + 1 in either shape and
    the smallest piece is at most min(c_a, c_b) / k (a corner sharp in one shape where the other
    is straight must be split in two)."""
    def corners(p):
        p = np.asarray(p, float)
        u, v = np.roll(p, -1, axis=0) - p, np.roll(p, 1, axis=0) - p
        ang = np.degrees(np.arctan2(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0], (u * v).sum(1))) % 360.0
        return 360.0 - ang if ang.sum() > 180.0 * len(p) else ang
    ca, cb = corners(a), corners(b)
    k = np.maximum(np.floor(ca / 180.0), np.floor(cb / 180.0)) + 1
    return float((np.minimum(ca, cb) / k).min())


def morph_flips(ct, symmetric):
    """Flipped or degenerate triangles summed over t = 0.1 ... 0.9, and CPU ms per frame."""
    t0 = time.process_time()
    morph = ARAPInterpolator(ct.source_points, ct.target_points, ct.triangles, symmetric=symmetric)
    flips = sum(count_flipped(morph(t), ct.triangles) for t in TS)
    return flips, 1e3 * (time.process_time() - t0) / len(TS)


def run_case(group, label, a, b, *, morph=True, **kw):
    row = {"group": group, "case": label, "N/M": f"{len(a)}/{len(b)}"}
    c0, w0 = time.process_time(), time.perf_counter()
    try:
        a2, b2, info = match_contours(a, b, return_info=True)
        ct = compatible_triangulation(a2, b2, **kw)
        check_compatible(ct)
    except (ValueError, AssertionError) as exc:
        row.update(time=time.process_time() - c0, wall=time.perf_counter() - w0,
                   error=f"{type(exc).__name__}: {exc}"[:90])
        return row
    s = ct.stats
    row.update(time=time.process_time() - c0, wall=time.perf_counter() - w0, n=ct.n_boundary,
               verts=len(ct.source_points), steiner=ct.n_steiner, angle=s["min_angle_final"],
               coarse=s.get("coarse_boundary"), mirror=info["mirror_ratio"],
               area=s["min_area_relative"], corner=sharpest_corner(a2, b2), fan=fan_bound(a2, b2))
    if morph:
        row["flips"], row["ms_frame"] = morph_flips(ct, False)
        row["flips_sym"], row["ms_frame_sym"] = morph_flips(ct, True)
    return row


COLS = [("group", "{}"), ("case", "{}"), ("N/M", "{}"), ("n", "{}"), ("coarse", "{}"),
        ("time", "{:.2f}"), ("wall", "{:.2f}"), ("verts", "{}"), ("steiner", "{}"), ("angle", "{:.1f}"),
        ("corner", "{:.1f}"), ("fan", "{:.1f}"), ("area", "{:.0e}"), ("flips", "{}"), ("flips_sym", "{}"),
        ("ms_frame", "{:.1f}"), ("ms_frame_sym", "{:.1f}"), ("mirror", "{:.2f}"), ("error", "{}")]


def print_row(row):
    cells = ["-" if row.get(c) is None else f.format(row[c]) for c, f in COLS]
    print("| " + " | ".join(cells) + " |", flush=True)


def _share(ok, total):
    return f"{ok}/{total}"


def targets(rows):
    """(target, measured, met) lines for the summary table."""
    out = []
    real = [r for r in rows if r["group"] in ("shared", "more")]
    if real:
        good = [r for r in real if "error" not in r]
        times = np.array([r["time"] for r in real])
        out.append(("real pairs: valid or a specific message", _share(len(good), len(real)) + " valid",
                    all("error" not in r or "ValueError" in r["error"] for r in real)))
        if good and "flips" in good[0]:
            f1 = sum(r["flips"] > 0 for r in good)
            fs = sum(r["flips_sym"] > 0 for r in good)
            out.append(("real pairs: 0 flips at t = 0.1..0.9 (one-directional)",
                        f"{f1} pairs flip", f1 == 0))
            out.append(("real pairs: 0 flips at t = 0.1..0.9 (symmetric)", f"{fs} pairs flip", fs == 0))
            ms = np.median([r["ms_frame"] for r in good])
            mss = np.median([r["ms_frame_sym"] for r in good])
            out.append(("cost per frame, symmetric / one-directional (median ms)", f"{mss:.1f} / {ms:.1f}", True))
        ang = sum(r["angle"] >= 10.0 for r in good)
        out.append((">= 10 deg on >= 95% of the pairs", _share(ang, len(real)), ang >= 0.95 * len(real)))
        ang_c = sum(r["angle"] >= min(10.0, r["corner"]) - 0.05 for r in good)
        out.append((">= min(10 deg, sharpest outline corner) on >= 95% of the pairs", _share(ang_c, len(real)),
                    ang_c >= 0.95 * len(real)))
        ang_f = sum(r["angle"] >= min(10.0, r["fan"]) - 0.05 for r in good)
        out.append((">= min(10 deg, fan bound of the matched outlines) on >= 95% of the pairs",
                    _share(ang_f, len(real)), ang_f >= 0.95 * len(real)))
        out.append(("<= 2 s median, <= 5 s worst", f"{np.median(times):.2f} / {times.max():.2f} s",
                    np.median(times) <= 2.0 and times.max() <= 5.0))
        st = sum(r["steiner"] <= 5 * r["n"] for r in good)
        out.append(("Steiner <= 5x boundary", _share(st, len(good)), st == len(good)))
    for r in rows:
        if r["group"] == "simple" and "error" not in r:
            key = tuple(r["case"].split(" -> "))
            tt, vmax, amin = SIMPLE_TARGETS[key]
            met = r["time"] <= tt and r["verts"] <= vmax and (amin is None or r["angle"] >= amin)
            want = f"{r['case']}: <= {tt} s, <= {vmax} vertices" + (f", >= {amin:.0f} deg" if amin else "")
            out.append((want, f"{r['time']:.2f} s, {r['verts']} vertices, {r['angle']:.1f} deg", met))
    dense = [r for r in rows if r["group"] == "dense"]
    if dense:
        good = [r for r in dense if "error" not in r]
        worst = max(r["time"] for r in dense)
        flips = sum(r.get("flips", 0) for r in good)
        ang = min((r["angle"] for r in good), default=float("nan"))
        out.append(("full-resolution contours: <= 10 s, 0 flips, >= 10 deg",
                    f"{len(good)}/{len(dense)} valid, worst {worst:.1f} s, {flips} flips, min {ang:.1f} deg",
                    len(good) == len(dense) and worst <= 10.0 and flips == 0 and ang >= 10.0))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", default="shared,more,simple,dense",
                    help="comma-separated: shared, more, simple, dense, synthetic")
    ap.add_argument("--no-morph", action="store_true", help="skip the ARAP flip check")
    ap.add_argument("--limit", type=int, default=0, help="at most this many pairs per set")
    ap.add_argument("--case", action="append", default=[], metavar="SUBSTRING",
                    help="only the cases whose label (e.g. 'deer-4 -> deer-8') contains this "
                         "(repeatable)")
    ap.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                    help="a compatible_triangulation option, e.g. collapse=True (repeatable)")
    args = ap.parse_args(argv)
    options = {}
    for item in args.option:
        name, _, value = item.partition("=")
        options[name] = ast.literal_eval(value)
    sets = args.set.split(",")
    morph = not args.no_morph
    t0 = time.perf_counter()
    compatible_triangulation([[0, 0], [1, 0], [1, 1], [0, 1]], [[0, 0], [2, 0], [2, 1], [0, 1]], **options)
    print(f"warm-up (a square; compiles the smoothing kernel if options pick it): "
          f"{time.perf_counter() - t0:.2f} s\n")
    print("| " + " | ".join(c for c, _ in COLS) + " |")
    print("|" + "---|" * len(COLS))
    rows = []

    def run(*a):
        if args.case and not any(c in a[1] for c in args.case):
            return
        rows.append(run_case(*a, morph=morph, **options))
        print_row(rows[-1])

    lim = args.limit or None
    if "shared" in sets:
        for A, B in _pairs_file(SHARED / "PAIRS.txt")[:lim]:
            a, b = load_polygon(A), load_polygon(B)
            if a is not None and b is not None:
                run("shared", f"{A} -> {B}", a, b)
    if "more" in sets:
        for A, B in _pairs_file(SHARED / "shape_structure_more" / "PAIRS.txt")[:lim]:
            a, b = load_polygon(A), load_polygon(B)
            if a is not None and b is not None:
                run("more", f"{A} -> {B}", a, b)
    if "simple" in sets:
        for A, B in SIMPLE_TARGETS:
            run("simple", f"{A} -> {B}", np.array(SIMPLE[A], float), np.array(SIMPLE[B], float))
    if "dense" in sets:
        for A, B in [("horse-10", "horse-17"), ("elephant-16", "elephant-19"), ("stef-04", "stef-08")][:lim]:
            a, b = load_mpeg7(A), load_mpeg7(B)
            if a is not None and b is not None:
                run("dense", f"{A} -> {B}", a, b)
    if "synthetic" in sets:
        for n in (100, 1000):
            run("synthetic", f"synthetic {n}", synthetic(n, 0), synthetic(n, 1))
    print()
    print("| target | measured | met |")
    print("|---|---|---|")
    for want, got, met in targets(rows):
        print(f"| {want} | {got} | {'yes' if met else 'NO'} |")


if __name__ == "__main__":
    main()
