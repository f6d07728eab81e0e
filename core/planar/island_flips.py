"""Which islands of a multi-island mesh need a second build so that the default morph flips no
triangle in between.

The flip-free default (:func:`.flip_free.flip_free_interpolator`) plays ONE variant of the ARAP
morph for the whole mesh: the one-directional morph (paper §2.2) when none of t = 0.05 ... 0.95
flips a triangle, else the symmetric variant (§2.3), else the symmetric variant with the log
stretch when that flips fewer.  The islands of a :func:`.islands.compatible_islands` mesh are
separate connected components, whose in-betweens do not depend on each other, so the flipped
triangles of a variant add up over the islands: a variant under which every island flips none is
a flip-free morph of the whole mesh, and the default finds one whenever it exists (it stops at
the first of its variants that flips none).

So every island is checked under the variants in order (:func:`flip_table`; one under which no
island flips ends the checks), and the second,
plain build of an island (:func:`rebuild_order`) is only needed where the sums have no zero: the
islands that flip under the variant with the fewest flips in all are rebuilt, and a rebuild is
kept where it lowers that least sum (:func:`keeps_rebuild`).
"""
from __future__ import annotations

import numpy as np

from ..engine import ARAPInterpolator
from .flip_free import CHECK_TS, most_flipped

__all__ = ["VARIANTS", "flip_table", "keeps_rebuild", "least_flips", "rebuild_order", "variant_flips"]

#: The morphs the flip-free default may play, in its order of preference (ARAPInterpolator keywords).
VARIANTS = ({"symmetric": False}, {"symmetric": True}, {"symmetric": True, "stretch": "log"})


def variant_flips(S, G, T, ts=CHECK_TS):
    """(3,) most flipped triangles over the in-betweens at ``ts`` of each of :data:`VARIANTS`
    for the mesh (S, G, T) (all three: which one the whole mesh plays depends on the others)."""
    return np.array([most_flipped(ARAPInterpolator(S, G, T, kernel="numpy", **kw), ts) for kw in VARIANTS],
                    dtype=np.int64)


def flip_table(meshes, ts=CHECK_TS):
    """(k, 3) :func:`variant_flips` of the meshes (S, G, T), computed variant by variant for all
    of them; None as soon as a variant flips no mesh (then the default morph of the whole mesh
    flips none and nothing is rebuilt; the later variants are not run)."""
    table = np.zeros((len(meshes), len(VARIANTS)), dtype=np.int64)
    for v, kw in enumerate(VARIANTS):
        table[:, v] = [most_flipped(ARAPInterpolator(S, G, T, kernel="numpy", **kw), ts) for S, G, T in meshes]
        if not table[:, v].any():
            return None
    return table


def least_flips(flips):
    """Flipped triangles of the default morph of the whole mesh, bounded by the variant sums."""
    return int(np.min(np.sum(flips, axis=0)))


def rebuild_order(flips):
    """Islands to build again, given (k, 3) flips per island and variant: none when some
    variant flips no island, else the islands that flip under the variant of the least sum,
    most flipped first."""
    flips = np.asarray(flips)
    total = flips.sum(axis=0)
    if total.min() == 0:
        return []
    v = int(np.argmin(total))
    idx = np.nonzero(flips[:, v])[0]
    return [int(i) for i in idx[np.argsort(-flips[idx, v], kind="stable")]]


def keeps_rebuild(flips, island, rebuilt):
    """Does replacing the flips of ``island`` by ``rebuilt`` (3,) lower the default morph's
    flipped triangles (the least variant sum) of the whole mesh?"""
    flips = np.asarray(flips)
    alt = flips.copy()
    alt[island] = rebuilt
    return least_flips(alt) < least_flips(flips)
