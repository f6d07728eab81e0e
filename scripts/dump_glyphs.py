"""Dump glyph outlines of Blender's built-in font to tests/data/2d/glyphs.npz.

Run with the bpy module (a separate process: bpy can be imported once per process):

    .venv/bin/python scripts/dump_glyphs.py [--out tests/data/2d/glyphs.npz] [--resolutions 4,12]

For every text below a text object is made with the built-in font ("Bfont", Blender's default
font; GPL-compatible), converted to a curve with ``Object.to_curve`` and every closed Bézier
spline sampled like the add-on samples curves (``res`` points per segment, the first at the
control point; 12 is Blender's default for text).  The file holds, per resolution RES and text
number I, ``rRES_tI_points`` (N, 2) float64 (x, y of all outlines, one after another) and
``rRES_tI_starts`` (k + 1,) int64 (outline j is ``points[starts[j]:starts[j + 1]]``), plus
``texts`` (the text strings), ``resolutions``, ``font`` and ``blender`` (version).  The file is
written to a temporary name and renamed on success.
"""
from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: The texts dumped (single glyphs and words for the island/hole tests).
TEXTS = ["i", "j", "O", "Q", "A", "R", "B", "8", "o", "e", "Tea", "Top", "bad", "pod", "pad", "bed", "mix", "wit",
         "nit"]


def sample_bezier(co, hl, hr, resolution):
    """Closed cubic Bézier spline (control points ``co`` with left/right handles) sampled with
    ``resolution`` points per segment, as Blender evaluates it."""
    p0, p1 = co, hr
    p2, p3 = np.roll(hl, -1, axis=0), np.roll(co, -1, axis=0)
    s = np.arange(resolution, dtype=np.float64)[None, :, None] / resolution
    pts = ((1 - s) ** 3 * p0[:, None] + 3 * (1 - s) ** 2 * s * p1[:, None]
           + 3 * (1 - s) * s ** 2 * p2[:, None] + s ** 3 * p3[:, None])
    return pts.reshape(-1, co.shape[1])


def text_outlines(bpy, text, resolution):
    """Closed outlines (list of (n, 2) arrays) of ``text`` in the built-in font."""
    cu = bpy.data.curves.new(name="glyph", type="FONT")
    cu.body = text
    cu.resolution_u = resolution
    ob = bpy.data.objects.new("glyph", cu)
    bpy.context.scene.collection.objects.link(ob)
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    curve = ev.to_curve(dg)
    out = []
    for sp in curve.splines:
        if sp.type != "BEZIER" or not sp.use_cyclic_u:
            raise RuntimeError(f"{text!r}: unexpected spline {sp.type} cyclic={sp.use_cyclic_u}")
        n = len(sp.bezier_points)
        arr = {}
        for key in ("co", "handle_left", "handle_right"):
            buf = np.empty(3 * n, dtype=np.float64)
            sp.bezier_points.foreach_get(key, buf)
            arr[key] = buf.reshape(n, 3)[:, :2]
        pts = sample_bezier(arr["co"], arr["handle_left"], arr["handle_right"], resolution)
        # drop consecutive duplicates (straight segments with handles on the knots are fine, but
        # a zero-length segment gives repeated points)
        keep = np.linalg.norm(pts - np.roll(pts, 1, axis=0), axis=1) > 1e-9
        out.append(pts[keep])
    ev.to_curve_clear()
    bpy.data.objects.remove(ob)
    bpy.data.curves.remove(cu)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "tests" / "data" / "2d" / "glyphs.npz"))
    ap.add_argument("--resolutions", default="4,12", help="comma-separated points per Bezier segment")
    args = ap.parse_args(argv)
    os.environ.setdefault("BLENDER_USER_RESOURCES", tempfile.mkdtemp(prefix="arap_glyphs_"))
    import bpy  # noqa: PLC0415 - only after BLENDER_USER_RESOURCES is set

    bpy.ops.wm.read_factory_settings(use_empty=True)
    font = bpy.data.curves.new(name="probe", type="FONT").font.name
    resolutions = [int(r) for r in args.resolutions.split(",")]
    data = {"texts": np.array(TEXTS), "resolutions": np.array(resolutions), "font": np.array(font),
            "blender": np.array(bpy.app.version_string)}
    for res in resolutions:
        for k, text in enumerate(TEXTS):
            outl = text_outlines(bpy, text, res)
            data[f"r{res}_t{k}_points"] = np.vstack(outl)
            data[f"r{res}_t{k}_starts"] = np.cumsum([0] + [len(o) for o in outl]).astype(np.int64)
            print(f"{text!r} at {res}: {len(outl)} outlines, {[len(o) for o in outl]} points")
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp.npz")
    np.savez_compressed(tmp, **data)
    os.replace(tmp, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
