"""3D pipeline (paper §3.2): VolumeMorph in "volume" and "surface" mode.

Bundled data: the CraGL skinned cylinder (MIT, tests/data/3d/cragl_cylinder).  Optional data: the
Sumner & Popović horse poses and gallop from ../shared/data (skipped when absent).
Tet meshes are coarse (edge_length 0.08 of the diagonal) to keep the file fast; fTetWild output
varies between runs, so no exact counts are asserted.
"""
import numpy as np
import pytest
from datapaths import TEST_DATA
from scipy.spatial.transform import Rotation

from core import (
    ARAPInterpolator,
    MorphReport,
    TetMesh,
    VolumeMorph,
    flipped_simplices,
    read_obj,
    tetrahedralize,
    write_obj,
)
from core.volume.tetra import tet_volumes

CYL = TEST_DATA / "3d" / "cragl_cylinder"
EL = 0.08  # coarse tets for the tests
MODES = ("volume", "surface")


def diag(P):
    return float(np.linalg.norm(P.max(0) - P.min(0)))


@pytest.fixture(scope="module")
def cylinder():
    S, F = read_obj(CYL / "cylinder.obj")
    poses = {name: read_obj(CYL / "poses-2" / f"{name}.obj")[0] for name in ("cylinder-2", "cylinder-4")}
    return S, F, poses


@pytest.fixture(scope="module")
def cylinder_tets(cylinder):
    """fTetWild's tets of the rest cylinder (edge length EL), stored: its runs differ from one
    another (even on one thread), and a rare one inverts a tet of the bent pose at t = 0.75."""
    S, F, _ = cylinder
    tm = TetMesh.load(CYL / "tets_edge_0.08.npz")
    assert np.abs(tm.points.min(0) - S.min(0)).max() < 0.05 * diag(S)  # the tets fill this (open) tube
    assert np.abs(tm.points.max(0) - S.max(0)).max() < 0.05 * diag(S)
    return tm


@pytest.fixture(scope="module")
def cylinder_morphs(cylinder, cylinder_tets):
    S, F, poses = cylinder
    out = {}
    for mode in MODES:
        for name, T in poses.items():
            kw = {"tetmesh": cylinder_tets} if mode == "volume" else {}
            out[mode, name] = VolumeMorph(S, T, F, mode=mode, **kw)
    return out


# ---------------------------------------------------------------------------- OBJ reader
def test_obj_reader_keeps_order_and_handles_slashes(tmp_path):
    p = tmp_path / "m.obj"
    p.write_text("# c\nv 0 0 0\nv 1 0 0\nvt 0 0\nv 0 1 0\nv 1 1 0\nf 1/1 2/1 3/1\nf -3//1 -1//1 -2//1\n"
                 "f 1 2 4 3\n")
    V, F = read_obj(p)
    np.testing.assert_array_equal(V, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]])
    np.testing.assert_array_equal(F, [[0, 1, 2], [1, 3, 2], [0, 1, 3], [0, 3, 2]])
    write_obj(tmp_path / "w.obj", V, F)
    V2, F2 = read_obj(tmp_path / "w.obj")
    np.testing.assert_array_equal(V2, V)
    np.testing.assert_array_equal(F2, F)
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="missing vertex"):
        read_obj(tmp_path / "bad.obj")


def test_bundled_cylinder_data(cylinder):
    S, F, poses = cylinder
    assert S.shape == (420, 3) and F.shape == (800, 3)
    for T in poses.values():
        assert T.shape == S.shape
    assert (CYL / "LICENSE").read_text().startswith("The MIT License")
    assert "Hyperspectral-Inverse-Skinning" in (CYL / "SOURCE.txt").read_text()


# ---------------------------------------------------------------------------- validation
TET_V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
TET_F = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(target=TET_V[:3]), r"source has 4 vertices, target has 3"),
        (dict(source=np.zeros((0, 3)), target=np.zeros((0, 3))), r"source mesh is empty"),
        (dict(faces=np.zeros((0, 3), int)), r"no faces"),
        (dict(source=np.where(np.arange(12).reshape(4, 3) == 4, np.nan, TET_V)),
         r"source vertices contain NaN or inf.*vertex 1"),
        (dict(target=np.where(np.arange(12).reshape(4, 3) == 11, np.inf, TET_V)),
         r"target vertices contain NaN or inf.*vertex 3"),
        (dict(faces=np.vstack([TET_F, [[1, 2, 7]]])), r"face 4 = \[1, 2, 7\] indexes missing vertex 7"),
        (dict(faces=np.vstack([TET_F, [[-1, 2, 3]]])), r"face 4 .* indexes missing vertex -1"),
        (dict(faces=TET_F[:, :2]), r"triangles of shape \(m, 3\)"),
        (dict(faces=TET_F + 0.5), r"integer vertex indices"),
        (dict(source=TET_V[:, :2], target=TET_V[:, :2]), r"shape \(n, 3\)"),
        (dict(target_faces=TET_F[:3]), r"source has 4 faces, target has 3"),
        (dict(target_faces=TET_F[[0, 1, 3, 2]]),
         r"first differing face is 2: source \[0, 3, 2\] vs target \[1, 2, 3\]"),
        (dict(mode="bogus"), r"mode must be one of"),
        (dict(apex="bogus"), r"apex must be 'edge' or 'area'"),
        (dict(source=np.zeros((4, 3)), target=np.zeros((4, 3))), r"degenerate: all vertices coincide"),
    ],
)
def test_validation_errors(kwargs, match):
    args = dict(source=TET_V, target=TET_V, faces=TET_F)
    extra = {k: kwargs.pop(k) for k in ("target_faces", "mode", "apex") if k in kwargs}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        VolumeMorph(args["source"], args["target"], args["faces"], **extra)


def test_open_and_multi_component_surfaces_warn_but_proceed():
    # two separate open tetra shells (one face removed from the second)
    V = np.vstack([TET_V, TET_V + 3.0])
    F = np.vstack([TET_F, TET_F[:3] + 4])
    m = VolumeMorph(V, V @ Rotation.from_rotvec([0, 0, 0.5]).as_matrix().T, F, mode="surface")
    text = " ".join(m.report.warnings)
    assert "3 boundary edges" in text
    assert "2 connected components" in text
    assert m.report.topology["boundary_edges"] == 3
    assert np.abs(m(1.0) - m.target).max() < 1e-9


def test_edge_topology_counts():
    from core.volume.mesh_checks import edge_topology
    closed = edge_topology(TET_F, 4)
    assert closed == {"edges": 6, "boundary_edges": 0, "nonmanifold_edges": 0, "inconsistent_orientation_edges": 0,
                      "components": 1, "unreferenced_vertices": 0, "duplicate_faces": 0, "degenerate_index_faces": 0}
    # a second shell (vertices 4-7) open on one side, its third face again reversed (its three edges
    # then in three faces, two of them twice one way; the open side's three edges in one), a face
    # repeating vertex 4 (an edge 4-4 and one more use of 4-5 both ways); vertices 8, 9 unused
    F = np.vstack([TET_F, TET_F[:3] + 4, TET_F[2][::-1] + 4, [[4, 4, 5]]])
    assert edge_topology(F, 10) == {
        "edges": 13, "boundary_edges": 3, "nonmanifold_edges": 3, "inconsistent_orientation_edges": 4,
        "components": 2, "unreferenced_vertices": 2, "duplicate_faces": 1, "degenerate_index_faces": 1}


def test_nonmanifold_and_unreferenced_vertices_warn():
    V = np.vstack([TET_V, [[0.5, 0.5, -1.0]], [[9.0, 9.0, 9.0]]])  # vertex 5 unreferenced
    F = np.vstack([TET_F, [[0, 1, 4]]])  # edge (0, 1) now in three faces
    m = VolumeMorph(V, V + 1.0, F, mode="surface")
    text = " ".join(m.report.warnings)
    assert "non-manifold" in text and "1 vertices are not used by any face" in text
    np.testing.assert_allclose(m(0.5)[5], V[5] + 0.5)  # unreferenced vertex moves linearly
    np.testing.assert_allclose(m(0.5), V + 0.5, atol=1e-9)  # a translation stays a translation
    ts = [-0.5, 0.25, 1.0]  # frames() reads only the surface rows of the tet morph: same as single frames
    np.testing.assert_allclose(m.frames(ts), np.array([m(t) for t in ts]), rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------- cylinder
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("pose", ["cylinder-2", "cylinder-4"])
def test_cylinder_exact_endpoints(cylinder_morphs, cylinder, mode, pose):
    S, F, poses = cylinder
    m = cylinder_morphs[mode, pose]
    d = diag(S)
    assert np.abs(m(0.0) - S).max() <= 1e-9 * d
    assert np.abs(m(1.0) - poses[pose]).max() <= 1e-9 * d
    fr = m.frames([0.0, 0.5, 1.0])
    assert fr.shape == (3, S.shape[0], 3)
    np.testing.assert_allclose(fr[1], m(0.5), atol=1e-12 * d)
    assert np.abs(fr[2] - poses[pose]).max() <= 1e-9 * d


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("pose", ["cylinder-2", "cylinder-4"])
def test_cylinder_no_inversion_and_volume(cylinder_morphs, mode, pose):
    m = cylinder_morphs[mode, pose]
    assert isinstance(m.tet_morph, ARAPInterpolator)
    v0 = tet_volumes(m.tet_source, m.tets)
    assert np.all(v0 > 0)
    for t in (0.25, 0.5, 0.75):
        assert m.inverted_tets(t) == 0, (mode, pose, t)
    vol_arap = tet_volumes(m.tet_morph(0.5), m.tets).sum() / v0.sum()
    lin = 0.5 * (m.tet_source + m.tet_target)  # plain linear blending of the same tets
    vol_lin = tet_volumes(lin, m.tets).sum() / v0.sum()
    assert abs(vol_arap - 1.0) <= 0.03, vol_arap
    assert abs(vol_lin - 1.0) > abs(vol_arap - 1.0) + 0.05, (vol_lin, vol_arap)


def test_cylinder_volume_mode_report_and_tets(cylinder_morphs, cylinder_tets):
    m = cylinder_morphs["volume", "cylinder-2"]
    r = m.report
    assert isinstance(r, MorphReport)
    assert r.mode == "volume" and r.n_tets == m.tets.shape[0] and r.n_tet_vertices == m.tet_source.shape[0]
    assert any("boundary edges" in w for w in r.warnings)  # the tube is open
    assert r.inverted_target_tets >= 0 and r.target_fit_error < 0.02
    assert m.tet_target.shape == m.tet_source.shape and m.tets.shape[1] == 4
    assert isinstance(m.tetmesh, TetMesh)
    # surface vertices are reproduced by the embedding at t = 0 (extrapolated coordinates)
    assert r.max_embedding_residual < 1e-9


def test_cylinder_in_betweens_are_plausible(cylinder_morphs, cylinder):
    """Mid-frames stay close to the tube: the axis length and the radius are roughly kept."""
    S, F, poses = cylinder
    for mode in MODES:
        m = cylinder_morphs[mode, "cylinder-2"]
        V = m(0.5)
        E = V[F[:, [1, 2, 0]]] - V[F]
        E0 = S[F[:, [1, 2, 0]]] - S[F]
        ratio = np.linalg.norm(E, axis=2) / np.linalg.norm(E0, axis=2)
        assert np.median(ratio) == pytest.approx(1.0, abs=0.05)
        assert np.percentile(ratio, 5) > 0.5


# ---------------------------------------------------------------------------- rigid pair
@pytest.mark.parametrize("mode", MODES)
def test_rigid_pair_in_betweens_are_rigid(cylinder, cylinder_tets, mode):
    S, F, _ = cylinder
    R = Rotation.from_rotvec([0.4, -1.1, 0.7]).as_matrix()
    T = S @ R.T + np.array([3.0, -1.0, 2.0])
    kw = {"tetmesh": cylinder_tets} if mode == "volume" else {}
    m = VolumeMorph(S, T, F, mode=mode, **kw)
    d = diag(S)
    idx = np.random.default_rng(0).choice(S.shape[0], 120, replace=False)
    D0 = np.linalg.norm(S[idx, None] - S[None, idx], axis=2)
    for t in (0.25, 0.5, 0.75, 1.6, -0.3):
        V = m(t)
        Dt = np.linalg.norm(V[idx, None] - V[None, idx], axis=2)
        assert np.abs(Dt - D0).max() < 1e-6 * d, (mode, t)
    # the rotation angle grows linearly: half-way = half the rotation
    V = m(0.5)
    A = np.linalg.lstsq(np.c_[S - S.mean(0)], V - V.mean(0), rcond=None)[0].T
    half = Rotation.from_rotvec(0.5 * Rotation.from_matrix(R).as_rotvec()).as_matrix()
    np.testing.assert_allclose(A, half, atol=1e-6)


# ---------------------------------------------------------------------------- API
@pytest.mark.parametrize("mode", MODES)
def test_save_load_roundtrip(cylinder_morphs, tmp_path, mode):
    m = cylinder_morphs[mode, "cylinder-4"]
    path = tmp_path / f"morph_{mode}.npz"
    m.save(path)
    back = VolumeMorph.load(path)
    assert back.mode == mode
    for t in (0.0, 0.3, 1.0, 1.2):
        np.testing.assert_allclose(back(t), m(t), atol=1e-10 * diag(m.source))
    np.testing.assert_array_equal(back.tets, m.tets)
    np.testing.assert_array_equal(back.tet_target, m.tet_target)
    assert back.report.n_tets == m.report.n_tets
    assert back.report.warnings == m.report.warnings
    with np.load(path) as z:  # Surface mode rebuilds its tets on load: the file holds the surfaces only
        assert ("tets" in z.files) == (mode == "volume")
    with pytest.raises(ValueError, match="not a saved VolumeMorph"):
        np.savez(tmp_path / "other.npz", x=np.zeros(3))
        VolumeMorph.load(tmp_path / "other.npz")


def test_cached_tetmesh_from_file_and_progress(cylinder, cylinder_tets, tmp_path):
    S, F, poses = cylinder
    path = tmp_path / "tets.npz"
    cylinder_tets.save(path)
    calls = []
    m = VolumeMorph(S, poses["cylinder-4"], F, tetmesh=path, progress=lambda f, s: calls.append((f, s)))
    assert m.tets.shape[0] == cylinder_tets.n_tets
    fr = [f for f, _ in calls]
    assert fr[0] == 0.0 and fr[-1] == 1.0 and fr == sorted(fr)
    assert all(0.0 <= f <= 1.0 for f in fr)


def test_mismatched_cached_tetmesh_is_rejected(cylinder, cylinder_tets):
    S, F, poses = cylinder
    moved = TetMesh(cylinder_tets.points + np.array([10.0, 0.0, 0.0]), cylinder_tets.tets)
    with pytest.raises(ValueError, match="does not fit the source surface"):
        VolumeMorph(S, poses["cylinder-2"], F, tetmesh=moved)


def test_symmetric_variant(cylinder, cylinder_tets):
    S, F, poses = cylinder
    T = poses["cylinder-4"]
    m = VolumeMorph(S, T, F, mode="surface", symmetric=True)
    back = VolumeMorph(T, S, F, mode="surface", symmetric=True)
    d = diag(S)
    assert np.abs(m(0.0) - S).max() <= 1e-9 * d and np.abs(m(1.0) - T).max() <= 1e-9 * d
    np.testing.assert_allclose(m(0.3), back(0.7), atol=1e-6 * d)


def test_surface_mode_apex_variants(cylinder):
    S, F, poses = cylinder
    T = poses["cylinder-2"]
    d = diag(S)
    for kw in (dict(apex="area"), dict(apex="edge", edge_length=2.0)):
        m = VolumeMorph(S, T, F, mode="surface", **kw)
        assert m.tet_source.shape[0] == S.shape[0] + F.shape[0]
        assert np.abs(m(1.0) - T).max() <= 1e-9 * d
        assert all(m.inverted_tets(t) == 0 for t in (0.25, 0.5, 0.75))
    with pytest.raises(ValueError, match="apex scale"):
        VolumeMorph(S, T, F, mode="surface", edge_length=0.0)


def test_surface_mode_tiny_faces_get_no_tet():
    # a large triangle fan plus a sliver face of ~1e-12 area
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1e-12, 1e-12, 1.0]], float)
    F = np.vstack([TET_F, [[3, 1, 4]]])
    m = VolumeMorph(V, V * 1.1, F, mode="surface")
    assert m.tets.shape[0] == 4
    assert any("get no tetrahedron" in w for w in m.report.warnings)
    np.testing.assert_allclose(m(1.0), V * 1.1, atol=1e-12)
    ts = [0.0, 0.5, 1.5]  # the sliver's vertex moves linearly in frames() too
    np.testing.assert_allclose(m.frames(ts), np.array([m(t) for t in ts]), rtol=0, atol=1e-12)


def test_frames_and_bad_t(cylinder_morphs):
    m = cylinder_morphs["volume", "cylinder-2"]
    assert m.frames([]).shape == (0, m.n, 3)
    with pytest.raises(ValueError):
        m(float("nan"))
    with pytest.raises(ValueError):
        m.frames([0.0, np.inf])


# ---------------------------------------------------------------------------- horse (shared data)
HORSE_POSES = ("horse-01", "horse-03", "horse-09")
# surface mode: target triangles of horse-01 are compressed to a third of their area in places
# and one of the 16.8k apex tets folds at t = 0.5; allow a tiny fraction, none in volume mode.
SURFACE_INVERTED_FRACTION = 5e-4


def _shared(name):
    from datapaths import SHARED_DATA

    path = SHARED_DATA / "3d" / name
    if not path.is_dir():
        pytest.skip(f"../shared/data/3d/{name} is not present")
    return path


@pytest.fixture(scope="module")
def horse():
    path = _shared("sumner_horse_poses")
    S, F = read_obj(path / "horse_ref.obj")
    poses = {p: read_obj(path / f"{p}.obj")[0] for p in HORSE_POSES}
    tm = tetrahedralize(S, F, edge_length=EL, envelope=3e-3)
    return S, F, poses, tm


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("pose", HORSE_POSES)
def test_horse_poses(horse, mode, pose):
    S, F, poses, tm = horse
    T = poses[pose]
    m = VolumeMorph(S, T, F, mode=mode, tetmesh=tm if mode == "volume" else None)
    d = diag(S)
    assert np.abs(m(0.0) - S).max() <= 1e-9 * d
    assert np.abs(m(1.0) - T).max() <= 1e-9 * d
    assert any("19 boundary edges" in w for w in m.report.warnings)  # the slit in a hoof
    allowed = 0 if mode == "volume" else int(SURFACE_INVERTED_FRACTION * m.tets.shape[0])
    # fTetWild's tet mesh differs from run to run, and where the pose folds a few target tets come
    # out inverted (reported); such a tet must pass through zero volume before t = 1. What the morph
    # itself must not do is invert any other tet.
    target_inverted = set(m.tet_morph.flipped_input.tolist())
    assert len(target_inverted) <= 0.005 * m.tets.shape[0], (pose, len(target_inverted))
    v_src = tet_volumes(m.tet_source, m.tets)
    for t in (0.25, 0.5, 0.75):
        new = set(flipped_simplices(m.tet_morph(t), m.tets, v_src).tolist()) - target_inverted
        assert len(new) <= allowed, (mode, pose, t, len(new))
    v0 = tet_volumes(m.tet_source, m.tets).sum()
    vol_arap = tet_volumes(m.tet_morph(0.5), m.tets).sum() / v0
    vol_lin = tet_volumes(0.5 * (m.tet_source + m.tet_target), m.tets).sum() / v0
    print(f"{pose} {mode}: tets {m.tets.shape[0]}, inverted target {m.report.inverted_target_tets}, "
          f"volume(0.5)/volume(0) ARAP {vol_arap:.4f} linear {vol_lin:.4f}")
    assert abs(vol_arap - 1.0) <= 0.03
    assert abs(vol_lin - 1.0) > abs(vol_arap - 1.0) + 0.01


def _edge_length_error(V, ref, F):
    E = np.linalg.norm(V[F[:, [1, 2, 0]]] - V[F], axis=2)
    E0 = np.linalg.norm(ref[F[:, [1, 2, 0]]] - ref[F], axis=2)
    return float(np.mean(np.abs(E / E0 - 1.0)))


@pytest.mark.slow
@pytest.mark.parametrize("mode", MODES)
def test_horse_gallop_in_betweens(mode):
    """Frames 3 and 5 of the gallop are real in-betweens of 1 -> 7: report how far the morph at
    t = 1/3, 2/3 lies from them, against plain linear blending."""
    path = _shared("sumner_horse_gallop_cragl")
    A, F = read_obj(path / "0001.obj")
    B3, B5, C = (read_obj(path / f"{k}.obj")[0] for k in ("0003", "0005", "0007"))
    kw = {"tetmesh": tetrahedralize(A, F, edge_length=EL, envelope=3e-3)} if mode == "volume" else {}
    m = VolumeMorph(A, C, F, mode=mode, **kw)
    d = diag(A)
    for t, G in ((1 / 3, B3), (2 / 3, B5)):
        V, L = m(t), (1 - t) * A + t * C
        rms_arap = np.sqrt(np.mean(np.sum((V - G) ** 2, axis=1))) / d
        rms_lin = np.sqrt(np.mean(np.sum((L - G) ** 2, axis=1))) / d
        # metric distortion w.r.t. the real frame: ARAP keeps limb lengths, linear shortens them
        e_arap, e_lin, e_true = (_edge_length_error(X, A, F) for X in (V, L, G))
        print(f"gallop {mode} t={t:.3f}: RMS distance to real frame / diag: ARAP {rms_arap:.4f}, "
              f"linear {rms_lin:.4f}; mean |edge ratio - 1|: ARAP {e_arap:.4f}, linear {e_lin:.4f}, "
              f"real {e_true:.4f}")
        assert rms_arap < 0.1  # same ballpark as linear (the gallop is not uniform in time)
        assert e_arap < e_lin


# ---------------------------------------------------------------------------- self-intersections
def test_self_intersections_exact_cases():
    from core.volume.mesh_checks import self_intersections

    V = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0],  # triangle in z = 0
                  [0.5, 0.5, -1], [0.5, 0.5, 1], [1.5, 1.5, 0.5],  # pierces it
                  [5, 5, -1], [5, 5, 1], [6, 6, 0]], float)  # far away
    F = np.array([[0, 1, 2], [3, 4, 5], [6, 7, 8]])
    np.testing.assert_array_equal(self_intersections(V, F), [[0, 1]])
    assert self_intersections(V, F[[0, 2]]).shape == (0, 2)


def test_self_intersections_match_brute_force(cylinder):
    from core.volume.mesh_checks import _faces_cross, self_intersections

    S, F, poses = cylinder
    # fold the tube onto itself so that it intersects
    V = S.copy()
    V[:, 1] += 0.8 * np.sign(V[:, 0]) * np.abs(V[:, 0]) ** 2 / 4
    V[V[:, 0] > 1, 0] = 2 - V[V[:, 0] > 1, 0]
    got = {tuple(p) for p in self_intersections(V, F, compiled=True).tolist()}
    assert got == {tuple(p) for p in self_intersections(V, F, compiled=False).tolist()}
    a, b = np.triu_indices(F.shape[0], 1)
    share = (F[a][:, :, None] == F[b][:, None, :]).any(axis=(1, 2))
    a, b = a[~share], b[~share]
    P = V - 0.5 * (V.min(axis=0) + V.max(axis=0))
    T = P[F]
    edge = np.linalg.norm(T[:, [1, 2, 0]] - T, axis=2).max(axis=1)
    size = np.maximum(edge[a], edge[b])
    diag = np.linalg.norm(np.ptp(P, axis=0))
    hit = _faces_cross(T[a], T[b], size**2 * (1e-10 * size + 1e-14 * diag))
    expected = {(int(i), int(j)) for i, j in zip(a[hit], b[hit])}
    # 6 pairs cross with a margin; ~30 more only touch (at round-off level) along the fold
    assert len(expected) >= 5
    assert got == expected
    m = VolumeMorph(S, V, F, mode="surface")
    assert any(f"target surface self-intersects: {len(expected)} intersecting" in w for w in m.report.warnings)
    assert m.report.topology["source_self_intersections"] == 0


def _rotation(axis, degrees):
    c, s = np.cos(np.deg2rad(degrees)), np.sin(np.deg2rad(degrees))
    i, j = [(1, 2), (0, 2), (0, 1)][axis]
    r = np.eye(3)
    r[i, i] = r[j, j] = c
    r[i, j], r[j, i] = -s, s
    return r


def uv_sphere(segments=32, rings=16, radius=1.0):
    """Blender's default UV sphere: quads split in two, triangle fans at the poles."""
    phi = np.pi * np.arange(1, rings) / rings
    lam = 2 * np.pi * np.arange(segments) / segments
    ring = np.stack([np.outer(np.sin(phi), np.cos(lam)), np.outer(np.sin(phi), np.sin(lam)),
                     np.repeat(np.cos(phi)[:, None], segments, axis=1)], axis=2).reshape(-1, 3)
    V = radius * np.vstack([[0, 0, 1], ring, [0, 0, -1]])
    idx = 1 + np.arange((rings - 1) * segments).reshape(rings - 1, segments)
    nxt = np.roll(idx, -1, axis=1)
    F = [np.c_[np.zeros(segments, int), idx[0], nxt[0]],
         np.c_[np.full(segments, len(V) - 1), nxt[-1], idx[-1]]]
    a, b, c, d = idx[:-1].ravel(), idx[1:].ravel(), nxt[1:].ravel(), nxt[:-1].ravel()
    F += [np.c_[a, b, c], np.c_[a, c, d]]
    return V, np.vstack(F)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("degrees", [90, 45, 180])
def test_clean_meshes_report_no_self_intersections_in_any_orientation(cylinder, axis, degrees):
    from core.volume.mesh_checks import self_intersections

    S, F, _ = cylinder
    r = _rotation(axis, degrees)
    assert self_intersections(S @ r.T, F, compiled=True).shape == (0, 2)  # 90 degrees about z: 4 false pairs before
    assert self_intersections(S @ r.T + [1e3, -2e3, 5e2], F, compiled=False).shape == (0, 2)
    V, G = uv_sphere()
    assert self_intersections(V @ r.T, G, compiled=True).shape == (0, 2)
    assert self_intersections(V @ r.T, G, compiled=False).shape == (0, 2)


def test_duplicated_vertices_do_not_make_neighbours_intersect():
    from core.volume.mesh_checks import self_intersections

    V, F = uv_sphere(16, 8)
    # split every face off: each face gets its own copies of its vertices (like a UV-seam split)
    W = V[F.ravel()]
    G = np.arange(len(W)).reshape(-1, 3)
    assert self_intersections(W, G).shape == (0, 2)


def test_skinned_poses_really_self_intersect(shared_data):
    from core.volume.mesh_checks import self_intersections

    V, F = read_obj(shared_data / "3d" / "cragl_cylinder" / "poses-2" / "cylinder-3.obj")
    got = self_intersections(V, F, compiled=True)
    assert len(got) > 0  # the linear-blend-skinned bend folds into itself at the joint
    np.testing.assert_array_equal(got, self_intersections(V, F, compiled=False))


def test_self_intersection_work_is_linear_and_bounded():
    from core.volume.mesh_checks import MAX_FACES_PER_CELL, _grid_lookups, self_intersections

    V, F = uv_sphere(128, 64)
    T = V[F]
    g = _grid_lookups(T.min(axis=1), T.max(axis=1))
    assert g["count"].sum() <= 100 * len(F)  # pairs looked at: a bounded number per face
    # a hedgehog: 3000 long slivers through one point; crowded cells are skipped and said so
    rng = np.random.default_rng(0)
    d = rng.normal(size=(3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    off = 0.01 * rng.normal(size=(3000, 3))
    W = np.concatenate([d, -d, -d + off])
    G = np.arange(9000).reshape(3, 3000).T
    info = {}
    self_intersections(W, G, report=info)
    T = W[G]
    g = _grid_lookups(T.min(axis=1), T.max(axis=1))
    assert info["skipped_faces"] > 0
    assert g["count"].sum() <= 8 * MAX_FACES_PER_CELL * len(G)


@pytest.mark.parametrize("height", [None, 0.3])
def test_kept_tets_from_the_mesh_of_all_faces_equal_the_kept_mesh(cylinder, height):
    from core.volume.surface_tets import only_kept_tets, surface_tet_mesh
    S, F, _ = cylinder
    keep = np.random.default_rng(3).random(len(F)) > 0.2
    points, tets = only_kept_tets(*surface_tet_mesh(S, F, None, 1.0, height), keep, len(S))
    want_points, want_tets = surface_tet_mesh(S, F, keep, 1.0, height)
    np.testing.assert_array_equal(tets, want_tets)
    np.testing.assert_array_equal(points, want_points)
