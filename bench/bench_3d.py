"""Benchmark of the 3D pipeline: horse and elephant, volume and surface mode.

Prints a table: tetrahedralisation, embedding, target deformation, factorisation, total
precompute, per-frame time and peak memory (max RSS of a fresh process per case, so the C++
fTetWild allocations are included).  Auto mode (``horse:auto``, ``elephant:auto``) shows the mode
it used.  Needs ../shared/data (Sumner & Popović meshes, not shipped).

    .venv/bin/python bench/bench_3d.py                 # all four cases
    .venv/bin/python bench/bench_3d.py --cases horse:volume elephant:surface
    .venv/bin/python bench/bench_3d.py --edge-length 0.06 --envelope 3e-3

Targets: horse volume precompute <= 60 s and <= 20 ms/frame; elephant volume <= 3 min
and <= 40 ms/frame; surface mode <= 5 s precompute and <= 40 ms/frame for the elephant.
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import resource
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "3d"
CASES = {
    "horse": (DATA / "sumner_horse_poses" / "horse_ref.obj", DATA / "sumner_horse_poses" / "horse-03.obj"),
    "elephant": (DATA / "sumner_elephant_poses_cragl" / "elephant-poses.obj",
                 DATA / "sumner_elephant_poses_cragl" / "9.obj"),
}
TARGETS = {  # (precompute s, ms per frame)
    ("horse", "volume"): (60.0, 20.0),
    ("horse", "surface"): (5.0, 40.0),
    ("elephant", "volume"): (180.0, 40.0),
    ("elephant", "surface"): (5.0, 40.0),
    ("horse", "auto"): (60.0, 20.0),      # Volume mode expected (closed surface)
    ("elephant", "auto"): (180.0, 40.0),  # Surface mode expected after tetrahedralising (ears dropped)
}


def run_case(name: str, mode: str, edge_length, envelope, frames: int) -> dict:
    sys.path.insert(0, str(ROOT))
    import numpy as np

    from core import VolumeMorph, read_obj
    from core.volume.tetra import tet_volumes

    src, tgt = CASES[name]
    S, F = read_obj(src)
    T, _ = read_obj(tgt)
    t0 = time.perf_counter()
    m = VolumeMorph(S, T, F, mode=mode, edge_length=edge_length if mode != "surface" else None,
                    envelope=envelope)
    pre = time.perf_counter() - t0
    ts = np.linspace(0.0, 1.0, frames)
    m(0.5)  # warm-up
    calls = []
    for t in ts:
        t0 = time.perf_counter()
        m(t)
        calls.append(time.perf_counter() - t0)
    per_call = float(np.median(calls))  # median: the machine is shared
    t0 = time.perf_counter()
    m.frames(ts)
    per_frame_batch = (time.perf_counter() - t0) / frames
    tim = m.report.timings
    inv = [m.inverted_tets(t) for t in (0.25, 0.5, 0.75)]
    v0 = tet_volumes(m.tet_source, m.tets).sum()
    return {
        "case": name,
        "mode": mode,
        "used": m.mode,
        "vertices": int(S.shape[0]),
        "tet_vertices": int(m.tet_source.shape[0]),
        "tets": int(m.tets.shape[0]),
        "tetrahedralize": tim.get("tetrahedralize", 0.0),
        "embed": tim.get("embed", 0.0),
        "target_deform": tim.get("target_deform", 0.0) - tim.get("target_deform_factorize", 0.0),
        "factorize": tim.get("interpolator", 0.0) + tim.get("target_deform_factorize", 0.0),
        "precompute": pre,
        "ms_per_call": 1e3 * per_call,
        "ms_per_frame_batch": 1e3 * per_frame_batch,
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        "inverted_target": int(m.report.inverted_target_tets),
        "inverted_t": inv,
        "vol_ratio_05": float(tet_volumes(m.tet_morph(0.5), m.tets).sum() / v0),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=["horse:volume", "horse:surface",
                                                   "elephant:volume", "elephant:surface"])
    ap.add_argument("--edge-length", type=float, default=None,
                    help="volume mode tet edge length / bbox diagonal (default: core default)")
    ap.add_argument("--envelope", type=float, default=None, help="fTetWild envelope / bbox diagonal")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--json", help="also write the rows to this JSON file")
    ap.add_argument("--_child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._child:
        name, mode = args._child.split(":")
        print(json.dumps(run_case(name, mode, args.edge_length, args.envelope, args.frames)))
        return
    if not DATA.is_dir():
        sys.exit(f"{DATA} is not present: the benchmark needs ../shared/data")
    rows = []
    for case in args.cases:
        cmd = [sys.executable, __file__, "--_child", case, "--frames", str(args.frames)]
        if args.edge_length is not None:
            cmd += ["--edge-length", str(args.edge_length)]
        if args.envelope is not None:
            cmd += ["--envelope", str(args.envelope)]
        out = subprocess.run(cmd, capture_output=True, text=True, env=dict(os.environ))
        if out.returncode:
            print(f"{case}: FAILED\n{out.stderr}", file=sys.stderr)
            continue
        rows.append(json.loads(out.stdout.strip().splitlines()[-1]))
        print(f"done {case}: {rows[-1]['precompute']:.1f} s", file=sys.stderr, flush=True)
    head = ("case", "mode", "verts", "tet verts", "tets", "tetra s", "embed s", "deform s",
            "factor s", "precomp s", "ms/frame (median)", "ms/frame frames()", "peak MB", "inv tgt",
            "inv t=.25/.5/.75", "vol(0.5)", "target")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        pre_t, frame_t = TARGETS[r["case"], r["mode"]]
        ok = r["precompute"] <= pre_t and r["ms_per_call"] <= frame_t
        mode = r["mode"] + (f" → {r['used']}" if r["used"] != r["mode"] else "")
        lines.append(
            f"| {r['case']} | {mode} | {r['vertices']} | {r['tet_vertices']} | {r['tets']} | "
            f"{r['tetrahedralize']:.1f} | {r['embed']:.2f} | {r['target_deform']:.2f} | "
            f"{r['factorize']:.2f} | {r['precompute']:.1f} | {r['ms_per_call']:.1f} | "
            f"{r['ms_per_frame_batch']:.1f} | {r['peak_mb']:.0f} | {r['inverted_target']} | "
            f"{'/'.join(map(str, r['inverted_t']))} | {r['vol_ratio_05']:.3f} | "
            f"{'met' if ok else 'MISSED'} (<= {pre_t:.0f} s, <= {frame_t:.0f} ms) |"
        )
    print("\n".join(lines))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
