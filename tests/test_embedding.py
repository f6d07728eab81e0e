"""Barycentric embedding (core.volume.embedding) and volumetric ARAP deformation (core.volume.volume_deform).

Uses Delaunay tetrahedralisations of grids, so no fTetWild run is needed.
"""
import numpy as np
from scipy.spatial.transform import Rotation

from core.volume.embedding import embed_points
from core.volume.tetra import clean_tets, tet_volumes
from core.volume.volume_deform import arap_deform, gradient_operator, polar_rotations


def grid_tets(nx=5, ny=3, nz=3, size=(4.0, 1.0, 1.0)):
    """Structured grid, every cube split into 6 tets around its main diagonal (Kuhn)."""
    axes = [np.linspace(-s / 2, s / 2, k) for s, k in zip(size, (nx, ny, nz))]
    P = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    idx = np.arange(nx * ny * nz).reshape(nx, ny, nz)
    c = np.stack([idx[i:nx - 1 + i, j:ny - 1 + j, k:nz - 1 + k].ravel()
                  for i in (0, 1) for j in (0, 1) for k in (0, 1)], axis=1)  # corner 4i+2j+k
    paths = [(1, 3), (1, 5), (2, 3), (2, 6), (4, 5), (4, 6)]
    T = np.concatenate([c[:, [0, a, b, 7]] for a, b in paths])
    P, T, _ = clean_tets(P, T)
    return P, T


def test_embedding_reproduces_inside_points():
    P, T = grid_tets()
    rng = np.random.default_rng(1)
    q = rng.uniform([-1.9, -0.45, -0.45], [1.9, 0.45, 0.45], size=(500, 3))
    e = embed_points(q, P, T)
    assert e.inside.all() and not e.clamped.any()
    np.testing.assert_allclose(e.bary.sum(axis=1), 1.0, atol=1e-12)
    assert e.bary.min() >= -1e-9
    np.testing.assert_allclose(e.apply(P, T), q, atol=1e-12)
    np.testing.assert_allclose(e.matrix(T) @ P, q, atol=1e-12)


def test_embedding_extrapolates_near_points_and_clamps_far_ones():
    P, T = grid_tets()
    near = np.array([[0.3, 0.5 + 0.01, 0.1], [-1.0, 0.0, -0.5 - 0.02]])
    far = np.array([[0.0, 5.0, 0.0]])
    e = embed_points(np.vstack([near, far]), P, T)
    assert not e.inside.any()
    assert list(e.clamped) == [False, False, True]
    np.testing.assert_allclose(e.apply(P, T)[:2], near, atol=1e-12)  # extrapolated: exact
    proj = e.apply(P, T)[2]
    assert np.all(e.bary[2] >= 0) and abs(proj[1] - 0.5) < 0.05  # clamped onto the hull


def test_gradient_operator_and_polar():
    P, T = grid_tets()
    G, vol = gradient_operator(P, T)
    F = (G @ P).reshape(-1, 3, 3)
    np.testing.assert_allclose(F, np.broadcast_to(np.eye(3), F.shape), atol=1e-9)
    np.testing.assert_allclose(vol, tet_volumes(P, T))
    A = np.random.default_rng(2).standard_normal((50, 3, 3))
    R = polar_rotations(A)
    np.testing.assert_allclose(R @ np.transpose(R, (0, 2, 1)), np.broadcast_to(np.eye(3), R.shape),
                               atol=1e-12)
    assert np.all(np.linalg.det(R) > 0)


def _boundary_points(P):
    lo, hi = P.min(0), P.max(0)
    on = (np.isclose(P, lo, atol=1e-3) | np.isclose(P, hi, atol=1e-3)).any(axis=1)
    return P[on]


def test_arap_deform_rigid_target_is_rigid():
    P, T = grid_tets()
    S = _boundary_points(P)
    R = Rotation.from_rotvec([0.3, 1.2, -0.4]).as_matrix()
    Q = S @ R.T + np.array([1.0, -2.0, 0.5])
    e = embed_points(S, P, T)
    res = arap_deform(P, T, e.matrix(T), Q)
    expected = P @ R.T + np.array([1.0, -2.0, 0.5])
    assert np.abs(res.points - expected).max() < 1e-6
    assert res.inverted == 0
    assert res.fit_rms < 1e-6


def test_arap_deform_bend_keeps_volume_and_orientation():
    P, T = grid_tets(9, 3, 3)
    S = _boundary_points(P)
    # bend the bar by 90 degrees around the z axis: angle proportional to x
    def bend(X, total=np.pi / 2):
        L = 4.0
        r0 = L / total
        ang = (X[:, 0] / L) * total
        r = r0 - X[:, 1]
        return np.stack([r * np.sin(ang), r0 - r * np.cos(ang), X[:, 2]], axis=1)

    Q = bend(S)
    e = embed_points(S, P, T)
    res = arap_deform(P, T, e.matrix(T), Q, iterations=40)
    v0, v1 = tet_volumes(P, T), tet_volumes(res.points, T)
    assert res.inverted == 0
    assert abs(v1.sum() / v0.sum() - 1) < 0.03
    diag = np.linalg.norm(P.max(0) - P.min(0))
    assert res.fit_rms < 0.02 * diag
    # energy decreases monotonically over the local/global iterations
    E = np.asarray(res.energy)
    assert np.all(np.diff(E) <= 1e-9 * E[0])
    # interior vertices follow the analytic bend closely
    assert np.abs(res.points - bend(P)).max() < 0.05 * diag


def test_points_searched_in_chunks_embed_as_all_at_once(monkeypatch):
    import core.volume.embedding as embedding
    from core.engine.primitives import tetra_box
    P, T = tetra_box(6, 5, 4)
    lo, hi = P.min(0), P.max(0)
    q = np.random.default_rng(0).uniform(lo - 0.3 * (hi - lo), hi + 0.3 * (hi - lo), size=(3000, 3))
    whole = embedding.embed_points(q, P, T)
    monkeypatch.setattr(embedding, "CHUNK", 256)
    chunked = embedding.embed_points(q, P, T)
    assert 0.1 < whole.inside.mean() < 0.9 and whole.clamped.any()  # inside, near and far points alike
    for field in ("tet_index", "bary", "inside", "clamped"):
        np.testing.assert_array_equal(getattr(chunked, field), getattr(whole, field))
