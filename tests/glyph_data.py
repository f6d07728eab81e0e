"""Glyph outlines of Blender's built-in font (tests/data/2d/glyphs.npz, made by scripts/dump_glyphs.py)."""
import numpy as np
from datapaths import TEST_DATA

GLYPHS = TEST_DATA / "2d" / "glyphs.npz"


def glyph_outlines(text, resolution=4):
    """The closed outlines (list of (n, 2) arrays) of ``text``, sampled with ``resolution``
    points per Bezier segment."""
    with np.load(GLYPHS) as d:
        k = list(d["texts"]).index(text)
        pts, starts = d[f"r{resolution}_t{k}_points"], d[f"r{resolution}_t{k}_starts"]
    return [pts[a:b] for a, b in zip(starts[:-1], starts[1:])]
