"""ARAPInterpolator: the closed-form vertex paths of §2.2-2.3."""
import numpy as np
import pytest
from scipy.linalg import fractional_matrix_power
from scipy.spatial.distance import pdist
from scipy.spatial.transform import Rotation

from core import ARAPInterpolator, count_flipped, signed_volumes
from core.engine.affine import rotation_2d
from core.engine.primitives import bend, tetra_box, triangle_grid, twist


def _diag(*xs):
    return np.linalg.norm(np.ptp(np.vstack(xs), axis=0))


def strip_2d(nx=41, ny=5, length=10.0, width=1.0):
    p, t = triangle_grid(nx, ny, length, width)
    return p - [0, width / 2], t


def bar_3d(nx=21, n=4, length=10.0, width=1.0):
    p, t = tetra_box(nx, n, n, (length, width, width))
    return p - [0, width / 2, width / 2], t


@pytest.fixture(scope="module")
def bent_strip():
    p, t = strip_2d()
    return p, bend(p, np.deg2rad(120)), t


@pytest.fixture(scope="module")
def bent_bar():
    p, t = bar_3d()
    return p, twist(bend(p, np.deg2rad(100)), np.deg2rad(60)), t


@pytest.mark.parametrize("case", ["bent_strip", "bent_bar"])
@pytest.mark.parametrize("kw", [{}, {"symmetric": True}, {"weighting": "uniform"}, {"anchor": 3},
                                {"rotation": "svd"}, {"rotation": "linear"}])
def test_exact_endpoints(case, kw, request):
    p, q, t = request.getfixturevalue(case)
    m = ARAPInterpolator(p, q, t, **kw)
    tol = 1e-9 * _diag(p, q)
    assert np.abs(m(0.0) - p).max() <= tol
    assert np.abs(m(1.0) - q).max() <= tol
    assert m(0.5).dtype == np.float64 and m(0.5).shape == p.shape


@pytest.mark.parametrize("stretch", ["linear", "log", "auto"])
def test_single_triangle_follows_eq5_up_to_translation(stretch):
    p = np.array([[0.0, 0.0], [2.0, 0.0], [0.3, 1.0]])
    a = rotation_2d(np.deg2rad(130.0)) @ np.array([[1.5, 0.4], [0.4, 0.7]])  # R_gamma S, S SPD
    q = p @ a.T + [4.0, -1.0]
    m = ARAPInterpolator(p, q, [[0, 1, 2]], stretch=stretch)
    gamma = np.deg2rad(130.0)
    s = np.array([[1.5, 0.4], [0.4, 0.7]])
    for t in [0.1, 0.35, 0.5, 0.8, -0.5, 1.5]:
        log = stretch == "log" or (stretch == "auto" and not 0 <= t <= 1)
        st = fractional_matrix_power(s, t).real if log else (1 - t) * np.eye(2) + t * s
        at = rotation_2d(t * gamma) @ st
        v = m(t)
        expect = p @ at.T
        assert np.allclose(v - v.mean(0), expect - expect.mean(0), atol=1e-12)
        # the area-weighted centroid moves linearly
        assert np.allclose(v.mean(0), (1 - t) * p.mean(0) + t * q.mean(0))


@pytest.mark.parametrize("degrees", [30, 179, 181, 270, 350])
def test_rigid_pair_2d_moves_rigidly_the_short_way(degrees):
    p, t = strip_2d(21, 4)
    rot = rotation_2d(np.deg2rad(degrees))
    q = p @ rot.T + [3.0, -2.0]
    m = ARAPInterpolator(p, q, t)
    d0 = pdist(p)
    short = np.deg2rad(degrees if degrees <= 180 else degrees - 360)
    for tt in [0.25, 0.5, 0.75, -0.5, 1.5]:
        v = m(tt)
        assert np.abs(pdist(v) - d0).max() < 1e-9
        # rotation at t is t * (short-way angle)
        a = np.linalg.lstsq(np.c_[p - p.mean(0)], v - v.mean(0), rcond=None)[0].T
        assert np.allclose(a, rotation_2d(tt * short), atol=1e-9)


@pytest.mark.parametrize("degrees", [45, 200, 350])
def test_rigid_pair_3d_moves_rigidly(degrees):
    p, t = bar_3d(9, 3, 4.0)
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    rot = Rotation.from_rotvec(np.deg2rad(degrees) * axis).as_matrix()
    q = p @ rot.T + [1.0, 5.0, -3.0]
    m = ARAPInterpolator(p, q, t)
    d0 = pdist(p)
    for tt in [0.2, 0.5, 0.9, -0.5, 1.5]:
        assert np.abs(pdist(m(tt)) - d0).max() < 1e-9
    # turns the short way: total turn at t=0.5 is half of min(deg, 360-deg)
    v = m(0.5)
    a = np.linalg.lstsq(p - p.mean(0), v - v.mean(0), rcond=None)[0].T
    half = np.rad2deg(np.linalg.norm(Rotation.from_matrix(a).as_rotvec()))
    assert np.isclose(half, min(degrees, 360 - degrees) / 2, atol=1e-6)


def test_strip_bent_270_keeps_length_and_never_flips():
    p, t = strip_2d(81, 5)
    q = bend(p, np.deg2rad(270))
    m = ARAPInterpolator(p, q, t)
    centre = np.flatnonzero(np.isclose(p[:, 1], 0.0))
    centre = centre[np.argsort(p[centre, 0])]
    length0 = np.sum(np.linalg.norm(np.diff(p[centre], axis=0), axis=1))
    for tt in np.linspace(0, 1, 21):
        v = m(tt)
        assert count_flipped(v, t) == 0
        length = np.sum(np.linalg.norm(np.diff(v[centre], axis=0), axis=1))
        assert abs(length / length0 - 1) < 0.01
    # every triangle turns by its own share of the bend, 0 at the root end, 270 at the tip
    x = p[t].mean(axis=1)[:, 0]
    assert np.allclose(np.rad2deg(m.rotations), 270 * x / 10, atol=2.0)


def test_bar_twisted_300_morphs_smoothly():
    p, t = bar_3d(31, 4)
    q = twist(p, np.deg2rad(300))
    m = ARAPInterpolator(p, q, t)
    ends = p[:, 0] > 9.9
    angles = []
    for tt in np.linspace(0, 1, 21):
        v = m(tt)
        assert count_flipped(v, t) == 0
        assert abs(np.ptp(v[:, 0]) / 10.0 - 1) < 0.02  # no collapse along the bar
        a, b = p[ends][:, 1:], v[ends][:, 1:] - v[ends][:, 1:].mean(0)
        cross = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
        angles.append(np.arctan2(cross, np.sum(a * b)))
    # the far end's twist grows steadily from 0 to 300 degrees (never the short way back)
    turn = np.rad2deg(np.unwrap(angles))
    assert np.all(np.diff(turn) > 5) and np.isclose(turn[-1], 300, atol=1e-6)
    # linear blending collapses the twisted cross-section at t = 0.5
    lin = ARAPInterpolator(p, q, t, rotation="linear")
    assert m.rigidity(0.5) < 0.5 * lin.rigidity(0.5)


@pytest.mark.parametrize("case", ["bent_strip", "bent_bar"])
def test_symmetric_variant_is_symmetric(case, request):
    p, q, t = request.getfixturevalue(case)
    fwd = ARAPInterpolator(p, q, t, symmetric=True)
    bwd = ARAPInterpolator(q, p, t, symmetric=True)
    for tt in [0.0, 0.2, 0.5, 0.7, 1.0]:
        assert np.abs(fwd(tt) - bwd(1 - tt)).max() < 1e-9 * _diag(p, q)


def test_symmetric_variant_handles_different_areas_better():
    # target strip twice as long: the plain solution is pulled toward the source
    p, t = strip_2d(21, 4)
    q = bend(p * [2.0, 1.0], np.deg2rad(90))
    fwd = ARAPInterpolator(p, q, t, symmetric=True)
    bwd = ARAPInterpolator(q, p, t, symmetric=True)
    assert np.abs(fwd(0.3) - bwd(0.7)).max() < 1e-9
    plain_f = ARAPInterpolator(p, q, t)
    plain_b = ARAPInterpolator(q, p, t)
    assert np.abs(plain_f(0.3) - plain_b(0.7)).max() > 1e-3  # the plain variant is not symmetric


@pytest.mark.parametrize("case", ["bent_strip", "bent_bar"])
def test_extrapolation_is_finite(case, request):
    p, q, t = request.getfixturevalue(case)
    for kw in [{}, {"symmetric": True}]:
        m = ARAPInterpolator(p, q, t, **kw)
        for tt in [-0.5, 1.5, -2.0, 3.0]:
            assert np.all(np.isfinite(m(tt)))


def test_frames_match_single_calls_and_linear_mode_is_vertex_blend(bent_bar):
    p, q, t = bent_bar
    m = ARAPInterpolator(p, q, t)
    ts = [-0.5, 0.0, 0.3, 0.6, 1.0, 1.5]
    fr = m.frames(ts)
    assert fr.shape == (len(ts), len(p), 3)
    assert np.allclose(fr, np.array([m(x) for x in ts]), atol=1e-12)
    lin = ARAPInterpolator(p, q, t, rotation="linear")
    assert np.allclose(lin(0.3), 0.7 * p + 0.3 * q)


def test_result_does_not_depend_on_vertex_numbering(bent_strip):
    p, q, t = bent_strip
    perm = np.random.default_rng(0).permutation(len(p))
    inv = np.argsort(perm)
    a = ARAPInterpolator(p, q, t)(0.4)
    b = ARAPInterpolator(p[perm], q[perm], inv[t])(0.4)
    assert np.allclose(a, b[inv], atol=1e-10)


def test_anchor_vertex_moves_linearly(bent_strip):
    p, q, t = bent_strip
    m = ARAPInterpolator(p, q, t, anchor=17)
    for tt in [0.25, 0.5, 1.5]:
        assert np.allclose(m(tt)[17], (1 - tt) * p[17] + tt * q[17], atol=1e-12)


def test_uniform_and_area_weighting_agree_on_uniform_meshes_and_differ_otherwise(bent_strip):
    p, q, t = bent_strip
    a = ARAPInterpolator(p, q, t)(0.5)
    u = ARAPInterpolator(p, q, t, weighting="uniform")(0.5)
    assert np.allclose(a, u, atol=1e-9)  # all triangles of the grid have the same area
    # a graded grid: refine one end
    g = p.copy()
    g[:, 0] = 10 * (p[:, 0] / 10) ** 2
    # a stretch varying along the strip, which no mesh can follow exactly
    qg = bend(g * np.c_[np.ones(len(g)), 1 + 0.3 * np.sin(g[:, 0])], np.deg2rad(120))
    a = ARAPInterpolator(g, qg, t)(0.5)
    u = ARAPInterpolator(g, qg, t, weighting="uniform")(0.5)
    assert np.abs(a - u).max() > 1e-4


def test_arap_keeps_volume_where_linear_blending_loses_it(bent_bar):
    p, q, t = bent_bar
    q = bend(p, np.deg2rad(160))
    arap = ARAPInterpolator(p, q, t)
    lin = ARAPInterpolator(p, q, t, rotation="linear")
    v0 = signed_volumes(p, t).sum()
    assert abs(signed_volumes(arap(0.5), t).sum() / v0 - 1) < 0.03
    assert signed_volumes(lin(0.5), t).sum() / v0 < 0.9


def test_disconnected_components_each_follow_their_own_centroid():
    p1, t1 = strip_2d(6, 3)
    p = np.vstack([p1, p1 + [0, 5]])
    t = np.vstack([t1, t1 + len(p1)])
    rot = rotation_2d(np.deg2rad(90))
    q = np.vstack([p1 @ rot.T, p1 + [0, 5] + [3, 0]])
    m = ARAPInterpolator(p, q, t)
    v = m(0.5)
    assert np.abs(pdist(v[: len(p1)]) - pdist(p1)).max() < 1e-9
    assert np.allclose(v[len(p1):], p1 + [0, 5] + [1.5, 0])


def test_morph_method_is_the_call(bent_strip):
    p, q, t = bent_strip
    m = ARAPInterpolator(p, q, t)
    assert np.array_equal(m.morph(0.3), m(0.3))
    assert np.allclose(m.frames([0.3])[0], m(0.3), rtol=0, atol=1e-12)
