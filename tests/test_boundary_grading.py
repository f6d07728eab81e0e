"""Graded boundary splitting (core/planar/boundary_grading.py): the pieces stay on the outlines
and in order, the original vertices still match, the spacing (and the length ratio between the
shapes) is graded next to a short edge, and edges far from short ones keep the equal split."""
import numpy as np

from core.planar.boundary import split_boundary
from core.planar.boundary_grading import graded_split_boundary
from core.planar.compatible import check_compatible, compatible_triangulation

# a rectangle whose bottom side has a short edge (0.05) in the target only: in the source the
# spacing along it is even, so the length ratio between the shapes jumps 10x at vertices 1 and 2
SOURCE = np.array([[0.0, 0.0], [1.0, 0.0], [1.5, 0.0], [2.5, 0.0], [2.5, 1.0], [0.0, 1.0]])
TARGET = np.array([[0.0, 0.0], [1.2, 0.0], [1.25, 0.0], [2.5, 0.0], [2.6, 1.1], [0.0, 1.0]])
BOUNDS = (0.6, 0.6)


def _pieces(p2, corners):
    """Per original edge: the split points (its start first) and the end vertex."""
    ends = np.append(corners[1:], len(p2))
    return [(p2[lo:hi], p2[hi % len(p2)]) for lo, hi in zip(corners, ends)]


def test_graded_pieces_lie_on_their_edges_in_order_and_vertices_match():
    for gamma, alpha in ((2.0, 0.5), (1.0, 0.3), (3.0, 1.0)):
        a2, b2, corners = graded_split_boundary(SOURCE, TARGET, *BOUNDS, gamma=gamma, alpha=alpha)
        assert len(a2) == len(b2) > len(SOURCE)
        assert np.array_equal(a2[corners], SOURCE) and np.array_equal(b2[corners], TARGET)
        for p, p2 in ((SOURCE, a2), (TARGET, b2)):
            for i, (pts, end) in enumerate(_pieces(p2, corners)):
                d = end - pts[0]
                r = pts - pts[0]
                cross = d[0] * r[:, 1] - d[1] * r[:, 0]
                assert np.all(np.abs(cross) <= 1e-12 * np.dot(d, d)), f"edge {i} off its line"
                f = r @ d / np.dot(d, d)
                assert np.all(np.diff(np.append(f, 1.0)) > 0), f"edge {i}: pieces out of order"
                assert f[0] == 0.0


def test_grading_spreads_the_ratio_jump_at_a_short_edge():
    """Equal parts keep a 10x jump of the length ratio at the short target edge; the graded split
    cuts the long neighbours finer towards it, in each shape by its own spacing, so consecutive
    pieces differ by little more than gamma = 2 and the ratio jump is smaller."""

    def lengths(p2):
        return np.linalg.norm(np.roll(p2, -1, axis=0) - p2, axis=1)

    def worst_ratio_jump(a2, b2):
        r = np.log(lengths(b2) / lengths(a2))
        return np.abs(r - np.roll(r, 1)).max()

    eq = split_boundary(SOURCE, TARGET, *BOUNDS)
    gr = graded_split_boundary(SOURCE, TARGET, *BOUNDS)
    assert worst_ratio_jump(*gr[:2]) < 0.7 * worst_ratio_jump(*eq[:2])
    lb = lengths(gr[1])
    step = np.maximum(lb / np.roll(lb, 1), np.roll(lb, 1) / lb)
    assert step.max() < 3.0 < (lengths(eq[1]) / np.roll(lengths(eq[1]), 1)).max()


def test_edges_away_from_short_edges_keep_the_equal_split():
    """Where every edge is longer than the bound the spacing is the bound all along: the graded
    split is the equal one, bit for bit (so cut edges between such pieces still weld)."""
    a = np.array([[0.0, 0.0], [3.0, 0.2], [3.1, 2.0], [0.0, 2.5]])
    b = np.array([[0.0, 0.0], [2.0, -0.3], [2.5, 2.6], [0.3, 2.2]])
    eq = split_boundary(a, b, 0.3, 0.25)
    gr = graded_split_boundary(a, b, 0.3, 0.25)
    for x, y in zip(eq, gr):
        assert np.array_equal(x, y)


def test_graded_boundary_in_the_pipeline():
    """compatible_triangulation with and without the grading: both valid, input vertices mapped;
    the graded one has more boundary vertices; the numpy path does not grade by default."""
    plain = compatible_triangulation(SOURCE, TARGET, grade_boundary=False, kernel="numpy")
    graded = compatible_triangulation(SOURCE, TARGET, grade_boundary=True, kernel="numpy")
    default = compatible_triangulation(SOURCE, TARGET, kernel="numpy")
    for ct in (plain, graded):
        check_compatible(ct)
        assert np.array_equal(ct.source_points[ct.input_vertices], SOURCE)
        assert np.array_equal(ct.target_points[ct.input_vertices], TARGET)
    assert graded.n_boundary > plain.n_boundary == default.n_boundary


def test_pieces_sharing_a_cut_keep_the_equal_split():
    """``repair_boundary=False`` (what the pieces of an island with holes get) turns the grading
    off: the boundary is the equal split, whose points on a shared cut edge depend only on it."""
    bounds = (0.6, 0.6)
    ct = compatible_triangulation(SOURCE, TARGET, max_edge=bounds, grade_boundary=True,
                                  repair_boundary=False, kernel="numpy")
    a2, b2, corners = split_boundary(SOURCE, TARGET, *bounds)
    assert np.array_equal(ct.source_points[:ct.n_boundary], a2)
    assert np.array_equal(ct.target_points[:ct.n_boundary], b2)
    graded = compatible_triangulation(SOURCE, TARGET, max_edge=bounds, grade_boundary=True, kernel="numpy")
    assert graded.n_boundary > ct.n_boundary
