"""Which islands of a multi-island mesh need a second build so that the default morph flips no
triangle in between.

The flip-free default (:func:`.flip_free.flip_free_interpolator`) plays ONE variant of the ARAP
morph for the whole mesh: the first of :data:`.flip_free.VARIANTS` (the one-directional morph of
paper §2.2, the symmetric variant of §2.3, the symmetric one with the log stretch, then the same
three with the paper's uniform weights) under which none of t = 0.05 ... 0.95 flips a triangle,
else the one that flips fewest.  The islands of a :func:`.islands.compatible_islands` mesh are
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
from .flip_free import CHECK_TS, VARIANTS, most_flipped

__all__ = ["VARIANTS", "clean_variant", "flip_table", "keeps_rebuild", "least_flips", "rebuild_order", "variant_flips"]



def variant_flips(S, G, T, ts=CHECK_TS):
    """(V,) most flipped triangles over the in-betweens at ``ts`` of each of the V :data:`VARIANTS`
    for the mesh (S, G, T) (all three: which one the whole mesh plays depends on the others)."""
    return np.array([most_flipped(ARAPInterpolator(S, G, T, **kw), ts) for kw in VARIANTS],
                    dtype=np.int64)


def flip_table(meshes, ts=CHECK_TS):
    """(k, V) :func:`variant_flips` of the meshes (S, G, T), as far as needed: when a variant
    flips no mesh (:func:`clean_variant`; the default morph of the whole mesh then flips none and
    nothing is rebuilt) the entries not checked are -1.

    Checked lazily, variant by variant: a variant is rejected by the first mesh that flips under
    it, so each variant checks first the meshes that flipped most where they were last checked,
    then those never checked, then those that did not flip (the larger ones first), and the
    meshes after the first that flips wait.  Only when every variant
    flips some mesh (the islands are rebuilt, which needs the whole table) are the waiting
    entries computed.  ("Tea" -> "Top": one island rejects the one-directional and the symmetric
    morph, so the other two are checked only under the log stretch.)"""
    table = np.full((len(meshes), len(VARIANTS)), -1, dtype=np.int64)

    def check(i, v):
        S, G, T = meshes[i]
        table[i, v] = most_flipped(ARAPInterpolator(S, G, T, **VARIANTS[v]), ts)
        return table[i, v]

    size = np.array([len(T) for _, _, T in meshes])
    likely = np.full(len(meshes), 0.5)   # flips under the last variant checked; 0.5: never checked
    for v in range(len(VARIANTS)):
        if not any(check(i, v) for i in np.lexsort((-size, -likely))):
            return table
        checked = table[:, v] >= 0
        likely[checked] = table[checked, v]
    for i, v in zip(*np.nonzero(table < 0)):
        check(i, v)
    return table


def clean_variant(flips):
    """The first variant (index into :data:`VARIANTS`) under which no island flips, given (k, V)
    flips per island and variant (-1: not checked), or None: the variant the default morph of the
    whole mesh plays when one exists."""
    clean = np.flatnonzero(np.all(np.asarray(flips) == 0, axis=0))
    return int(clean[0]) if len(clean) else None


def _whole(flips):
    """The table as an array; a table with unchecked entries (-1) has no sums to compare."""
    flips = np.asarray(flips)
    if (flips < 0).any():
        raise ValueError("the rebuild rules need the whole flip table (it has unchecked entries)")
    return flips


def least_flips(flips):
    """Flipped triangles of the default morph of the whole mesh, bounded by the variant sums."""
    return int(np.min(np.sum(_whole(flips), axis=0)))


def rebuild_order(flips):
    """Islands to build again, given (k, V) flips per island and variant: none when some
    variant flips no island, else the islands that flip under the variant of the least sum,
    most flipped first."""
    flips = _whole(flips)
    total = flips.sum(axis=0)
    if total.min() == 0:
        return []
    v = int(np.argmin(total))
    idx = np.nonzero(flips[:, v])[0]
    return [int(i) for i in idx[np.argsort(-flips[idx, v], kind="stable")]]


def keeps_rebuild(flips, island, rebuilt):
    """Does replacing the flips of ``island`` by ``rebuilt`` (V,) lower the default morph's
    flipped triangles (the least variant sum) of the whole mesh?"""
    flips = np.asarray(flips)
    alt = flips.copy()
    alt[island] = rebuilt
    return least_flips(alt) < least_flips(flips)
