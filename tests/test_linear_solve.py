"""The factor-once solver: both backends give the same solutions."""
import numpy as np
import pytest
from datapaths import ROOT

from core import ARAPInterpolator
from core.engine.linear_solve import SPDFactor, available_backends
from core.engine.primitives import bend, tetra_box, triangle_grid
from core.volume.surface_tets import surface_tet_mesh


def test_superlu_is_always_available():
    assert "superlu" in available_backends()


@pytest.mark.parametrize("backend", available_backends())
def test_backends_solve_spd_systems_with_many_columns(backend):
    rng = np.random.default_rng(1)
    a = rng.normal(size=(40, 40))
    h = a @ a.T + 40 * np.eye(40)
    import scipy.sparse as sp

    f = SPDFactor(sp.csc_matrix(h), backend=backend)
    b = rng.normal(size=(40, 3))
    assert np.allclose(h @ f.solve(b), b)
    assert np.allclose(h @ f.solve(b[:, 0]), b[:, 0])
    out = np.zeros((42, 3))
    assert f.solve(b, out[1:41]) is not None and np.allclose(h @ out[1:41], b)  # into the given rows
    assert not out[0].any() and not out[41].any()


def test_backends_agree_on_a_morph():
    p, t = tetra_box(12, 3, 3, (4.0, 1.0, 1.0))
    q = bend(p, 2.0)
    res = [ARAPInterpolator(p, q, t, solver=b)(0.4) for b in available_backends()]
    for r in res[1:]:
        assert np.allclose(r, res[0], atol=1e-10)


def test_backends_agree_on_a_condensed_surface_morph():
    """Surface-mode apexes condensed out: single frames (solved in place) and frames() agree."""
    p2, faces = triangle_grid(9, 4, 3.0, 1.0)
    p = np.column_stack([p2, np.zeros(len(p2))])
    ps, tets = surface_tet_mesh(p, faces, None, 1.0, 0.3)
    pt, _ = surface_tet_mesh(bend(p, 1.5), faces, None, 1.0, 0.3)
    ts = [0.0, 0.4, 1.0]
    res = []
    for b in available_backends():
        m = ARAPInterpolator(ps, pt, tets, solver=b)
        assert m._system.condensation is not None
        single = np.array([m(x) for x in ts])
        np.testing.assert_allclose(m.frames(ts), single, rtol=0, atol=1e-12)
        res.append(single)
    np.testing.assert_allclose(res[0][[0, -1]], [ps, pt], rtol=0, atol=1e-9)
    for r in res[1:]:
        np.testing.assert_allclose(r, res[0], rtol=0, atol=1e-9)


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(ValueError, match="not available"):
        SPDFactor(np.eye(3), backend="pardiso")


@pytest.mark.skipif("cholesky" not in available_backends(), reason="cholespy is not installed")
def test_no_binding_leak_warnings_when_factors_outlive_the_script():
    import subprocess
    import sys

    code = ("from core import ARAPInterpolator; from core.engine.primitives import triangle_grid; "
            "p, t = triangle_grid(5, 5); KEEP = ARAPInterpolator(p, p * 2, t)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    assert "leaked" not in res.stderr


def test_a_planar_factor_for_one_solve_takes_the_cheapest_factorisation(monkeypatch):
    """The symmetric variant factors a planar matrix per frame: without cached supernodal kernels
    "auto" takes SuperLU there, and the frame is the same as with the factor the one-directional
    morph keeps."""
    from core.engine import jit

    P, T = triangle_grid(14, 5, 4.0, 1.2)
    Q = bend(P, 2.0)
    monkeypatch.setattr(jit, "cached", lambda module, function: False)
    assert ARAPInterpolator(P, Q, T, symmetric=True)._blended.backend == "superlu"
    assert ARAPInterpolator(P, Q, T, symmetric=True, solver="cholesky")._blended.backend == "cholesky"
    m = ARAPInterpolator(P, Q, T, symmetric=True)
    ref = ARAPInterpolator(P, Q, T, symmetric=True, solver="superlu" if "cholesky" not in available_backends()
                           else "cholesky")
    for t in (0.4, 0.0, 0.7, 1.0, 1.3):       # after the first frame, SuperLU reuses its ordering
        assert np.allclose(m(t), ref(t), atol=1e-9), t


def test_superlu_reuses_an_elimination_order_for_the_same_pattern():
    P, T = triangle_grid(14, 5, 4.0, 1.2)
    A = sp_laplacian_like(P, T)
    first = SPDFactor(A, backend="superlu")
    B = (A * 1.7).tocsc()
    B.setdiag(B.diagonal() + np.linspace(0.1, 2.0, A.shape[0]))
    again = SPDFactor(B, backend="superlu", ordering=first.ordering)
    assert sorted(again.ordering) == list(range(A.shape[0]))
    b = np.cos(np.arange(2 * A.shape[0])).reshape(-1, 2)
    assert np.allclose(B @ again.solve(b), b, atol=1e-10)
    assert again._lu.L.nnz + again._lu.U.nnz == SPDFactor(B, backend="superlu")._lu.L.nnz + \
        SPDFactor(B, backend="superlu")._lu.U.nnz                       # the same fill as ordering afresh


def sp_laplacian_like(P, T):
    """An SPD matrix on the grid's vertices: graph Laplacian plus identity."""
    import scipy.sparse as sp

    e = np.vstack([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]])
    n = len(P)
    W = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    W = ((W + W.T) > 0).astype(float)
    return (sp.diags(np.asarray(W.sum(axis=1)).ravel() + 1.0) - W).tocsc()
