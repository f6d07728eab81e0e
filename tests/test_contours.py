"""Validation, resampling and boundary correspondence of closed 2D outlines (paper §3 intro)."""
import pathlib
import time

import numpy as np
import pytest

from core.planar.contours import (
    clean_polygon,
    correspondence_spread,
    find_self_intersection,
    match_contours,
    mirror_outline,
    resample_polygon,
    signed_area,
    turning_angles,
)


def _star(n=60, arms=5, seed=None, r0=1.0, r1=0.45, phase=0.0):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    r = r0 + r1 * np.cos(arms * t) + 0.15 * np.cos(2 * t + 0.3)
    return np.column_stack([r * np.cos(t), r * np.sin(t)])


def _brute_first_crossing(p):
    """Reference: first (i, j) pair of non-adjacent edges that touch/cross, pure Python."""
    n = len(p)

    def orient(a, b, c):
        v = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        return 0 if abs(v) < 1e-12 else (1 if v > 0 else -1)

    def on_seg(a, b, c):
        return min(a[0], b[0]) - 1e-12 <= c[0] <= max(a[0], b[0]) + 1e-12 and \
            min(a[1], b[1]) - 1e-12 <= c[1] <= max(a[1], b[1]) + 1e-12

    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue
            a, b, c, d = p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]
            o1, o2, o3, o4 = orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b)
            if o1 * o2 < 0 and o3 * o4 < 0:
                return (i, j)
            if (o1 == 0 and on_seg(a, b, c)) or (o2 == 0 and on_seg(a, b, d)) or \
                    (o3 == 0 and on_seg(c, d, a)) or (o4 == 0 and on_seg(c, d, b)):
                return (i, j)
    return None


# ----------------------------------------------------------------------------- validation
def test_clean_removes_duplicates_and_orients_ccw():
    sq = np.array([[0, 0], [0, 1], [0, 1], [1, 1], [1, 0], [1, 0], [0, 0]], float)  # CW, dups, closed
    q, idx, inv = clean_polygon(sq, return_index=True)
    assert len(q) == 4
    assert signed_area(q) > 0
    assert np.allclose(q[idx.argsort()], sq[np.sort(idx)])
    # every input index maps to a cleaned vertex at the same position
    assert np.allclose(q[inv], sq)


def test_clean_keeps_ccw_input_unchanged():
    p = _star()
    q = clean_polygon(p)
    assert np.array_equal(q, p)


@pytest.mark.parametrize("pts, what", [
    ([[0, 0], [1, 1]], "fewer than 3 distinct points"),
    ([[0, 0], [1, 1], [1, 1], [0, 0]], "fewer than 3 distinct points"),
    ([[0, 0], [1, 1], [2, 2], [3, 3]], "zero area"),
])
def test_clean_degenerate_errors(pts, what):
    with pytest.raises(ValueError, match=what) as e:
        clean_polygon(np.array(pts, float), "target")
    assert "target" in str(e.value)


def test_self_intersection_error_names_polygon_and_segments():
    # a 'figure eight' with nonzero area: edges 1 and 3 cross
    p = np.array([[0, 0], [4, 0], [0, 3], [4, 4], [3, 5]], float)
    ref = _brute_first_crossing(p if signed_area(p) > 0 else p[::-1])
    assert ref is not None
    with pytest.raises(ValueError) as e:
        clean_polygon(p, "source")
    msg = str(e.value)
    assert msg.startswith("source:") and "self-intersecting" in msg
    assert f"segment {ref[0]} and segment {ref[1]}" in msg


def test_match_contours_errors_name_source_and_target():
    good = _star()
    bow = np.array([[0, 0], [2, 2], [2, 0], [0, 2.5]], float)
    with pytest.raises(ValueError, match="source: self-intersecting"):
        match_contours(bow, good)
    with pytest.raises(ValueError, match="target: self-intersecting"):
        match_contours(good, bow)
    with pytest.raises(ValueError, match="target: zero area"):
        match_contours(good, [[0, 0], [1, 0], [2, 0]])
    with pytest.raises(ValueError, match="left: fewer than 3"):
        match_contours([[0, 0], [1, 0]], good, names=("left", "right"))


def test_fold_back_spike_is_self_intersection():
    # zero-width spike: the outline goes out along a line and comes straight back
    p = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 3], [1, 1.5], [0, 1]], float)
    assert find_self_intersection(p) is not None
    with pytest.raises(ValueError, match="self-intersecting"):
        clean_polygon(p)


@pytest.mark.parametrize("seed", range(6))
def test_self_intersection_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    p = _star(40, arms=3)
    p = p + rng.normal(scale=0.25 if seed % 2 else 0.02, size=p.shape)
    assert find_self_intersection(p, block=7) == _brute_first_crossing(p)


def test_self_intersection_touching_vertex():
    # vertex 4 touches edge 0-1 in its interior
    p = np.array([[0, 0], [4, 0], [4, 3], [2, 3], [2, 0], [1, 2]], float)
    hit = find_self_intersection(p)
    assert hit is not None and hit == _brute_first_crossing(p)


def test_self_intersection_large_is_fast_and_bounded():
    p = _star(5000, arms=7)
    t = time.perf_counter()
    assert find_self_intersection(p) is None
    assert time.perf_counter() - t < 10.0
    q = p.copy()
    q[2500] = q[100]  # pull one vertex across the outline
    assert find_self_intersection(q) is not None


# ----------------------------------------------------------------------------- resampling
def test_resample_polygon_uniform():
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    r = resample_polygon(sq, 16)
    assert r.shape == (16, 2)
    d = np.linalg.norm(np.roll(r, -1, 0) - r, axis=1)
    assert np.allclose(d, 0.5)
    assert np.allclose(r[0], sq[0])


def test_turning_angles_sum_to_2pi():
    assert np.isclose(turning_angles(clean_polygon(_star())).sum(), 2 * np.pi)


# ----------------------------------------------------------------------------- correspondence
def _check_matched(a2, b2):
    assert a2.shape == b2.shape and a2.shape[1] == 2
    assert signed_area(a2) > 0 and signed_area(b2) > 0
    assert find_self_intersection(a2) is None and find_self_intersection(b2) is None
    for p in (a2, b2):
        assert np.linalg.norm(np.roll(p, -1, 0) - p, axis=1).min() > 0


def test_match_recovers_self_correspondence():
    """b = a traced clockwise from another start, with extra points: the matched pairs coincide."""
    a = _star(80, arms=5)
    mids = 0.5 * (a + np.roll(a, -1, 0))
    dense = np.empty((160, 2))
    dense[0::2], dense[1::2] = a, mids
    keep = np.ones(160, bool)
    keep[1::4] = False                      # drop some midpoints: different counts
    b = np.roll(dense[keep][::-1], 37, axis=0)
    a2, b2, info = match_contours(a, b, return_info=True)
    _check_matched(a2, b2)
    assert np.max(np.linalg.norm(a2 - b2, axis=1)) < 0.05 * np.ptp(a, 0).max()
    # all original vertices of both are kept
    assert set(info["index_a"][info["index_a"] >= 0]) == set(range(len(a)))
    assert set(info["index_b"][info["index_b"] >= 0]) == set(range(len(b)))


def _comb(leg_lengths, n_per_unit=6, width=1.0, gap=1.0):
    """A comb (body with downward legs), counter-clockwise, for 'feet map to feet' tests."""
    k = len(leg_lengths)
    W = k * width + (k + 1) * gap
    pts = [(W, 0.0), (W, 2.0), (0.0, 2.0), (0.0, 0.0)]
    x = 0.0
    for L in leg_lengths:
        x += gap
        pts += [(x, 0.0), (x, -L), (x + width, -L), (x + width, 0.0)]
        x += width
    p = np.array(pts, float)
    # densify unevenly
    out = []
    for i in range(len(p)):
        q = p[(i + 1) % len(p)]
        m = max(1, int(np.linalg.norm(q - p[i]) * n_per_unit))
        out += [p[i] + (q - p[i]) * s for s in np.arange(m) / m]
    return np.array(out)


def test_match_feet_to_feet():
    a = _comb([3.0, 2.0, 3.0, 2.5], n_per_unit=5)
    b = _comb([1.5, 3.5, 2.0, 3.0], n_per_unit=8)
    b = np.roll(b, 23, axis=0)
    a2, b2 = match_contours(a, b)
    _check_matched(a2, b2)
    # each foot (bottom corner of a leg) of a maps onto the corresponding foot of b
    for k in range(4):
        x0 = 1.0 + 2.0 * k
        for dx in (0.0, 1.0):
            ia = np.nonzero(np.isclose(a2[:, 0], x0 + dx) & (a2[:, 1] < -1.0))[0]
            foot_a = ia[np.argmin(a2[ia, 1])]
            tip = b2[foot_a]
            assert abs(tip[0] - (x0 + dx)) < 0.35, (k, dx, tip)
            assert tip[1] < -1.0


def test_match_anchors_are_respected():
    a = _star(70, arms=4)
    b = _star(90, arms=4, phase=0.2)
    anchors = [(0, 10), (35, 60)]
    a2, b2, info = match_contours(a, b, anchors=anchors, return_info=True)
    _check_matched(a2, b2)
    for i, j in anchors:
        k = np.nonzero(info["index_a"] == i)[0]
        assert len(k) == 1 and info["index_b"][k[0]] == j
        assert np.allclose(a2[k[0]], a[i]) and np.allclose(b2[k[0]], b[j])


def test_match_anchor_errors():
    a, b = _star(50), _star(60)
    with pytest.raises(ValueError, match="cyclic order"):
        match_contours(a, b, anchors=[(0, 0), (10, 40), (20, 20)])
    with pytest.raises(ValueError, match="out of range"):
        match_contours(a, b, anchors=[(0, 60)])


def _densify(corners, m):
    return np.concatenate([corners[i] + (corners[(i + 1) % len(corners)] - corners[i]) *
                           (np.arange(m) / m)[:, None] for i in range(len(corners))])


def test_match_count_keeps_corners():
    sq = _densify(np.array([[0, 0], [3, 0], [3, 3], [0, 3]], float), 15)
    tri = _densify(np.array([[0, 0], [4, 0], [1, 3]], float), 13)
    sq = np.roll(sq, 7, axis=0)
    a2, b2 = match_contours(sq, tri, count=24)
    assert len(a2) == 24 and len(b2) == 24
    _check_matched(a2, b2)
    for c in ([0, 0], [3, 0], [3, 3], [0, 3]):
        assert np.min(np.linalg.norm(a2 - c, axis=1)) < 1e-9
    for c in ([0, 0], [4, 0], [1, 3]):
        assert np.min(np.linalg.norm(b2 - c, axis=1)) < 1e-9


def test_match_1000_vertices_fast():
    a = _star(1000, arms=6)
    b = _star(1200, arms=6, phase=0.4, r1=0.35)
    t = time.perf_counter()
    a2, b2 = match_contours(a, b)
    dt = time.perf_counter() - t
    _check_matched(a2, b2)
    assert dt < 6.0, dt


def test_match_real_pairs_mpeg7(shared_data):
    d = shared_data / "2d" / "mpeg7_ce_shape1" / "contours"
    a = np.load(d / "horse-1_n256.npy")
    b = np.load(d / "horse-17_n256.npy")
    a2, b2 = match_contours(a, b)
    _check_matched(a2, b2)
    # the lowest point (a hoof) of a maps to the lower part of b
    k = np.argmin(a2[:, 1])
    assert b2[k, 1] < np.percentile(b2[:, 1], 15)


BUNDLED = pathlib.Path(__file__).parent / "data" / "2d" / "shape_structure_2d"


def test_mirror_check_reports_opposite_facing_shapes():
    """The horse facing the other way: the orientation-keeping match maps heads to tails, the
    mirror check says so, and mirror=True matches the mirrored target (parts in place)."""
    a = np.loadtxt(BUNDLED / "horse-1_points.txt")
    b = np.loadtxt(BUNDLED / "horse-17_points.txt")
    flipped = mirror_outline(b)
    assert np.allclose(mirror_outline(flipped), b)
    a2, b2, info = match_contours(a, flipped, return_info=True)
    assert info["mirror_better"] and info["mirror_ratio"] < 0.6
    assert "use Mirror Target" in info["message"] and "source" in info["message"]
    a3, b3, info3 = match_contours(a, flipped, mirror=True, return_info=True)
    assert not info3["mirror_better"] and info3["mirror_ratio"] > 1.0 / 0.6
    assert correspondence_spread(a3, b3) < 0.6 * correspondence_spread(a2, b2)
    # b3 lies on the un-mirrored horse-17 (mirror of the mirror)
    on = np.min(np.linalg.norm(b3[:, None] - b[None], axis=2), axis=1)
    assert np.sum(on < 1e-12) >= len(b) // 2
    # same-facing pair: nothing to report; anchors: no check
    _, _, same = match_contours(a, b, return_info=True)
    assert not same["mirror_better"] and same["message"] == ""
    _, _, anch = match_contours(a, b, anchors=[(0, 0)], return_info=True)
    assert anch["mirror_ratio"] is None


@pytest.mark.parametrize("shape", [(6, 7, 7), (3, 4, 9), (3, 9, 4), (2, 1, 5), (2, 5, 1), (2, 1, 1)])
def test_batched_dtw_is_the_plain_dynamic_programme(shape):
    from core.planar.alignment import STEP_PENALTY, dtw_batch
    C = np.random.default_rng(sum(shape)).random(shape)
    B, N1, M1 = shape
    D = np.full((B, N1, M1), np.inf)
    D[:, 0, 0] = C[:, 0, 0]
    for i in range(N1):
        for j in range(M1):
            if i or j:
                best = np.full(B, np.inf)
                if i and j:
                    best = D[:, i - 1, j - 1]
                if i:
                    best = np.minimum(best, D[:, i - 1, j] + STEP_PENALTY)
                if j:
                    best = np.minimum(best, D[:, i, j - 1] + STEP_PENALTY)
                D[:, i, j] = best + C[:, i, j]
    assert np.array_equal(dtw_batch(C), D[:, -1, -1])


def test_compiled_coarse_alignment_has_the_batched_costs():
    pytest.importorskip("numba")
    from core.planar.contours import Outline, _coarse_offset
    t = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    A = Outline.from_points(np.column_stack([np.cos(t), 0.5 * np.sin(t) + 0.1 * np.cos(3 * t)]), "a")
    B = Outline.from_points(np.column_stack([1.2 * np.cos(t + 0.7), 0.6 * np.sin(t + 0.7)]), "b")
    for frames in (None, (A.frame(), B.frame())):
        u0, c0 = _coarse_offset(A, B, 5, frames=frames)
        u1, c1 = _coarse_offset(A, B, 5, frames=frames, compiled=True)
        assert np.array_equal(c0, c1) and u0 == u1
        assert np.ptp(c0) > 0
