"""ARAP Morph demo: morph built-in sample shapes and compare ARAP with linear blending.

Prints, per pair: vertices, simplices, precompute time, per-frame time, flipped
simplices and rigidity error of ARAP vs plain linear vertex blending.
"""
import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from core import ARAPInterpolator, signed_volumes  # noqa: E402
from core.primitives import bend, tetra_box, triangle_grid, twist  # noqa: E402


def sample_pairs():
    """Built-in pairs: a 2D strip bent by 270 degrees, a 3D bar bent and twisted."""
    p, t = triangle_grid(81, 9, 10.0, 1.0)
    p = p - [0, 0.5]
    yield "2D strip, bent 270 deg", p, bend(p, np.deg2rad(270)), t
    p, t = tetra_box(41, 5, 5, (10.0, 1.0, 1.0))
    p = p - [0, 0.5, 0.5]
    yield "3D bar, twisted 90 + bent 180 deg", p, bend(twist(p, np.pi / 2), np.pi), t


def report(name, p, q, t, ts=np.linspace(0, 1, 11)):
    t0 = time.perf_counter()
    arap = ARAPInterpolator(p, q, t)
    setup = time.perf_counter() - t0
    lin = ARAPInterpolator(p, q, t, rotation="linear")
    t0 = time.perf_counter()
    frames = arap.frames(ts)
    per_frame = (time.perf_counter() - t0) / len(ts)
    lframes = lin.frames(ts)
    vol0 = signed_volumes(p, t).sum()
    print(f"\n{name}: {len(p)} vertices, {len(t)} simplices; precompute {setup * 1e3:.1f} ms, "
          f"{per_frame * 1e3:.2f} ms per frame")
    print(f"{'t':>5} | {'flipped ARAP':>12} {'linear':>7} | {'rigidity ARAP':>13} {'linear':>8} | "
          f"{'size ARAP':>9} {'linear':>7}")
    for x, va, vl in zip(ts, frames, lframes):
        print(f"{x:5.2f} | {arap.flipped(va):>12d} {lin.flipped(vl):>7d} | {arap.rigidity(va):>13.4f} "
              f"{arap.rigidity(vl):>8.4f} | {signed_volumes(va, t).sum() / vol0:>9.3f} "
              f"{signed_volumes(vl, t).sum() / vol0:>7.3f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.parse_args(argv)
    print("ARAP Morph demo -- as-rigid-as-possible shape interpolation vs linear vertex blending")
    for pair in sample_pairs():
        report(*pair)


if __name__ == "__main__":
    main()
