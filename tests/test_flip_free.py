"""The flip-free default of the 2D morph: one-directional ARAP unless it flips, then symmetric."""
import warnings

import numpy as np
import pytest
from glyph_data import GLYPHS, glyph_outlines

from core import ARAPInterpolator, compatible_islands, flip_free_interpolator
from core.planar import CompatibleOptions
from core.planar.flip_free import CHECK_TS, most_flipped

pytestmark = pytest.mark.skipif(not GLYPHS.exists(), reason="glyph outlines not generated")


def _mesh(a, b):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = compatible_islands(glyph_outlines(a, 4), glyph_outlines(b, 4), detail=4.0)
    return r.source_points, r.target_points, r.triangles


def test_keeps_the_one_directional_morph_when_it_does_not_flip():
    P, Q, T = _mesh("i", "j")
    choice = flip_free_interpolator(P, Q, T)
    assert not choice.symmetric and choice.one_way_flips == 0 and choice.message == ""
    np.testing.assert_allclose(choice.interpolator(0.4), ARAPInterpolator(P, Q, T)(0.4), atol=1e-12)


def test_switches_to_the_symmetric_variant_when_the_one_directional_morph_flips():
    """"e" -> "o": the one-directional morph flips triangles in between, the symmetric one none."""
    P, Q, T = _mesh("e", "o")
    assert most_flipped(ARAPInterpolator(P, Q, T)) > 0
    choice = flip_free_interpolator(P, Q, T, stretch="log")
    assert choice.symmetric and choice.interpolator.symmetric and choice.interpolator.stretch == "log"
    assert choice.one_way_flips > 0 and choice.chosen_flips == 0
    assert all(choice.interpolator.flipped(t) == 0 for t in CHECK_TS)
    assert "symmetric variant was used (0 flipped)" in choice.message
    np.testing.assert_allclose(choice.interpolator(0.0), P, atol=1e-9)
    np.testing.assert_allclose(choice.interpolator(1.0), Q, atol=1e-9)


def test_takes_the_log_stretch_when_the_symmetric_morph_still_flips():
    """"e" -> "o" at detail 6, meshed by the plain overlay without the vertex budget (the default
    mesh, from few-crossing triangulations, no longer flips in the symmetric morph): the
    one-directional and the symmetric morph (stretch "auto", linear inside [0, 1]) both flip in
    between; the symmetric morph with the log stretch flips none."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = compatible_islands(glyph_outlines("e", 4), glyph_outlines("o", 4), detail=6.0,
                               options=CompatibleOptions(few_crossings=None, max_vertices=10**6))
    P, Q, T = r.source_points, r.target_points, r.triangles
    assert most_flipped(ARAPInterpolator(P, Q, T, symmetric=True)) > 0
    choice = flip_free_interpolator(P, Q, T)
    assert choice.symmetric and choice.log_stretch and choice.interpolator.stretch == "log"
    assert choice.one_way_flips > 0 and choice.flips[1] > 0 and choice.chosen_flips == 0
    assert all(choice.morph.flipped(t) == 0 for t in CHECK_TS)
    assert "with the log stretch inside [0, 1] too (0 flipped)" in choice.message
    np.testing.assert_allclose(choice.morph(0.0), P, atol=1e-9)
    np.testing.assert_allclose(choice.morph(1.0), Q, atol=1e-9)
    # an explicit stretch mode is the user's choice: no log fallback
    linear = flip_free_interpolator(P, Q, T, stretch="linear")
    assert not linear.log_stretch and linear.interpolator.stretch == "linear"


def test_a_variant_known_from_the_island_check_is_the_one_the_check_would_choose():
    """compatible_islands checks every island (separate components) under each variant; the one
    it reports is the morph flip_free_interpolator picks on the whole mesh, built unchecked."""
    for a, b in (("i", "j"), ("e", "o"), ("Tea", "Top")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            r = compatible_islands(glyph_outlines(a, 4), glyph_outlines(b, 4))
        P, Q, T = r.source_points, r.target_points, r.triangles
        variant = r.stats["flip_free_variant"]
        assert variant is not None, (a, b)
        checked, known = flip_free_interpolator(P, Q, T), flip_free_interpolator(P, Q, T, variant=variant)
        assert known.variant == checked.variant and known.chosen_flips == 0, (a, b)
        assert all(known.morph.flipped(t) == 0 for t in CHECK_TS)
        np.testing.assert_allclose(known.morph(0.5), checked.morph(0.5), atol=1e-9)
        if known.symmetric:
            assert known.one_way_flips is None and "flips triangles between" in known.message
    for settings in ({"stretch": "log"}, {"weighting": "uniform"}):
        with pytest.raises(ValueError, match="default stretch and weighting"):
            flip_free_interpolator(P, Q, T, variant=1, **settings)


def test_the_paper_s_uniform_weights_spare_a_rebuild():
    """"bad" -> "pod" at text resolution 12: the "a" -> "o" island flips under all three
    area-weighted morphs; with the paper's plain sum over the triangles (eq. 8, uniform weights)
    it flips none (the one-directional morph with the compiled smoothing's mesh, the symmetric one
    with the log stretch with numpy's), so the island keeps its first build and the whole mesh
    plays that morph."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = compatible_islands(glyph_outlines("bad", 12), glyph_outlines("pod", 12))
    assert [isl.stats["rebuilt"] for isl in r.islands] == [None, None, None]
    assert r.stats["flip_free_variant"] in (3, 4, 5)
    P, Q, T = r.source_points, r.target_points, r.triangles
    choice = flip_free_interpolator(P, Q, T)
    assert choice.variant == r.stats["flip_free_variant"] and choice.chosen_flips == 0
    assert all(f > 0 for f in choice.flips[:choice.variant])
    assert choice.weighting == "uniform" and choice.interpolator.weighting == "uniform"
    assert "was used with the paper's uniform weights" in choice.message and "(0 flipped)" in choice.message
    assert all(choice.morph.flipped(t) == 0 for t in CHECK_TS)
    # an explicit weighting is the user's: then only the area-weighted morphs are open
    assert flip_free_interpolator(P, Q, T, weighting="area").variant in (0, 1, 2)


def test_variants_open_to_explicit_settings():
    from core.planar.flip_free import VARIANTS, allowed_variants

    def named(**kwargs):
        return [VARIANTS[v] for v in allowed_variants(**kwargs)]

    assert allowed_variants() == allowed_variants(stretch="auto") == list(range(len(VARIANTS)))
    one, sym = {"symmetric": False}, {"symmetric": True}
    uniform = {"weighting": "uniform"}
    # an explicit stretch: no log variants; the same stretch given: no duplicate morphs
    assert named(stretch="linear") == [one, sym, {**one, **uniform}, {**sym, **uniform}]
    assert named(stretch="log") == [one, sym, {**one, **uniform}, {**sym, **uniform}]
    # an explicit weighting: only the morphs with it, once each
    assert named(weighting="area") == list(VARIANTS[:3])
    assert named(weighting="uniform") == list(VARIANTS[:3])


def test_the_message_names_what_changed():
    from core.planar.flip_free import VARIANTS, FlipFreeChoice

    P = np.array([[0.0, 0], [1, 0], [0, 1]])
    T = np.array([[0, 1, 2]])

    def message(v, flips):
        return FlipFreeChoice(ARAPInterpolator(P, P, T, **VARIANTS[v]), v, flips).message

    assert message(0, (0,) + (None,) * 5) == ""
    assert message(1, (5, 0, None, None, None, None)).endswith(
        "flips up to 5 triangles between t = 0.05 and 0.95; the symmetric variant was used (0 flipped)")
    assert message(2, (None, None, 0, None, None, None)).startswith("The one-directional ARAP morph flips triangles")
    assert message(3, (9, 4, 1, 0, None, None)) == (
        "The ARAP morphs with area weights flip triangles between t = 0.05 and 0.95; the one-directional "
        "morph was used with the paper's uniform weights (0 flipped)")
    assert "the symmetric variant was used with the paper's uniform weights and the log stretch inside [0, 1] " \
        "too (2 flipped)" in message(5, (9, 4, 3, 3, 3, 2))
    choice = FlipFreeChoice(ARAPInterpolator(P, P, T, weighting="uniform"), 0, (0,) + (None,) * 5)
    assert choice.weighting == "uniform"     # what the morph uses, a caller's explicit setting too
