"""Benchmark of pose sequences: ARAPSequence through m + 1 keys against the pair morph on the same mesh.

For every case, measured in one process, interleaved, as CPU time of this process (the machine
is shared: wall-clock times swing 2-3x with the other jobs, CPU times much less; still, only the
ratios of one run mean something):

* pair set-up: ARAPInterpolator(K_0, K_m);
* maps per key: the per-key work a sequence adds (key_maps and key_parameters for one more key:
  maps from K_0, polar decomposition, rotation logarithms, branch choice);
* sequence set-up: ARAPSequence(K_0..K_m), target <= 1.5 x pair + m x maps per key (best of a few
  constructions: a compiled pass is compiled once per process, in the first);
* ms per frame, single calls (pair(t) against seq(t), best of a few calls per t, median over t)
  and batched (frames()), target <= 1.2 x pair.

Usage:  .venv/bin/python bench/bench_sequence.py [--quick] [--keys M+1]
"""
import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from core import ARAPInterpolator, ARAPSequence, read_obj  # noqa: E402
from core.engine.primitives import bend, tetra_box, triangle_grid, twist  # noqa: E402
from core.engine.sequence import key_maps, key_parameters  # noqa: E402
from core.engine.topology import simplex_adjacency  # noqa: E402

HORSE = os.path.join(os.path.dirname(ROOT), "shared", "data", "3d", "sumner_horse_gallop_cragl")


def strip_keys(nx, ny, k):
    p, t = triangle_grid(nx, ny, nx / 10.0, ny / 10.0)
    p = p - [0, ny / 20.0]
    return [bend(p, np.deg2rad(a)) for a in np.linspace(0, 200, k)], t


def bar_keys(nx, ny, nz, k):
    p, t = tetra_box(nx, ny, nz, (nx / 10.0, ny / 10.0, nz / 10.0))
    p = p - [0, ny / 20.0, nz / 20.0]
    return [bend(twist(p, np.deg2rad(a)), np.deg2rad(1.3 * a)) for a in np.linspace(0, 90, k)], t


def horse_keys(k):
    """Gallop frames 1, 3, 5, 7 as surface-mode tet meshes (one apex tet per triangle)."""
    from core import VolumeSequence

    if not os.path.isdir(HORSE):
        return None
    keys = [read_obj(os.path.join(HORSE, f"{name}.obj")) for name in ("0001", "0003", "0005", "0007")][:k]
    seq = VolumeSequence([v for v, _ in keys], keys[0][1], mode="surface", check_self_intersections=False)
    return list(seq.tet_keys), seq.tets


def best_of(fn, repeat):
    out, best = None, np.inf
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return out, best


def run_case(keys, simplices, frames, repeat):
    m = len(keys) - 1
    adjacency = simplex_adjacency(simplices, len(keys[0]))
    pair_setup = seq_setup = maps = np.inf
    for _ in range(repeat):  # interleaved, best of
        pair, dt = best_of(lambda: ARAPInterpolator(keys[0], keys[-1], simplices), 1)
        pair_setup = min(pair_setup, dt)
        seq, dt = best_of(lambda: ARAPSequence(keys, simplices), 1)
        seq_setup = min(seq_setup, dt)
        _, dt = best_of(lambda: key_parameters(key_maps(np.stack(keys[:2]), simplices), adjacency), 1)
        maps = min(maps, dt)
    ts = np.linspace(0.03, 0.97, frames)
    per_pair, per_seq = [], []
    for x in ts:  # interleaved single frames, best of `repeat` each
        _, dt = best_of(lambda: pair(x), repeat)
        per_pair.append(dt)
        _, dt = best_of(lambda: seq(m * x), repeat)
        per_seq.append(dt)
    _, batch_pair = best_of(lambda: pair.frames(ts), repeat)
    _, batch_seq = best_of(lambda: seq.frames(m * ts), repeat)
    return {
        "n": len(keys[0]), "simplices": len(simplices), "m": m,
        "pair_setup": pair_setup, "maps": maps, "seq_setup": seq_setup,
        "setup_target": 1.5 * pair_setup + m * maps,
        "pair_frame": 1e3 * float(np.median(per_pair)), "seq_frame": 1e3 * float(np.median(per_seq)),
        "pair_batch": 1e3 * batch_pair / frames, "seq_batch": 1e3 * batch_seq / frames,
        "kernel": seq.kernel,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small meshes only (seconds)")
    ap.add_argument("--keys", type=int, default=4, help="key shapes per sequence (m + 1, default 4)")
    args = ap.parse_args()
    k = max(2, args.keys)
    if args.quick:
        cases = {"tri 10k": lambda: strip_keys(200, 50, k), "tet 5k": lambda: bar_keys(40, 12, 11, k)}
        frames, repeat = 9, 3
    else:
        cases = {
            "tri 100k": lambda: strip_keys(1000, 100, k),
            "tet 50k": lambda: bar_keys(100, 22, 22, k),
            "horse surface": lambda: horse_keys(k),
        }
        frames, repeat = 15, 3
    head = (f"{'case':14s} {'verts':>7s} {'simpl':>7s} {'m':>2s} {'pair s':>7s} {'maps/key s':>10s} "
            f"{'seq s':>7s} {'target s':>8s}  {'pair ms':>7s} {'seq ms':>7s} {'ratio':>5s}  "
            f"{'pair batch':>10s} {'seq batch':>9s} {'ratio':>5s} {'seq kernel':>10s}  targets")
    print(head)
    for name, build in cases.items():
        data = build()
        if data is None:
            print(f"{name:14s} skipped (shared data absent)")
            continue
        r = run_case(*data, frames, repeat)
        ok_setup = r["seq_setup"] <= r["setup_target"]
        ratio, batch_ratio = r["seq_frame"] / r["pair_frame"], r["seq_batch"] / r["pair_batch"]
        verdict = ("set-up met" if ok_setup else "set-up MISSED") + ", " + (
            "frame met" if ratio <= 1.2 else "frame MISSED") + ", " + (
            "batch met" if batch_ratio <= 1.2 else "batch MISSED")
        print(f"{name:14s} {r['n']:7d} {r['simplices']:7d} {r['m']:2d} {r['pair_setup']:7.2f} {r['maps']:10.2f} "
              f"{r['seq_setup']:7.2f} {r['setup_target']:8.2f}  {r['pair_frame']:7.1f} {r['seq_frame']:7.1f} "
              f"{ratio:5.2f}  {r['pair_batch']:10.1f} {r['seq_batch']:9.1f} {batch_ratio:5.2f} "
              f"{r['kernel']:>10s}  {verdict}")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()
