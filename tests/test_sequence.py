"""Pose sequences: ARAPSequence through several key shapes, its key splines, and the surface path."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial.transform import Rotation

from core import ARAPInterpolator, ARAPSequence, count_flipped
from core.engine import jit
from core.engine.affine import affine_maps, polar_decomposition, rotation_2d
from core.engine.key_splines import KeySpline
from core.engine.primitives import bend, tetra_box, triangle_grid, twist
from core.engine.rotations import rotation_from_vector

KINDS = ("cubic", "catmull-rom", "linear")


def strip_2d(nx=61, ny=4, length=10.0):
    p, t = triangle_grid(nx, ny, length, 1.0)
    return p - [0, 0.5], t


def bar_3d(nx=21, ny=4):
    p, t = tetra_box(nx, ny, ny, (10.0, 1.0, 1.0))
    return p - [0, 0.5, 0.5], t


def diag(x):
    return float(np.linalg.norm(np.ptp(np.reshape(x, (-1, np.shape(x)[-1])), axis=0)))


def rotate_about_centroid(p, rot):
    c = p.mean(axis=0)
    return (p - c) @ rot.T + c


def pairwise_chain(keys, simplices):
    """The pair morphs K_i -> K_{i+1} played one after another over key times 0, 1, ..., m."""
    pairs = [ARAPInterpolator(a, b, simplices) for a, b in zip(keys[:-1], keys[1:])]

    def path(t):
        i = min(int(np.floor(t)), len(pairs) - 1)
        return pairs[i](t - i)

    return path


def velocity_jump(path, t, h=1e-4):
    """Largest change of vertex velocity across t (one-sided difference quotients)."""
    before = (path(t) - path(t - h)) / h
    after = (path(t + h) - path(t)) / h
    return float(np.abs(after - before).max())


# ---------------------------------------------------------------------------- key splines
def test_natural_cubic_spline_matches_scipy_and_is_c2():
    times = np.array([0.0, 0.7, 2.0, 2.5, 4.0])
    values = np.array([0.0, 1.0, -0.5, 0.3, 2.0])
    spline = KeySpline(times, "cubic")
    ref = CubicSpline(times, values, bc_type="natural")
    for t in np.linspace(0, 4, 37):
        assert np.isclose(spline(values, t), ref(t), atol=1e-12)
    np.testing.assert_allclose(spline.slopes(values), ref(times, 1), atol=1e-12)


def test_catmull_rom_is_local_and_cubic_kinds_reproduce_lines():
    times = np.array([0.0, 1.0, 1.5, 3.0, 4.0, 6.0])
    values = np.array([0.0, 2.0, 1.0, 0.5, 3.0, 1.0])
    moved = values.copy()
    moved[4] += 10.0
    spline = KeySpline(times, "catmull-rom")
    for t in np.linspace(0.0, 1.5, 7):  # segments 0-1 and 1-2 do not see key 4
        assert spline(values, t) == spline(moved, t)
    assert spline(values, 3.5) != spline(moved, 3.5)
    for kind in KINDS:
        s = KeySpline(times, kind)
        line = 2.0 * times - 1.0
        for t in (-1.0, 0.3, 1.2, 2.9, 5.5, 7.0):  # inside and beyond the keys
            assert np.isclose(s(line, t), 2.0 * t - 1.0, atol=1e-12), (kind, t)


def test_key_spline_errors():
    with pytest.raises(ValueError, match="interpolation must be one of"):
        KeySpline([0, 1], "quadratic")
    with pytest.raises(ValueError, match="at least 2 key times"):
        KeySpline([0.0], "cubic")
    with pytest.raises(ValueError, match=r"increase strictly: time 2 \(1.0\) is not after time 1"):
        KeySpline([0.0, 1.0, 1.0], "cubic")
    with pytest.raises(ValueError, match="finite"):
        KeySpline([0.0, np.nan], "cubic")


# ---------------------------------------------------------------------------- pair equivalence
@pytest.mark.parametrize("dim", (2, 3))
@pytest.mark.parametrize("kind", KINDS)
def test_two_keys_equal_the_pair_morph(dim, kind):
    """With two keys every kind is the pair morph: both cubic splines through two points are lines."""
    if dim == 2:
        p, t = strip_2d()
        q = bend(p, np.deg2rad(200))
    else:
        p, t = bar_3d()
        q = bend(twist(p, np.deg2rad(250)), np.deg2rad(120))
    pair = ARAPInterpolator(p, q, t)
    seq = ARAPSequence([p, q], t, interpolation=kind)
    ts = [0.0, 0.3, 0.5, 0.8, 1.0]
    tol = 1e-9 * diag(np.vstack([p, q]))
    for x in ts:
        assert np.abs(seq(x) - pair(x)).max() <= tol, x
    assert np.abs(seq.frames(ts) - pair.frames(ts)).max() <= tol
    np.testing.assert_allclose(seq.rotations[1], pair.rotations, atol=1e-12)
    # outside the keys with stretch="linear": the paper's rule continued, A(t) = R(t log R) ((1 - t) I + t S)
    r, stretch = polar_decomposition(affine_maps(p, q, t))
    linear = ARAPSequence([p, q], t, interpolation=kind, stretch="linear")
    turn = linear.rotations[1]
    for x in (-0.5, 1.7):
        rot = rotation_2d(x * turn) if dim == 2 else rotation_from_vector(x * turn)
        expected = rot @ ((1 - x) * np.eye(dim) + x * stretch)
        np.testing.assert_allclose(linear.target_maps(x), expected, atol=1e-12)
    anchored = ARAPSequence([p, q], t, interpolation=kind, anchor=5)
    assert np.abs(anchored(0.4) - ARAPInterpolator(p, q, t, anchor=5)(0.4)).max() <= tol


@pytest.mark.parametrize("dim", (2, 3))
@pytest.mark.parametrize("stretch", ("auto", "linear", "log"))
def test_two_key_linear_sequence_equals_the_pair_inside_and_outside(dim, stretch):
    """Same stretch option, same default: the pair's log path outside [0, 1] is the sequence's too."""
    if dim == 2:
        p, t = strip_2d()
        q = bend(p * [1.0, 1.6], np.deg2rad(120))  # stretched: linear and log paths differ outside
    else:
        p, t = bar_3d()
        q = bend(twist(p * [1.5, 1, 0.7], np.deg2rad(90)), np.deg2rad(60))
    kwargs = {} if stretch == "auto" else {"stretch": stretch}
    pair = ARAPInterpolator(p, q, t, **kwargs)
    seq = ARAPSequence([p, q], t, interpolation="linear", **kwargs)
    tol = 1e-9 * diag(np.vstack([p, q]))
    ts = (-0.5, 0.5, 1.5)
    for x in ts:
        np.testing.assert_allclose(seq.target_maps(x), pair.target_maps(x), atol=1e-9)
        assert np.abs(seq(x) - pair(x)).max() <= tol, x
    assert np.abs(seq.frames(ts) - pair.frames(ts)).max() <= tol
    if stretch == "auto":  # outside the keys the default is not the linear stretch
        linear = ARAPSequence([p, q], t, interpolation="linear", stretch="linear")
        assert np.abs(linear(1.5) - seq(1.5)).max() > 1e3 * tol
        assert np.abs(linear(0.5) - seq(0.5)).max() <= tol


def test_unknown_stretch_is_a_clear_error():
    p, t = strip_2d()
    with pytest.raises(ValueError, match="stretch must be one of"):
        ARAPSequence([p, bend(p, 1.0)], t, stretch="cubic")


# ---------------------------------------------------------------------------- exactness
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dim", (2, 3))
def test_exact_at_every_key(kind, dim):
    if dim == 2:
        p, t = strip_2d()
        keys = [p, bend(p, np.deg2rad(100)), bend(p * [1.0, 1.3], np.deg2rad(230)) + [3, -1], bend(p, -0.8)]
    else:
        p, t = bar_3d()
        keys = [p, twist(p, 1.5), bend(twist(p, 3.0), 1.2) + [0, 2, 0], bend(p * [1.1, 1, 1], -2.0)]
    times = [0.0, 0.7, 2.0, 2.5]
    copies = [k.copy() for k in keys]
    seq = ARAPSequence(keys, t, times, interpolation=kind)
    assert all(np.array_equal(a, b) for a, b in zip(keys, copies))  # the inputs are left alone
    np.testing.assert_allclose(ARAPSequence(np.array(keys), t, times, interpolation=kind)(1.3), seq(1.3), atol=1e-12)
    tol = 1e-9 * diag(np.array(keys))
    for ti, key in zip(times, keys):
        assert np.abs(seq(ti) - key).max() <= tol, ti
    assert np.abs(seq.frames(times) - np.array(keys)).max() <= tol
    mid = np.linspace(0, 2.5, 11)
    np.testing.assert_allclose(seq.frames(mid), np.array([seq(x) for x in mid]), atol=1e-12)


# ---------------------------------------------------------------------------- rigid motion
@pytest.mark.parametrize("kind", ("cubic", "catmull-rom"))
@pytest.mark.parametrize("dim", (2, 3))
def test_rigid_body_turned_in_thirds_moves_at_constant_angular_speed(kind, dim):
    """Keys 0, 120, 240, 360 degrees at times 0..3: the body turns 120 degrees per unit time, also
    through the keys (no slowing there) and beyond them (linear continuation)."""
    if dim == 2:
        p, t = triangle_grid(8, 5, 2.0, 1.0)
        p = p + [0.3, -0.2]
        axis = None

        def turned(deg):
            return Rotation.from_euler("z", deg, degrees=True).as_matrix()[:2, :2]
    else:
        p, t = tetra_box(5, 4, 3, (2.0, 1.0, 0.7))
        axis = np.array([1.0, 2.0, 2.0]) / 3.0

        def turned(deg):
            return Rotation.from_rotvec(np.deg2rad(deg) * axis).as_matrix()
    keys = [rotate_about_centroid(p, turned(a)) for a in (0, 120, 240, 360)]
    seq = ARAPSequence(keys, t, interpolation=kind)
    key_turns = np.rad2deg(seq.rotations if dim == 2 else seq.rotations @ axis)
    np.testing.assert_allclose(key_turns, np.array([0, 120, 240, 360])[:, None] * np.ones(len(t)), atol=1e-6)
    tol = 1e-9 * diag(p)
    for x in np.linspace(-0.5, 3.5, 33):
        assert np.abs(seq(x) - rotate_about_centroid(p, turned(120.0 * x))).max() <= tol, x


# ---------------------------------------------------------------------------- bending bar
def test_bar_bent_0_90_180_keeps_its_length_and_never_flips():
    p, t = strip_2d(81, 5)
    keys = [bend(p, np.deg2rad(a)) for a in (0, 90, 180)]
    seq = ARAPSequence(keys, t)
    centre = np.flatnonzero(np.isclose(p[:, 1], 0.0))
    centre = centre[np.argsort(p[centre, 0])]
    length0 = np.sum(np.linalg.norm(np.diff(p[centre], axis=0), axis=1))
    tips = []
    for x in np.linspace(0, 2, 21):
        v = seq(x)
        assert seq.flipped(v) == 0
        length = np.sum(np.linalg.norm(np.diff(v[centre], axis=0), axis=1))
        assert abs(length / length0 - 1) < 0.01, x
        d = v[centre[-1]] - v[centre[-2]]
        tips.append(np.arctan2(d[1], d[0]))
    # the tip turns at a steady speed from 0 to (almost, it is the last segment's direction) 180 degrees,
    # with no slowing at the middle key
    turn = np.rad2deg(np.unwrap(tips))
    d = keys[-1][centre[-1]] - keys[-1][centre[-2]]
    assert np.isclose(turn[-1], np.rad2deg(np.arctan2(d[1], d[0])), atol=1e-6) and turn[-1] > 178
    assert np.ptp(np.diff(turn)) < 1e-3 * np.mean(np.diff(turn))


def test_cubic_path_has_no_velocity_jump_at_an_inner_key():
    """Bent 0, 120, 60 degrees: the chained pair morphs turn back abruptly at the middle key."""
    p, t = strip_2d()
    keys = [bend(p, np.deg2rad(a)) for a in (0, 120, 60)]
    chain = velocity_jump(pairwise_chain(keys, t), 1.0)
    for kind in ("cubic", "catmull-rom"):
        smooth = velocity_jump(ARAPSequence(keys, t, interpolation=kind), 1.0)
        assert smooth < 1e-3 * chain, (kind, smooth, chain)
    # also for uneven key times (the chain then runs at different speeds before and after the key)
    uneven = ARAPSequence(keys, t, times=[0.0, 0.4, 2.0])
    assert velocity_jump(uneven, 0.4) < 1e-3 * chain
    # the piecewise sequence is exactly the chain: same energy reference aside, same jump
    piecewise = velocity_jump(ARAPSequence(keys, t, interpolation="linear"), 1.0)
    assert 0.9 < piecewise / chain < 1.1
    # and for a steady bend (0, 90, 180) too: the chain's centroid path has a corner at the key
    keys = [bend(p, np.deg2rad(a)) for a in (0, 90, 180)]
    assert velocity_jump(ARAPSequence(keys, t), 1.0) < 1e-3 * velocity_jump(pairwise_chain(keys, t), 1.0)


def test_key_branches_follow_the_previous_key_past_half_a_turn():
    """Keys 160 degrees apart: a strip bent 0, 160, 320, 480 degrees and a bar twisted 0, 110, 220,
    330 degrees keep turning the same way (a single pair would take 480 as 120 and 330 as -30)."""
    p, t = strip_2d(121, 5)
    keys = [bend(p, np.deg2rad(a)) for a in (0, 160, 320, 480)]
    seq = ARAPSequence(keys, t)
    tip = np.argmax(p[t].mean(axis=1)[:, 0])
    assert np.all(np.diff(seq.rotations[:, tip]) > np.deg2rad(155))
    assert all(seq.flipped(x) == 0 for x in np.linspace(0, 3, 31))

    p, t = bar_3d(31, 4)
    keys = [twist(p, np.deg2rad(a)) for a in (0, 110, 220, 330)]
    seq = ARAPSequence(keys, t)
    ends = p[:, 0] > 9.9
    angles = []
    for x in np.linspace(0, 3, 31):
        v = seq(x)
        assert count_flipped(v, t) == 0
        a, b = p[ends][:, 1:], v[ends][:, 1:] - v[ends][:, 1:].mean(0)
        angles.append(np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b)))
    turn = np.rad2deg(np.unwrap(angles))
    assert np.all(np.diff(turn) > 5) and np.isclose(turn[-1], 330, atol=1e-6)


def test_a_key_step_over_half_a_turn_does_not_tear_the_rotations():
    """Bent 20 then 220 degrees: from key 1 to key 2 the tip turns by 200 degrees, so nearest-to-the-
    previous-key alone would give the tip -140 and tear the strip where the step crosses 180; the
    neighbour consistency keeps the rotations continuous along the strip, as for a pair."""
    p, t = strip_2d(81, 5)
    keys = [p, bend(p, np.deg2rad(20)), bend(p, np.deg2rad(220))]
    seq = ARAPSequence(keys, t)
    along = np.argsort(p[t].mean(axis=1)[:, 0])
    turn = np.rad2deg(seq.rotations[2][along])
    assert np.abs(np.diff(turn)).max() < 5 and turn[-1] > 200
    assert all(seq.flipped(x) == 0 for x in np.linspace(0, 2, 21))


def test_auto_kernel_follows_the_engine_threshold_and_disk_cache(monkeypatch):
    """The sequence decides like the pair (jit.worth_compiling): from jit.COMPILE_THRESHOLD or with a cache."""
    if not jit.available():
        pytest.skip("numba is not installed")
    p, t = strip_2d()
    keys = [p, bend(p, 1.0)]
    jit.kernels("engine.sequence_rhs")  # imported (decorated) with the real cache setting, not the patched one
    monkeypatch.setattr(jit, "cache_enabled", lambda: False)
    monkeypatch.setattr(jit, "COMPILE_THRESHOLD", 10**9)
    assert ARAPSequence(keys, t).kernel == "numpy"
    monkeypatch.setattr(jit, "cache_enabled", lambda: True)
    assert ARAPSequence(keys, t).kernel == "compiled"
    monkeypatch.setattr(jit, "cache_enabled", lambda: False)
    monkeypatch.setattr(jit, "COMPILE_THRESHOLD", len(t))
    assert ARAPSequence(keys, t).kernel == "compiled"


def test_sequence_kernels_go_to_the_configured_disk_cache(tmp_path):
    """A fresh process with jit.configure(folder): the sequence pass's machine code lands in that folder."""
    if not jit.available():
        pytest.skip("numba is not installed")
    root = Path(__file__).resolve().parents[1]
    cache = tmp_path / "kernels"
    code = (
        f"import sys; sys.path.insert(0, {str(root)!r})\n"
        "from core.engine import jit\n"
        f"jit.configure({str(cache)!r})\n"
        "from core import ARAPSequence\n"
        "from core.engine.primitives import triangle_grid\n"
        "p, t = triangle_grid(4, 3)\n"
        "ARAPSequence([p, p * [1.5, 1.0], p * [2.0, 1.2]], t, kernel='compiled')(0.5)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
    assert any(f.suffix == ".nbi" and f.name.startswith("sequence_rhs") for f in cache.rglob("*"))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dim", (2, 3))
def test_compiled_pass_matches_the_numpy_path(kind, dim):
    if not jit.available():
        pytest.skip("numba is not installed")
    if dim == 2:
        p, t = strip_2d()
        keys = [p, bend(p, np.deg2rad(100)), bend(p * [1.0, 1.3], np.deg2rad(230)), bend(p, -0.8)]
    else:
        p, t = bar_3d()
        keys = [p, twist(p, 1.5), bend(twist(p, 3.0), 1.2), bend(p * [1.1, 1, 1], -2.0)]
    compiled = ARAPSequence(keys, t, [0.0, 0.7, 2.0, 2.5], interpolation=kind, kernel="compiled")
    numpy_path = ARAPSequence(keys, t, [0.0, 0.7, 2.0, 2.5], interpolation=kind, kernel="numpy")
    assert (compiled.kernel, numpy_path.kernel) == ("compiled", "numpy")
    ts = [-0.4, 0.0, 0.35, 0.7, 1.6, 2.5, 3.1]
    np.testing.assert_allclose(compiled.frames(ts), numpy_path.frames(ts), atol=1e-12)
    np.testing.assert_allclose(compiled(1.1), numpy_path(1.1), atol=1e-12)
    # "auto" stays on numpy below the compile threshold
    assert ARAPSequence(keys, t, kernel="auto").kernel == "numpy"


# ---------------------------------------------------------------------------- input errors
def test_errors_name_the_key():
    p, t = strip_2d(11, 3)
    q = bend(p, 1.0)
    with pytest.raises(ValueError, match="at least 2 key shapes, got 1"):
        ARAPSequence([p], t)
    with pytest.raises(ValueError, match=r"key shape 2 has shape \(33, 3\) but key shape 0 has \(33, 2\)"):
        ARAPSequence([p, q, np.c_[p, np.zeros(len(p))]], t)
    bad = q.copy()
    bad[4] = np.nan
    with pytest.raises(ValueError, match="key shape 1 has NaN or infinite coordinates at vertices 4"):
        ARAPSequence([p, bad], t)
    with pytest.raises(ValueError, match="got 3 key shapes but 2 key times"):
        ARAPSequence([p, q, p], t, times=[0, 1])
    with pytest.raises(ValueError, match="increase strictly"):
        ARAPSequence([p, q, p], t, times=[0, 2, 1])
    with pytest.raises(ValueError, match="interpolation must be one of"):
        ARAPSequence([p, q], t, interpolation="spline")
    flat = p.copy()
    flat[t[0]] = flat[t[0][0]] + [[0, 0], [1, 0], [2, 0]]  # triangle 0 collapsed onto a line
    with pytest.raises(ValueError, match="key shape 0: simplices 0.* have zero area"):
        ARAPSequence([flat, q], t)
    mirrored = q * [1.0, -1.0]
    with pytest.raises(ValueError, match="key shape 2: simplices 0, 1, 2, 3, 4, ... .40 in all. are flipped"):
        ARAPSequence([p, q, mirrored], t)
    seq = ARAPSequence([p, q, mirrored], t, allow_flipped=True)
    assert len(seq.flipped_input[2]) == len(t) and len(seq.flipped_input[1]) == 0
    assert np.all(np.isfinite(seq(1.5)))
    # a mirrored key (every simplex flipped) has no stretch logarithm: outside the keys every simplex
    # keeps the linear spline of S (with keys 0 and 1 alone the default would take the log path)
    outside = ARAPSequence([p, q, mirrored], t, allow_flipped=True, stretch="linear")
    assert np.all(np.isfinite(seq(2.5)))
    np.testing.assert_allclose(seq.parameters(2.5)[1:], outside.parameters(2.5)[1:], atol=1e-12)
    np.testing.assert_allclose(seq.parameters(-0.5)[1:], outside.parameters(-0.5)[1:], atol=1e-12)
    with pytest.raises(ValueError, match="finite"):
        seq(np.inf)
    with pytest.raises(ValueError, match="anchor vertex 99 is out of range"):
        ARAPSequence([p, q], t, anchor=99)
    with pytest.raises(ValueError, match="kernel must be one of"):
        ARAPSequence([p, q], t, kernel="fast")


# ---------------------------------------------------------------------------- surfaces (3D pipeline)
@pytest.fixture(scope="module")
def cylinder_keys():
    from datapaths import TEST_DATA

    from core import read_obj

    cyl = TEST_DATA / "3d" / "cragl_cylinder"
    s, f = read_obj(cyl / "cylinder.obj")
    return [s] + [read_obj(cyl / "poses-2" / f"{name}.obj")[0] for name in ("cylinder-2", "cylinder-4")], f


@pytest.fixture(scope="module")
def cylinder_tetmesh(cylinder_keys):
    from core import tetrahedralize

    keys, f = cylinder_keys
    return tetrahedralize(keys[0], f, edge_length=0.08)


@pytest.mark.parametrize("mode", ("surface", "volume"))
def test_surface_sequence_is_exact_at_keys_and_a_pair_equals_volume_morph(mode, cylinder_keys, cylinder_tetmesh,
                                                                          tmp_path):
    from core import VolumeMorph, VolumeSequence

    keys, f = cylinder_keys
    kw = {"tetmesh": cylinder_tetmesh} if mode == "volume" else {}
    seq = VolumeSequence(keys, f, [0.0, 1.0, 3.0], mode=mode, **kw)
    tol = 1e-9 * diag(keys[0])
    for t, key in zip((0.0, 1.0, 3.0), keys):
        assert np.abs(seq(t) - key).max() <= tol, t
    np.testing.assert_allclose(seq.frames([0.5, 2.0]), [seq(0.5), seq(2.0)], atol=1e-12)
    assert seq.tet_keys.shape[0] == 3 and seq.report.n_tets == len(seq.tets)
    # saved and loaded: the same path without tetrahedralising or deforming again
    path = tmp_path / "seq.npz"
    seq.save(path)
    back = VolumeSequence.load(path)
    assert back.mode == mode and np.array_equal(back.times, [0.0, 1.0, 3.0])
    np.testing.assert_allclose(back.frames([0.5, 2.0, 3.5]), seq.frames([0.5, 2.0, 3.5]), atol=1e-12)
    assert back.report.warnings == seq.report.warnings
    pair = VolumeMorph(keys[0], keys[2], f, mode=mode, **kw)
    pair.save(tmp_path / "pair.npz")
    with pytest.raises(ValueError, match="is not a saved VolumeSequence"):
        VolumeSequence.load(tmp_path / "pair.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pair.npz", "seq.npz"]  # no temporary left
    two = VolumeSequence([keys[0], keys[2]], f, mode=mode, interpolation="linear", **kw)
    for t in (0.3, 0.8):
        assert np.abs(two(t) - pair(t)).max() <= tol, t


def test_surface_sequence_errors_name_the_key(cylinder_keys):
    from core import VolumeSequence

    keys, f = cylinder_keys
    with pytest.raises(ValueError, match="at least 2 key meshes"):
        VolumeSequence(keys[:1], f)
    with pytest.raises(ValueError, match="key shape 2: source and target must have the same vertex count"):
        VolumeSequence([keys[0], keys[1], keys[2][:-1]], f, mode="surface")
    with pytest.raises(ValueError, match="mode must be one of"):
        VolumeSequence(keys, f, mode="tets")


@pytest.mark.slow
def test_horse_gallop_four_keys(shared_data):
    """Gallop frames 1, 3, 5, 7 as four keys (surface mode): every frame exact, and between the keys
    the edge lengths stay within 1% (mean) of the key lengths blended by the same spline -- where
    blending the vertices loses several percent."""
    from core import VolumeSequence, read_obj

    path = shared_data / "3d" / "sumner_horse_gallop_cragl"
    if not path.is_dir():
        pytest.skip("the horse gallop is not in the shared data")
    keys = []
    for name in ("0001", "0003", "0005", "0007"):
        v, f = read_obj(path / f"{name}.obj")
        keys.append(v)

    def lengths(v):
        return np.linalg.norm(v[f[:, [1, 2, 0]]] - v[f], axis=2)

    key_lengths = np.array([lengths(v) for v in keys])
    tol = 1e-9 * diag(keys[0])
    for kind in ("cubic", "linear"):
        seq = VolumeSequence(keys, f, mode="surface", interpolation=kind)
        for i, key in enumerate(keys):
            assert np.abs(seq(float(i)) - key).max() <= tol, (kind, i)
        for t in (0.25, 0.5, 1.5, 2.5):
            blended = seq.tet_sequence.spline(key_lengths, t)
            error = np.mean(np.abs(lengths(seq(t)) / blended - 1))
            i, u = int(t), t - int(t)
            vertex_blend = np.mean(np.abs(lengths((1 - u) * keys[i] + u * keys[i + 1]) / blended - 1))
            print(f"gallop {kind} t={t}: mean |edge / blended - 1| ARAP {error:.4f}, vertex blend {vertex_blend:.4f}")
            assert error < 0.01, (kind, t, error)
            if kind == "linear":
                assert error < 0.5 * vertex_blend
