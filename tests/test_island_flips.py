"""Which islands get a second, plain build: the flips of the default morph's variants add up
over the islands (separate components), and only a mesh whose variant sums all flip is rebuilt."""
import warnings

import numpy as np
import pytest
from glyph_data import GLYPHS, glyph_outlines

from core.planar import compatible_islands
from core.planar.island_flips import VARIANTS, keeps_rebuild, rebuild_order, variant_flips

pytestmark = pytest.mark.skipif(not GLYPHS.exists(), reason="glyph outlines not generated")


def test_variant_flips_add_up_over_separate_islands():
    """"e" -> "o" (its one-directional morph flips): two copies side by side, as two islands of one
    mesh, flip exactly twice as many triangles under every variant."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = compatible_islands(glyph_outlines("e", 4), glyph_outlines("o", 4), detail=4.0)
    P, Q, T = r.source_points, r.target_points, r.triangles
    one = variant_flips(P, Q, T)
    assert one.shape == (len(VARIANTS),) and one[0] > 0
    shift = np.array([3.0 * np.ptp(P[:, 0]), 0.0])
    two = variant_flips(np.vstack([P, P + shift]), np.vstack([Q, Q + shift]), np.vstack([T, T + len(P)]))
    np.testing.assert_array_equal(two, 2 * one)


def test_no_rebuild_when_one_variant_flips_no_island():
    # "Tea" -> "Top": the islands flip one-directionally and symmetrically, not with the log stretch
    assert rebuild_order([[0, 0, 0], [32, 0, 0], [82, 2, 0]]) == []
    assert rebuild_order([[0, 3, 5], [0, 0, 1]]) == []


def test_rebuild_the_islands_that_flip_under_the_least_variant():
    # no common flip-free variant: sums (4, 3, 5), the symmetric morph flips least, island 0 flips there
    assert rebuild_order([[0, 3, 5], [4, 0, 0]]) == [0]
    # most flipped first
    assert rebuild_order([[9, 1, 2], [0, 0, 0], [7, 5, 6]]) == [2, 0]


def test_a_rebuild_is_kept_only_if_the_whole_mesh_flips_fewer():
    flips = np.array([[0, 0, 0], [126, 34, 4], [0, 0, 0]])
    assert keeps_rebuild(flips, 1, [235, 18, 0])        # the log variant no longer flips
    assert not keeps_rebuild(flips, 1, [100, 30, 4])    # the least sum stays at 4
    assert not keeps_rebuild(flips, 1, [300, 40, 9])


def test_the_flip_table_checks_a_variant_only_until_a_mesh_flips(monkeypatch):
    """Each variant stops at the first mesh that flips under it (most flipped under the variant
    before first, then the unchecked, then the larger); the whole table is computed only when every
    variant flips some mesh, and then it is the full table."""
    from core.planar import island_flips

    def fake(truth):
        calls = []

        def most_flipped(m, ts):
            kw = {"symmetric": m.symmetric, "weighting": m.weighting, "stretch": m.stretch}
            v = VARIANTS.index({k: kw[k] for k in kw if k == "symmetric" or kw[k] not in ("area", "auto")})
            i = int(m.source[0, 0])   # the meshes below are told apart by their first x
            calls.append((i, v))
            return truth[i][v]
        monkeypatch.setattr(island_flips, "most_flipped", most_flipped)
        return calls

    meshes = [(np.array([[i, 0.0], [i + 1, 0], [i, 1]]),) * 2 + (np.array([[0, 1, 2]] * (1 + i)),) for i in range(4)]
    calls = fake([[0, 0, 0, 0, 0, 0], [32, 3, 0, 5, 5, 5], [82, 2, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]])
    table = island_flips.flip_table(meshes)
    # the largest first; then the most flipped before; the unchecked before the one that did not flip
    assert calls == [(3, 0), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), (3, 2)]
    np.testing.assert_array_equal(table[:, :3], [[-1, -1, 0], [-1, -1, 0], [82, 2, 0], [0, -1, 0]])
    assert (table[:, 3:] == -1).all()
    assert island_flips.clean_variant(table) == 2     # the log stretch: no island flips
    truth = [[0, 0, 1, 0, 0, 0], [32, 3, 0, 0, 1, 1], [82, 2, 0, 4, 0, 0], [0, 0, 0, 0, 0, 0]]
    calls = fake(truth)
    table = island_flips.flip_table(meshes)
    np.testing.assert_array_equal(table, truth)
    assert island_flips.clean_variant(table) is None
    assert sorted(calls) == [(i, v) for i in range(4) for v in range(len(VARIANTS))]   # each entry once
