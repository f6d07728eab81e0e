"""Compatible triangulations of two polygons (paper §3.1): overlay, smoothing, splitting, and the
ARAP morph of the result (no flipped triangle at t = 0.1 ... 0.9)."""
import pathlib
import re
import warnings

import numpy as np
import pytest

from core import ARAPInterpolator, count_flipped
from core.planar.boundary import split_boundary
from core.planar.compatible import (
    CompatibleOptions,
    check_compatible,
    compatible_triangulation,
    compatible_triangulation_from_contours,
)
from core.planar.contours import find_self_intersection, match_contours, resample_polygon, signed_area, turning_angles
from core.planar.diagonals import common_diagonals
from core.planar.diagonals import valid_diagonals as _valid_diagonals
from core.planar.distortion import refit_interior, stretch, symmetric_dirichlet
from core.planar.overlay import interior_chords as _chords
from core.planar.overlay import overlay_triangulations
from core.planar.triangulate import constrained_delaunay, ear_clipping, edge_adjacency, signed_areas

BUNDLED = pathlib.Path(__file__).parent / "data" / "2d" / "shape_structure_2d"
BUNDLED_PAIRS = [("horse-1", "horse-17"), ("elephant-16", "elephant-19"), ("stef-04", "stef-08")]


def _pairs_txt(shared):
    out = []
    for line in (shared / "2d" / "PAIRS.txt").read_text().splitlines():
        f = line.split()
        if f and f[0].rstrip(".").isdigit() and "->" in f:
            out.append((f[1], f[3]))
    return out


def _densify(corners, step):
    corners = np.asarray(corners, float)
    out = []
    for i in range(len(corners)):
        p, q = corners[i], corners[(i + 1) % len(corners)]
        m = max(1, int(np.ceil(np.linalg.norm(q - p) / step)))
        out += [p + (q - p) * s for s in np.arange(m) / m]
    return np.array(out)


L_SHAPE = [[0, 0], [3, 0], [3, 1], [1, 1], [1, 4], [0, 4]]
T_SHAPE = [[1, 0], [2, 0], [2, 3], [3.5, 3], [3.5, 4], [-0.5, 4], [-0.5, 3], [1, 3]]
U_SHAPE = [[0, 0], [3, 0], [3, 4], [2, 4], [2, 1], [1, 1], [1, 4], [0, 4]]
SPIKE = [[0, 0], [4, 0], [4, 1], [2.04, 1], [2, 6], [1.96, 1], [0, 1]]
BUMP = [[0, 0], [4, 0], [4, 1], [2.6, 1], [2, 2.0], [1.4, 1], [0, 1]]


def _assert_morph_ok(ct, ts=np.linspace(0.1, 0.9, 9)):
    morph = ARAPInterpolator(ct.source_points, ct.target_points, ct.triangles)
    for t in ts:
        V = morph(t)
        assert count_flipped(V, ct.triangles) == 0, f"flipped triangles at t={t:.1f}"


def _assert_result_shape(ct):
    k = len(ct.source_points)
    assert ct.source_points.shape == (k, 2) and ct.target_points.shape == (k, 2)
    assert ct.triangles.ndim == 2 and ct.triangles.shape[1] == 3
    assert np.array_equal(ct.boundary, np.arange(len(ct.boundary)))
    assert ct.n_steiner == k - len(ct.boundary)
    assert ct.triangles.min() >= 0 and ct.triangles.max() == k - 1


def _assert_on_input_edges(ct, a, b):
    """The boundary between consecutive input vertices lies on the input edge, at the same
    fractions in both shapes (split boundary edges keep the outlines and the correspondence)."""
    iv = np.append(ct.input_vertices, ct.n_boundary)
    for i in range(len(a)):
        idx = np.arange(iv[i], iv[i + 1] + 1) % ct.n_boundary
        fr = []
        for X, p in ((ct.source_points, a), (ct.target_points, b)):
            p0, p1 = p[i], p[(i + 1) % len(p)]
            d = p1 - p0
            rel = X[idx] - p0
            assert np.abs(rel[:, 0] * d[1] - rel[:, 1] * d[0]).max() <= 1e-12 * (d @ d)
            fr.append(rel @ d / (d @ d))
        assert np.allclose(fr[0], fr[1], atol=1e-12) and np.all(np.diff(fr[0]) > 0)


# ----------------------------------------------------------------------------- hand-made
def test_convex_pair_matched():
    t = np.linspace(0, 2 * np.pi, 32, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    square = resample_polygon(np.array([[1, -1], [1, 1], [-1, 1], [-1, -1]], float) * 1.2, 32)
    ct = compatible_triangulation(circle, square)
    _assert_result_shape(ct)
    check_compatible(ct)
    iv = ct.input_vertices
    assert np.all(np.diff(iv) > 0) and iv[0] == 0
    assert np.array_equal(ct.source_points[iv], circle) and np.array_equal(ct.target_points[iv], square)
    _assert_on_input_edges(ct, circle, square)
    _assert_morph_ok(ct)


@pytest.mark.parametrize("src, dst", [(L_SHAPE, T_SHAPE), (U_SHAPE, T_SHAPE), (SPIKE, BUMP)],
                         ids=["L-T", "U-T", "spike-bump"])
def test_hand_made_pairs(src, dst):
    a = _densify(src, 0.25)
    b = _densify(dst, 0.3)[::-1]              # other orientation, other count
    ct = compatible_triangulation_from_contours(a, b)
    _assert_result_shape(ct)
    ang = check_compatible(ct)
    n = ct.n_boundary
    inherent = min(np.degrees(np.pi - turning_angles(ct.source_points[:n])).min(),
                   np.degrees(np.pi - turning_angles(ct.target_points[:n])).min())
    assert ang > 0.3 * min(inherent, 10.0)
    # the matched boundary lies on the input outlines and keeps their corners
    for c in src:
        assert np.min(np.linalg.norm(ct.source_points[:ct.n_boundary] - c, axis=1)) < 1e-9
    _assert_morph_ok(ct)


def test_shape_and_its_mirror():
    a = _densify([[0, 0], [5, 0], [5, 1], [2, 1], [2, 3], [1, 3], [1, 1], [0, 1]], 0.25)
    b = a * [-1.0, 1.0]                        # mirror image: clockwise as given
    ct = compatible_triangulation_from_contours(a, b)
    check_compatible(ct)
    # the reflection reverses orientation, so the correspondence cannot be p <-> mirror(p);
    # the post (top corners at y = 3) must still map onto the post of the mirror image
    sa, sb = ct.source_points[:ct.n_boundary], ct.target_points[:ct.n_boundary]
    top = np.nonzero(np.isclose(sa[:, 1], 3.0))[0]
    assert len(top) >= 2
    assert np.all(np.abs(sb[top, 1] - 3.0) < 0.3)
    assert np.all((sb[top, 0] > -2.3) & (sb[top, 0] < -0.7))
    _assert_morph_ok(ct)


def test_very_thin_spike():
    a = _densify([[0, 0], [4, 0], [4, 1], [2.005, 1], [2, 5], [1.995, 1], [0, 1]], 0.2)
    b = _densify([[0, 0], [4, 0], [4, 1], [3.005, 1], [3.5, 4.5], [2.995, 1], [0, 1]], 0.2)
    ct = compatible_triangulation_from_contours(a, b)
    check_compatible(ct)
    _assert_morph_ok(ct)


def test_ear_start_valid_and_more_steiner_than_delaunay():
    """Fig. 7: ear clipping as the initial triangulation induces more overlay vertices."""
    a = np.loadtxt(BUNDLED / "horse-1_points.txt")
    b = np.loadtxt(BUNDLED / "horse-17_points.txt")
    a2, b2 = match_contours(a, b)
    kw = dict(smooth=False, max_edge=float("inf"))
    ear = compatible_triangulation(a2, b2, method="ear", **kw)
    dl = compatible_triangulation(a2, b2, method="delaunay", **kw)
    check_compatible(ear)
    check_compatible(dl)
    assert dl.n_steiner < ear.n_steiner


def test_plain_paper_scheme_valid():
    """share_diagonals=False, graded=False: independent CDTs overlaid, uniform length bound."""
    a = np.loadtxt(BUNDLED / "elephant-16_points.txt")
    b = np.loadtxt(BUNDLED / "elephant-19_points.txt")
    ct = compatible_triangulation_from_contours(a, b, share_diagonals=False, graded=False)
    check_compatible(ct)
    assert "shared_diagonals" not in ct.stats
    _assert_morph_ok(ct)


def test_common_diagonals_are_valid_in_both_and_reduce_steiner():
    a = np.loadtxt(BUNDLED / "horse-1_points.txt")
    b = np.loadtxt(BUNDLED / "horse-17_points.txt")
    a2, b2 = match_contours(a, b)
    ta, tb = constrained_delaunay(a2), constrained_delaunay(b2)
    ch = common_diagonals(a2, b2, ta, tb)
    assert len(ch) > 0
    assert _valid_diagonals(a2, ch).all() and _valid_diagonals(b2, ch).all()
    # no two shared chords cross
    p, q = ch[:, 0][:, None], ch[:, 1][:, None]
    r, s = ch[:, 0][None, :], ch[:, 1][None, :]
    assert not (((p < r) & (r < q) & (q < s)) | ((r < p) & (p < s) & (s < q))).any()
    kw = dict(smooth=False, max_edge=float("inf"))
    shared = compatible_triangulation(a2, b2, share_diagonals=True, **kw)
    plain = compatible_triangulation(a2, b2, share_diagonals=False, few_crossings=None, **kw)
    check_compatible(shared)
    assert shared.n_steiner < plain.n_steiner


def test_overlay_steiner_points_are_chord_crossings():
    t = np.linspace(0, 2 * np.pi, 20, endpoint=False)
    a = np.column_stack([np.cos(t), np.sin(t)])
    b = np.column_stack([2 * np.cos(t), 0.5 * np.sin(t)])
    ta = ear_clipping(a)                       # a fan from one vertex
    tb = constrained_delaunay(b)
    ov = overlay_triangulations(a, b, ta, tb)
    ca, cb = _chords(ta, 20), _chords(tb, 20)
    n_cross = sum(1 for p, q in ca for r, s in cb if (p < r < q < s) or (r < p < s < q))
    assert ov.n_steiner == n_cross > 0
    check_compatible(ov.points_a, ov.points_b, ov.triangles, 20)
    # every Steiner point lies on a chord of A and on a chord of B (in the circle domain)
    X = ov.circle[20:]

    def dist_to_chords(ch):
        P, Q = ov.circle[ch[:, 0]], ov.circle[ch[:, 1]]
        d = Q - P
        w = X[:, None, :] - P[None]
        cr = np.abs(w[..., 0] * d[None, :, 1] - w[..., 1] * d[None, :, 0]) / np.linalg.norm(d, axis=1)
        return cr.min(axis=1)
    assert dist_to_chords(ca).max() < 1e-9 and dist_to_chords(cb).max() < 1e-9
    assert np.all(np.linalg.norm(X, axis=1) < 1.0)
    # the circle positions coincide for corresponding boundary vertices
    assert np.allclose(np.linalg.norm(ov.circle[:20], axis=1), 1.0)


def test_smoothing_raises_min_angle_and_keeps_validity():
    a = np.loadtxt(BUNDLED / "stef-04_points.txt")
    b = np.loadtxt(BUNDLED / "stef-08_points.txt")
    ct = compatible_triangulation_from_contours(a, b, max_edge=float("inf"))
    s = ct.stats
    assert s["min_angle_smoothed"] > s["min_angle_overlay"] + 1.0
    assert np.isclose(check_compatible(ct), s["min_angle_final"])


def test_split_bounds_interior_edges():
    a = _densify(L_SHAPE, 0.5)
    b = _densify(T_SHAPE, 0.5)
    a2, b2 = match_contours(a, b)
    bound = 0.4
    ct = compatible_triangulation(a2, b2, max_edge=bound, smooth=False)
    check_compatible(ct)
    ratio = np.sqrt(signed_area(b2) / signed_area(a2))
    T = ct.triangles
    nt, _ = edge_adjacency(T)
    t0, k = np.nonzero(nt >= 0)
    u, v = T[t0, k], T[t0, (k + 1) % 3]
    assert np.all(np.linalg.norm(ct.source_points[u] - ct.source_points[v], axis=1) <= bound + 1e-12)
    assert np.all(np.linalg.norm(ct.target_points[u] - ct.target_points[v], axis=1)
                  <= bound * ratio + 1e-12)
    no_split = compatible_triangulation(a2, b2, max_edge=float("inf"), smooth=False)
    assert ct.n_steiner > no_split.n_steiner


I_SHAPE = [[0, 0], [1, 0], [1, 4], [0, 4]]
SQUARE = [[0, 0], [1, 0], [1, 1], [0, 1]]
QUAD = [[0, 0], [2, 0.3], [1.6, 1.5], [0.2, 1.1]]


@pytest.mark.parametrize("src, dst, most", [(I_SHAPE, L_SHAPE, 300), (SQUARE, QUAD, 300), (U_SHAPE, T_SHAPE, 800)],
                         ids=["I-L", "square-quad", "U-T"])
def test_simple_outlines_give_light_meshes(src, dst, most):
    """Detail follows the shape, not the vertex count: 4- to 8-point outlines give a few hundred
    vertices; long boundary edges are split so the size bound can be met with good angles."""
    a, b = np.array(src, float), np.array(dst, float)
    ct = compatible_triangulation_from_contours(a, b)
    assert len(ct.source_points) <= most
    assert ct.n_boundary > len(a)                    # the long edges were split
    assert check_compatible(ct) >= 10.0
    a2, b2 = match_contours(a, b)
    _assert_on_input_edges(compatible_triangulation(a2, b2), a2, b2)
    _assert_morph_ok(ct)


@pytest.mark.parametrize("src, dst", [(I_SHAPE, L_SHAPE), (SQUARE, QUAD), (U_SHAPE, T_SHAPE), (SPIKE, BUMP)],
                         ids=["I-L", "square-quad", "U-T", "spike-bump"])
def test_unsmoothed_triangulation_is_valid_and_morphs(src, dst):
    """smooth=False (overlay, boundary and length splits only) still gives a mesh the engine
    accepts, valid in both shapes."""
    ct = compatible_triangulation_from_contours(np.array(src, float), np.array(dst, float), smooth=False)
    check_compatible(ct)
    assert ct.stats["min_area_relative"] > 1e-10
    _assert_morph_ok(ct)


def test_refit_lowers_distortion_without_inverting():
    """The symmetric Dirichlet refit moves interior target vertices only, lowers the energy, and
    keeps every triangle positive; as an option the result stays valid."""
    a = np.loadtxt(BUNDLED / "stef-04_points.txt")
    b = np.loadtxt(BUNDLED / "stef-08_points.txt")
    ct = compatible_triangulation_from_contours(a, b)
    P, Q, T, n = ct.source_points, ct.target_points, ct.triangles, ct.n_boundary
    Q2, e0, e1 = refit_interior(P, Q, T, n)
    assert e1 < 0.95 * e0 and np.isclose(e0, symmetric_dirichlet(P, Q, T)[0])
    assert np.array_equal(Q2[:n], Q[:n]) and not np.array_equal(Q2[n:], Q[n:])
    assert signed_areas(Q2, T).min() > 0
    assert np.median(stretch(P, Q2, T)) < np.median(stretch(P, Q, T))
    check_compatible(compatible_triangulation_from_contours(a, b, refit=True))


def test_pieces_sharing_a_cut_get_the_same_split_points():
    """Two pieces of one shape (left and right of a cut), triangulated separately with the same
    size bounds: the cut edge carries bit-identical boundary vertices in both results, in both
    shapes, so the pieces can be welded into one mesh."""
    left_a = np.array([[0, 0], [2.0, 0.1], [2.2, 3.0], [0, 2.5]])
    right_a = np.array([[2.0, 0.1], [4, 0], [4, 3], [2.2, 3.0]])
    left_b = np.array([[0, 0], [1.5, -0.2], [1.9, 2.0], [0.2, 2.2]]) * 1.3
    right_b = np.array([[1.5, -0.2], [3.5, 0.3], [3.2, 2.6], [1.9, 2.0]]) * 1.3
    bounds = (0.25, 0.3)
    cl = compatible_triangulation(left_a, left_b, max_edge=bounds)
    cr = compatible_triangulation(right_a, right_b, max_edge=bounds)

    iv = cl.input_vertices                 # left piece: the cut runs from its vertex 1 to 2
    idx = np.arange(iv[1], iv[2] + 1)
    sl, tl = cl.source_points[idx], cl.target_points[idx]
    iv = cr.input_vertices                 # right piece: from its vertex 3 back to 0, reversed
    idx = np.append(np.arange(iv[3], cr.n_boundary), 0)[::-1]
    sr, tr = cr.source_points[idx], cr.target_points[idx]
    assert len(sl) > 10
    assert np.array_equal(sl, sr) and np.array_equal(tl, tr)
    check_compatible(cl)
    check_compatible(cr)


def test_splitter_stops_when_it_makes_no_progress():
    """Without boundary splitting the triangles on the long boundary edges of U -> T can never
    meet the size bound: the splitter gives up after a few rounds without progress instead of
    running to its round cap while angles collapse."""
    a2, b2 = match_contours(np.array(U_SHAPE, float), np.array(T_SHAPE, float))
    ct = compatible_triangulation(a2, b2, split_boundary=False)
    assert ct.stats["split_stop"] == "no progress" and ct.stats["split_rounds"] < 40
    assert ct.n_boundary == len(a2)
    check_compatible(ct)
    full = compatible_triangulation(a2, b2)
    assert full.stats["split_stop"] == "done"
    assert full.stats["min_angle_final"] > ct.stats["min_angle_final"]


def test_boundary_split_depends_only_on_the_edge():
    """A cut edge shared by two pieces (traversed in opposite directions) is split identically,
    bit for bit, whatever the rest of the polygons."""
    rng = np.random.default_rng(3)
    p0, p1 = rng.normal(size=2), rng.normal(size=2) * 3
    q0, q1 = rng.normal(size=2), rng.normal(size=2) * 2
    a = np.array([p0, p1, [5.0, 5.0]])
    b = np.array([q0, q1, [4.0, 6.0]])
    c = np.array([p1, p0, [-3.0, 1.0], [-2.0, 7.0]])      # the edge p1 -> p0, other neighbours
    d = np.array([q1, q0, [-1.0, 2.0], [-5.0, 3.0]])
    a2, b2, ka = split_boundary(a, b, 0.3, 0.2)
    c2, d2, kc = split_boundary(c, d, 0.3, 0.2)
    first = a2[ka[0]:ka[1] + 1], b2[ka[0]:ka[1] + 1]
    second = c2[kc[0]:kc[1] + 1][::-1], d2[kc[0]:kc[1] + 1][::-1]
    assert len(first[0]) == len(second[0]) > 10
    assert np.array_equal(first[0], second[0]) and np.array_equal(first[1], second[1])
    assert np.array_equal(a2[ka], a) and np.array_equal(d2[kc], d)


# ----------------------------------------------------------------------------- random polygons
def _random_star(rng, n, power=1.0):
    """Star-shaped about the origin: sorted random angles, radii uniform in [0.2, 1] raised to
    ``power`` (spiky above 1).  An angular gap above pi makes it self-intersecting."""
    th = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(0.2, 1, n) ** power
    return np.column_stack([r * np.cos(th), r * np.sin(th)])


def _near_collinear(rng, n):
    """A rectangle whose sides carry random points pushed off the side by ~1e-9 of its size."""
    w, h = rng.uniform(0.5, 3, 2)
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h]])
    out = []
    for i in range(4):
        p, q = corners[i], corners[(i + 1) % 4]
        nrm = np.array([p[1] - q[1], q[0] - p[0]]) / np.linalg.norm(q - p)
        s = np.sort(rng.uniform(0, 1, max(1, n // 4) - 1))
        out += [p] + [p + (q - p) * x + nrm * rng.normal() * 1e-9 for x in s]
    return np.array(out)


def _random_pair(family, seed):
    rng = np.random.default_rng(seed)
    if family == "star":
        return _random_star(rng, rng.integers(5, 17)), _random_star(rng, rng.integers(5, 17))
    if family == "spiky":
        return _random_star(rng, rng.integers(5, 17), 3.0), _random_star(rng, rng.integers(5, 17), 2.5)
    if family == "near_collinear":
        return _near_collinear(rng, rng.integers(8, 21)), _random_star(rng, rng.integers(5, 13))
    a, b = _random_star(rng, rng.integers(5, 17), 2.0), _random_star(rng, rng.integers(5, 17))
    return (a * 1e-6, b * 1e-6 + 3e-6) if family == "tiny" else (a * 1e6 + 1e7, b * 1e6 + 1e7)


INPUT_ERRORS = r"self-intersecting outline|zero area|fewer than 3 distinct points"


@pytest.mark.parametrize("family", ["star", "spiky", "near_collinear", "tiny", "huge"])
@pytest.mark.parametrize("seed", range(2))
def test_random_simple_polygons_valid_or_specific_error(family, seed):
    """Property: any two outlines give a compatible triangulation with every triangle positive in
    both shapes (above the engine's degeneracy threshold) and the input outlines kept, or a
    ValueError naming what is wrong with the input - never a silent invalid mesh."""
    a, b = _random_pair(family, seed)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)
            ct = compatible_triangulation_from_contours(a, b)
    except ValueError as exc:
        assert re.search(INPUT_ERRORS, str(exc)), str(exc)
        assert find_self_intersection(a) is not None or find_self_intersection(b) is not None
        return
    check_compatible(ct)
    assert ct.stats["min_area_relative"] > 1e-12
    for X, p in ((ct.source_points, a), (ct.target_points, b)):
        # every input vertex is on the boundary (up to the merge of near-coincident ones)
        d = np.linalg.norm(X[:ct.n_boundary][None] - p[:, None], axis=2).min(axis=1)
        assert np.median(d) <= 1e-12 * np.ptp(p, axis=0).max()
    ARAPInterpolator(ct.source_points, ct.target_points, ct.triangles)   # accepted by the engine


# ----------------------------------------------------------------------------- errors
def test_options_record_and_errors():
    a = np.array(L_SHAPE, float)
    b = np.array(T_SHAPE[:6], float)
    opts = CompatibleOptions(smooth=False, detail=4.0)
    ct = compatible_triangulation(a, b, options=opts)
    assert ct.stats["max_edge"] == pytest.approx(np.sqrt(signed_area(a)) / 4.0)
    assert compatible_triangulation(a, b, options=opts, detail=8.0).stats["max_edge"] == \
        pytest.approx(np.sqrt(signed_area(a)) / 8.0)                   # a keyword overrides
    with pytest.raises(TypeError, match="unknown option.*smoothness"):
        compatible_triangulation(a, b, smoothness=True)
    with pytest.raises(ValueError, match="unknown method 'fan'"):
        compatible_triangulation(a, b, method="fan")
    with pytest.raises(ValueError, match="max_edge: both bounds must be positive"):
        compatible_triangulation(a, b, max_edge=(0.3, 0.0))


def test_error_different_counts():
    with pytest.raises(ValueError, match="same vertex count.*match_contours"):
        compatible_triangulation(np.array(L_SHAPE, float), np.array(T_SHAPE, float))


def test_error_opposite_orientation():
    a = np.array(U_SHAPE, float)
    with pytest.raises(ValueError, match="opposite orientations"):
        compatible_triangulation(a, a[::-1] + 1.0)


def test_error_repeated_point_and_zero_area():
    a = np.array(L_SHAPE, float)
    b = a.copy()
    b[3] = b[2]
    with pytest.raises(ValueError, match="target: repeated consecutive point at index 2"):
        compatible_triangulation(a, b)
    with pytest.raises(ValueError, match="source: zero area"):
        compatible_triangulation(np.array([[0, 0], [1, 0], [2, 0]], float), a[:3])


def test_error_self_intersection_names_polygon():
    a = np.array(U_SHAPE, float)
    b = a.copy()
    b[[2, 6]] = b[[6, 2]]                        # swap two vertices -> crossing edges
    with pytest.raises(ValueError, match=r"target: self-intersecting outline: segment \d+ and segment \d+"):
        compatible_triangulation(a, b)
    with pytest.raises(ValueError, match="target: self-intersecting"):
        compatible_triangulation_from_contours(a, b)


# ----------------------------------------------------------------------------- real contours
def _run_real(a, b, **kw):
    ct = compatible_triangulation_from_contours(a, b, **kw)
    _assert_result_shape(ct)
    check_compatible(ct)
    _assert_morph_ok(ct)
    return ct


@pytest.mark.parametrize("pair", BUNDLED_PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_bundled_real_pairs(pair):
    a = np.loadtxt(BUNDLED / f"{pair[0]}_points.txt")
    b = np.loadtxt(BUNDLED / f"{pair[1]}_points.txt")
    _run_real(a, b)


ALL_PAIRS = [("horse-1", "horse-10"), ("horse-1", "horse-17"), ("elephant-16", "elephant-19"),
             ("stef-04", "stef-08"), ("stef-01", "stef-03"), ("elephant-13", "camel-2"),
             ("horse-7", "deer-14")]


def test_pairs_list_is_current(shared_data):
    assert _pairs_txt(shared_data) == ALL_PAIRS


@pytest.mark.parametrize("pair", [p for p in ALL_PAIRS if p not in BUNDLED_PAIRS],
                         ids=lambda p: f"{p[0]}->{p[1]}")
def test_shared_shape_structure_pairs(shared_data, pair):
    d = shared_data / "2d" / "shape_structure_2d" / "polygons"
    _run_real(np.load(d / f"{pair[0]}_points.npy"), np.load(d / f"{pair[1]}_points.npy"))


@pytest.mark.parametrize("pair", ALL_PAIRS, ids=lambda p: f"{p[0]}->{p[1]}")
def test_shared_mpeg7_pairs(shared_data, pair):
    d = shared_data / "2d" / "mpeg7_ce_shape1" / "contours"
    # traced pixel contours (256 points), resampled on the matched boundary to 150 vertices
    _run_real(np.load(d / f"{pair[0]}_n256.npy"), np.load(d / f"{pair[1]}_n256.npy"), count=150)


def test_clockwise_matched_input_is_reversed_consistently():
    t = np.linspace(0, 2 * np.pi, 30, endpoint=False)
    a = np.column_stack([np.cos(t), np.sin(t)])[::-1]            # clockwise
    b = np.column_stack([1.5 * np.cos(t), 0.7 * np.sin(t) + 0.2 * np.cos(2 * t)])[::-1]
    ct = compatible_triangulation(a, b, max_edge=float("inf"))
    assert ct.stats["reversed"] is True
    assert np.allclose(ct.source_points[:30], a[::-1]) and np.allclose(ct.target_points[:30], b[::-1])
    check_compatible(ct)


def test_clockwise_input_with_split_boundary_maps_input_vertices():
    a = np.array(L_SHAPE, float)[::-1]
    b = np.array(T_SHAPE[:6], float)[::-1]
    ct = compatible_triangulation(a, b)
    assert ct.stats["reversed"] is True and ct.n_boundary > len(a)
    assert np.array_equal(ct.source_points[ct.input_vertices], a)
    assert np.array_equal(ct.target_points[ct.input_vertices], b)
    check_compatible(ct)


# --------------------------------------------------------------------------- dense outlines
def _blob(n, rx=1.0, ry=0.7):
    a = 2 * np.pi * np.arange(n) / n
    return np.column_stack([rx * np.cos(a), ry * np.sin(a)])


def _star(n, k=5, ro=1.2, ri=0.5):
    a = np.pi / 2 + 2 * np.pi * np.arange(n) / n
    r = ri + (ro - ri) * (0.5 + 0.5 * np.cos(k * (a - np.pi / 2)))
    return np.column_stack([r * np.cos(a), r * np.sin(a)])


def _arms(n, seed):
    """bench_2d's synthetic contour: five-armed blob, 20% angular jitter."""
    rng = np.random.default_rng(seed)
    t = (np.arange(n) + rng.uniform(-0.2, 0.2, n)) * (2 * np.pi / n)
    r = 1.0 + (0.35 + 0.1 * seed) * np.cos(5 * t + 0.3 * seed) + 0.1 * np.cos(2 * t + seed)
    return np.column_stack([r * np.cos(t), (1.0 + 0.2 * seed) * r * np.sin(t)])


@pytest.mark.parametrize("case", ["blob_star_700", "arms_900"])
def test_dense_outlines(case):
    """Densely sampled smooth outlines (Blender curves at a high resolution_u): the interior is
    built from a coarse boundary, the result stays valid, flip-free, of bounded size and quality,
    and its boundary is exactly the matched polygon."""
    if case == "blob_star_700":
        a, b = _blob(700), _star(700)
    else:
        a, b = _arms(900, 0), _arms(900, 1)
    a2, b2 = match_contours(a, b)
    ct = compatible_triangulation(a2, b2)
    _assert_result_shape(ct)
    n = ct.n_boundary
    assert n == len(a2)
    assert np.array_equal(ct.source_points[:n], a2) and np.array_equal(ct.target_points[:n], b2)
    assert ct.stats["coarse_boundary"] < n / 3          # the coarse route was taken
    ang = check_compatible(ct)
    assert ang >= 10.0
    assert ct.stats["min_area_relative"] > 1e-10
    assert len(ct.source_points) <= 8 * n                # proportionate refinement
    assert ct.n_steiner <= 5 * n
    _assert_morph_ok(ct)


def _pixel_contour(mask):
    """Boundary of a 4-connected pixel blob traced along pixel edges (a staircase outline)."""
    h, w = mask.shape
    edges = {}
    for y in range(h):
        for x in range(w):
            if not mask[y, x]:
                continue
            for (dx, dy), (p, q) in (((0, -1), ((x, y), (x + 1, y))), ((1, 0), ((x + 1, y), (x + 1, y + 1))),
                                     ((0, 1), ((x + 1, y + 1), (x, y + 1))), ((-1, 0), ((x, y + 1), (x, y)))):
                yy, xx = y + dy, x + dx
                if not (0 <= yy < h and 0 <= xx < w and mask[yy, xx]):
                    edges[p] = q
    start = next(iter(edges))
    out, p = [start], edges[start]
    while p != start:
        out.append(p)
        p = edges[p]
    return np.array(out, float)


def test_pixel_staircases_fall_back_to_resampling():
    """Full-resolution pixel contours: the coarse route cannot fan staircase chains in, so the
    matched outlines are resampled (and said so) instead of overlaying thousands of points."""
    yy, xx = np.mgrid[0:100, 0:100]
    blob = (xx - 50) ** 2 / 45 ** 2 + (yy - 50) ** 2 / 28 ** 2 <= 1
    star = np.hypot(xx - 50, yy - 50) <= 28 + 16 * np.cos(5 * np.arctan2(yy - 50, xx - 50))
    a, b = _pixel_contour(blob), _pixel_contour(star)
    a2, b2 = match_contours(a, b)
    assert len(a2) > 300
    ct = compatible_triangulation(a2, b2)
    check_compatible(ct)
    if "resampled_boundary" in ct.stats:
        assert ct.n_boundary == ct.stats["resampled_boundary"] <= len(a2)
        assert "resampled" in ct.stats["message"] and len(ct.input_vertices) == 0
        # the resampled boundary lies on the input outlines
        for X, p in ((ct.source_points[:ct.n_boundary], a2), (ct.target_points[:ct.n_boundary], b2)):
            q, r = p, np.roll(p, -1, axis=0)
            d = r - q
            s = np.clip(((X[:, None] - q[None]) * d[None]).sum(2) / (d * d).sum(1)[None], 0, 1)
            dist = np.linalg.norm(q[None] + s[..., None] * d[None] - X[:, None], axis=2).min(axis=1)
            assert dist.max() < 1e-9
    else:
        assert ct.stats["coarse_boundary"] < len(a2) / 2
    assert len(ct.source_points) <= 8 * ct.n_boundary
    _assert_morph_ok(ct)


def test_dense_coarsening_can_be_disabled_and_fans_are_valid_without_splitting():
    a2, b2 = match_contours(_blob(400), _star(400, ro=1.0, ri=0.7))
    ct = compatible_triangulation(a2, b2, max_edge=float("inf"))
    assert "coarse_boundary" in ct.stats
    check_compatible(ct)
    ct2 = compatible_triangulation(a2[::3], b2[::3], coarsen=False)
    assert "coarse_boundary" not in ct2.stats
    check_compatible(ct2)
