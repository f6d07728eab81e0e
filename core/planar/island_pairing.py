"""Islands and holes of a planar shape given as several closed outlines, and their pairing
between a source and a target shape.

A Blender curve or text object has one spline per closed outline; outer outlines and holes are
not marked (and their orientation depends on where the curve came from), so they are told apart
by containment: an outline inside an even number of other outlines is the outer outline of an
*island*, one inside an odd number is a hole of the smallest outline around it.  A letter "i" is
two islands without holes, "B" one island with two holes, a word one island per connected part
of each letter.

Pairing (:func:`pair_islands`) puts both shapes in a common frame (each shape's bounding box
mapped onto the unit square) and matches islands by position and area with an optimal
assignment; the holes of paired islands are matched the same way in the frame of their island.
``pairing="order"`` pairs them in input order instead.  Unequal counts raise a ``ValueError``
saying which counts differ.

Pure numpy/scipy; no Blender import.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from . import find_self_intersection
from .mesh_measures import polygon_area as signed_area

__all__ = ["Island", "IslandPair", "classify_outlines", "pair_islands", "outlines_crossing"]


@dataclass
class Island:
    """One connected part of a shape: ``outer`` and ``holes`` are indices into the list of
    outlines the island was classified from."""
    outer: int
    holes: list = field(default_factory=list)


@dataclass
class IslandPair:
    """A source island and its target island; ``source.holes[k]`` corresponds to
    ``target.holes[k]``."""
    source: Island
    target: Island


#: Points closer than this (relative to the outline size) are one point: Blender stores curve
#: coordinates in single precision, so a spike narrower than that has no width at all.
_SAME = 1e-7


# --------------------------------------------------------------------------- validation
def _drop_spikes(p, tol):
    """Remove repeated points and zero-width spikes (width <= ``tol``) (a vertex whose two edges are collinear and
    fold back onto each other, as where a font glyph's tail overlaps its own outline), repeatedly,
    since removing a spike's tip leaves the next fold."""
    while len(p) >= 3:
        d0 = p - np.roll(p, 1, axis=0)
        d1 = np.roll(p, -1, axis=0) - p
        n0, n1 = np.linalg.norm(d0, axis=1), np.linalg.norm(d1, axis=1)
        cr = d0[:, 0] * d1[:, 1] - d0[:, 1] * d1[:, 0]
        width = np.abs(cr) / np.maximum(np.maximum(n0, n1), 1e-300)   # distance of the tip to the fold line
        bad = (n0 <= tol) | ((width <= tol) & ((d0 * d1).sum(1) < 0))
        bad &= ~np.roll(bad, 1)                  # never two neighbours in one pass
        if not bad.any():
            break
        p = p[~bad]
    return p


def _as_outline(p, name):
    """(n, 2) float array of distinct points (closing duplicate, repeats and zero-width spikes
    dropped), validated."""
    p = np.asarray(p, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name}: expected an (N, 2) array of points, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: contains non-finite coordinates")
    if len(p) == 0:
        raise ValueError(f"{name}: fewer than 3 distinct points (got 0)")
    scale = float(np.max(np.ptp(p, axis=0)))
    p = _drop_spikes(p, _SAME * max(scale, 1e-300))
    if len(p) < 3:
        raise ValueError(f"{name}: fewer than 3 distinct points (got {len(p)})")
    if abs(signed_area(p)) <= 1e-12 * scale * scale:
        raise ValueError(f"{name}: zero area (all points collinear?)")
    hit = find_self_intersection(p)
    if hit is not None:
        raise ValueError(f"{name}: self-intersecting outline: segment {hit[0]} and segment {hit[1]} cross")
    return p


def outlines_crossing(a, b, *, block=256):
    """True if the closed outlines ``a`` and ``b`` (n, 2), (m, 2) touch or cross (any edge of one
    meets any edge of the other).  Vectorised in row blocks with bounding-box culling."""
    a1, b1 = np.roll(a, -1, axis=0), np.roll(b, -1, axis=0)
    scale = float(max(np.ptp(a, axis=0).max(), np.ptp(b, axis=0).max()))
    tol = 1e-12 * scale * scale
    lo_b, hi_b = np.minimum(b, b1), np.maximum(b, b1)

    def orient(p, q, r):
        return (q[:, 0] - p[:, 0]) * (r[:, 1] - p[:, 1]) - (q[:, 1] - p[:, 1]) * (r[:, 0] - p[:, 0])

    def sgn(x):
        return np.where(np.abs(x) <= tol, 0.0, np.sign(x))

    for s in range(0, len(a), block):
        p, q = a[s:s + block], a1[s:s + block]
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        bb = ((lo[:, None, 0] <= hi_b[None, :, 0]) & (lo_b[None, :, 0] <= hi[:, None, 0])
              & (lo[:, None, 1] <= hi_b[None, :, 1]) & (lo_b[None, :, 1] <= hi[:, None, 1]))
        i, j = np.nonzero(bb)
        if len(i) == 0:
            continue
        P, Q, R, S = p[i], q[i], b[j], b1[j]
        s1, s2 = sgn(orient(P, Q, R)), sgn(orient(P, Q, S))
        s3, s4 = sgn(orient(R, S, P)), sgn(orient(R, S, Q))
        if np.any((s1 * s2 <= 0) & (s3 * s4 <= 0)):
            return True
    return False


def _inside(point, poly):
    """Even-odd test: is ``point`` (2,) strictly inside the closed polygon ``poly`` (n, 2)?"""
    x, y = point
    p, q = poly, np.roll(poly, -1, axis=0)
    straddle = (p[:, 1] > y) != (q[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xc = p[:, 0] + (y - p[:, 1]) * (q[:, 0] - p[:, 0]) / (q[:, 1] - p[:, 1])
    return bool(np.count_nonzero(straddle & (xc > x)) % 2)


# --------------------------------------------------------------------------- classification
def classify_outlines(outlines, name="shape"):
    """Validate closed outlines and group them into islands by containment.

    Parameters
    ----------
    outlines : list of (n_k, 2) array_like
        Closed outlines (outer outlines and holes mixed, any order, any orientation).
    name : str
        Shape name for error messages.

    Returns
    -------
    outlines : list of (n_k, 2) float arrays, counter-clockwise, repeated points removed
    islands : list of :class:`Island`, in the order of their outer outlines in the input

    Raises ``ValueError`` naming the outline for a degenerate or self-intersecting outline and
    naming both outlines when two of them touch or cross.
    """
    if len(outlines) == 0:
        raise ValueError(f"{name}: no outlines")
    clean = []
    for k, p in enumerate(outlines):
        q = _as_outline(p, f"{name} outline {k}")
        clean.append(q if signed_area(q) > 0 else q[::-1].copy())
    n = len(clean)
    lo = np.array([c.min(axis=0) for c in clean])
    hi = np.array([c.max(axis=0) for c in clean])
    contains = np.zeros((n, n), dtype=bool)        # contains[i, j]: outline j lies inside i
    for i in range(n):
        for j in range(n):
            if i == j or np.any(lo[j] > hi[i]) or np.any(hi[j] < lo[i]):
                continue
            if j > i and outlines_crossing(clean[i], clean[j]):
                raise ValueError(f"{name}: outlines {i} and {j} touch or cross each other; "
                                 f"outlines of one shape must be disjoint (holes strictly inside)")
            contains[i, j] = _inside(clean[j][0], clean[i])
    depth = contains.sum(axis=0)
    islands = {}
    for j in np.argsort(depth, kind="stable"):
        if depth[j] % 2 == 0:
            islands[int(j)] = Island(outer=int(j))
        else:
            around = np.nonzero(contains[:, j] & (depth == depth[j] - 1))[0]
            islands[int(around[0])].holes.append(int(j))
    return clean, [islands[k] for k in sorted(islands)]


# --------------------------------------------------------------------------- pairing
def _frame(points):
    """Affine normalisation (offset, scale per axis) mapping the bounding box onto [0, 1]^2."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    return lo, np.maximum(hi - lo, 1e-300)


def _descriptors(outlines, ids, frame, total_area):
    """Normalised centroid (k, 2) and sqrt of the area fraction (k,) of the outlines ``ids``."""
    lo, size = frame
    cen, area = [], []
    for k in ids:
        p = (outlines[k] - lo) / size
        x, y = p[:, 0], p[:, 1]
        x1, y1 = np.roll(x, -1), np.roll(y, -1)
        cr = x * y1 - x1 * y
        a = 0.5 * cr.sum()
        cen.append([((x + x1) * cr).sum() / (6 * a), ((y + y1) * cr).sum() / (6 * a)])
        area.append(abs(signed_area(outlines[k])))
    return np.array(cen), np.sqrt(np.array(area) / total_area)


def _assign(cen_a, ar_a, cen_b, ar_b):
    """Optimal assignment minimising centroid distance plus area difference (both normalised)."""
    cost = np.linalg.norm(cen_a[:, None] - cen_b[None], axis=2) + np.abs(ar_a[:, None] - ar_b[None])
    _, col = linear_sum_assignment(cost)
    return col


def pair_islands(source, source_islands, target, target_islands, *, pairing="auto",
                 names=("source", "target")):
    """Pair the islands and holes of two classified shapes (:func:`classify_outlines`).

    ``pairing="auto"``: each shape is normalised by its bounding box (mapped onto the unit square,
    so shapes of different size and aspect compare), islands are matched by an optimal assignment
    over normalised centroid distance plus the difference of sqrt(area fraction); the holes of
    each island pair the same way in the frame of their island's outer outline.
    ``pairing="order"``: islands (and holes within an island) pair in input order.

    Returns a list of :class:`IslandPair` in source island order.  Raises ``ValueError`` when the
    island counts differ ("source has 2 islands, target has 1") or when the hole counts of a pair
    differ ("island 1: source has 1 hole, target has 0").
    """
    if pairing not in ("auto", "order"):
        raise ValueError(f"pairing must be 'auto' or 'order', got {pairing!r}")
    na, nb = len(source_islands), len(target_islands)
    if na != nb:
        raise ValueError(f"{names[0]} has {na} island{'s' * (na != 1)}, {names[1]} has {nb} "
                         f"island{'s' * (nb != 1)}: both shapes need the same number of separate parts")
    if pairing == "order":
        order = np.arange(na)
    else:
        fa, fb = _frame(np.vstack(source)), _frame(np.vstack(target))
        outer_a = [isl.outer for isl in source_islands]
        outer_b = [isl.outer for isl in target_islands]
        area_a = sum(abs(signed_area(source[k])) for k in outer_a)
        area_b = sum(abs(signed_area(target[k])) for k in outer_b)
        order = _assign(*_descriptors(source, outer_a, fa, area_a), *_descriptors(target, outer_b, fb, area_b))
    pairs = []
    for i, j in enumerate(order):
        ia, ib = source_islands[i], target_islands[int(j)]
        ha, hb = len(ia.holes), len(ib.holes)
        if ha != hb:
            raise ValueError(f"island {i}: {names[0]} has {ha} hole{'s' * (ha != 1)}, {names[1]} has {hb} "
                             f"hole{'s' * (hb != 1)} ({names[0]} outline {ia.outer} is paired with "
                             f"{names[1]} outline {ib.outer}); paired parts need the same number of holes")
        holes_b = list(ib.holes)
        if pairing == "auto" and ha > 1:
            fa, fb = _frame(source[ia.outer]), _frame(target[ib.outer])
            aa, ab = abs(signed_area(source[ia.outer])), abs(signed_area(target[ib.outer]))
            col = _assign(*_descriptors(source, ia.holes, fa, aa), *_descriptors(target, ib.holes, fb, ab))
            holes_b = [ib.holes[int(c)] for c in col]
        pairs.append(IslandPair(source=Island(ia.outer, list(ia.holes)), target=Island(ib.outer, holes_b)))
    return pairs
