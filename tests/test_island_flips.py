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
