"""Static condensation of unknowns private to one simplex: same solution, smaller factor."""
import numpy as np
import pytest

from core import ARAPInterpolator
from core.engine import condensation, jit
from core.engine.primitives import bend, triangle_grid, twist
from core.engine.reference_system import ReferenceEnergy, ReferenceSystem
from core.volume.surface_tets import surface_tet_mesh


def _surface_pair():
    """A bent and twisted open sheet lifted into 3D, with one apex tet per triangle (Surface mode)."""
    p2, faces = triangle_grid(14, 5, 4.0, 1.2)
    p = np.column_stack([p2, 0.1 * np.sin(p2[:, 0])])
    q = bend(twist(p, np.deg2rad(80)), np.deg2rad(100))
    ps, tets = surface_tet_mesh(p, faces, None, 1.0, 0.2)
    pt, _ = surface_tet_mesh(q, faces, None, 1.0, 0.2)
    return ps, pt, tets, len(p)


def test_surface_mode_apexes_are_condensed_and_the_factor_covers_the_surface_only():
    ps, _, tets, nv = _surface_pair()
    system = ReferenceSystem(ReferenceEnergy.from_shape(ps, tets))
    c = system.condensation
    assert c is not None
    # every apex but the pinned one (the last vertex) is eliminated; the factor is the surface's
    assert c.inv_diag.shape == (len(tets) - 1,)
    assert system.factor.shape == (nv, nv)
    assert c.kept == slice(0, nv) and c.condensed == slice(nv, len(ps) - 1)


@pytest.mark.parametrize("kernel", ["numpy", "compiled"])
def test_condensed_morph_equals_the_full_system(monkeypatch, kernel):
    if kernel == "compiled" and not jit.available():
        pytest.skip("numba is not installed")
    ps, pt, tets, _ = _surface_pair()
    ts = [-0.4, 0.0, 0.3, 0.5, 1.0, 1.3]
    monkeypatch.setattr(jit, "worth_compiling", lambda size, threshold=None: kernel == "compiled")
    condensed = ARAPInterpolator(ps, pt, tets, kernel=kernel)
    assert condensed._system.condensation is not None
    assert condensed._system.condensation.compiled == (kernel == "compiled")
    monkeypatch.setattr(condensation, "MIN_SHARE", 2.0)  # never condense
    full = ARAPInterpolator(ps, pt, tets, kernel=kernel)
    assert full._system.condensation is None
    scale = np.ptp(ps, axis=0).max()
    np.testing.assert_allclose(condensed.frames(ts), full.frames(ts), rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(condensed(0.0), ps, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(condensed(1.0), pt, rtol=0, atol=1e-10 * scale)


def test_only_one_private_vertex_per_simplex_is_condensed():
    """Two private vertices of one simplex would couple inside the eliminated block: keep one."""
    grid, tris = triangle_grid(4, 3, 1.0, 1.0)
    n = len(grid)
    pts = np.vstack([grid, [[0.5, -0.5], [-0.5, 0.5], [1.6, 1.6], [1.2, 1.7]]])
    # vertices n, n + 1 each in one new triangle; n + 2 and n + 3 share one
    simplices = np.vstack([tris, [[0, n, 1], [0, 4, n + 1], [n - 1, n + 2, n + 3]]])
    energy = ReferenceEnergy.from_shape(pts, simplices)
    c = condensation.Condensation.find(energy.h.tocsc(), simplices, np.arange(len(pts)), len(pts))
    assert c is not None
    eliminated = np.arange(len(pts))[c.condensed]
    degree = np.bincount(simplices.ravel(), minlength=len(pts))
    assert set(eliminated) <= set(np.flatnonzero(degree == 1))
    assert {n, n + 1} <= set(eliminated)
    assert len({n + 2, n + 3} & set(eliminated)) == 1
    assert np.isin(simplices, eliminated).sum(axis=1).max() == 1


@pytest.mark.parametrize("cols", [1, 3, 6])
def test_compiled_reduce_and_recover_agree_with_the_sparse_products(monkeypatch, cols):
    if not jit.available():
        pytest.skip("numba is not installed")
    ps, _, tets, _ = _surface_pair()
    systems = {}
    for compiled in (False, True):
        monkeypatch.setattr(jit, "worth_compiling", lambda size, threshold=None, c=compiled: c)
        systems[compiled] = ReferenceSystem(ReferenceEnergy.from_shape(ps, tets))
        assert systems[compiled].condensation.compiled == compiled
    b = np.random.default_rng(cols).normal(size=(len(ps) - 1, cols))
    np.testing.assert_allclose(systems[True].condensation.reduce(b), systems[False].condensation.reduce(b),
                               rtol=0, atol=1e-12)
    x = {c: s.solve(b) for c, s in systems.items()}
    np.testing.assert_allclose(x[True], x[False], rtol=0, atol=1e-10 * np.abs(x[False]).max())
