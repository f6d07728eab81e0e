"""The symmetric variant's per-frame factor: the blend (1 - lam) H_P + lam H_Q on one pattern, the
supernodal refactorisation that reuses the first frame's analysis, and the same frames from every
backend."""
import numpy as np
import pytest
import scipy.sparse as sp

from core import ARAPInterpolator
from core.engine import jit
from core.engine.blended_factor import SUPERNODAL_KERNEL, BlendedFactor, blended_backend
from core.engine.primitives import bend, tetra_box, triangle_grid, twist
from core.engine.reference_system import ReferenceEnergy, ReferenceSystem

needs_numba = pytest.mark.skipif(not jit.available(), reason="numba is not installed")


def _two_directions():
    p, t = triangle_grid(24, 10, 3.0, 1.2)
    q = bend(p, 1.2)
    e_p, e_q = ReferenceEnergy.from_shape(p, t), ReferenceEnergy.from_shape(q, t)
    system = ReferenceSystem(e_p, factor=False)
    return e_p.h, e_q.h, system, p[system.free]


@pytest.mark.parametrize("backend", ["superlu", pytest.param("supernodal", marks=needs_numba)])
def test_frames_solve_the_blended_matrix(backend):
    h_p, h_q, system, coords = _two_directions()
    blended = BlendedFactor(h_p, h_q, system.free_block, coords, backend)
    b = np.random.default_rng(0).standard_normal((len(coords), 2))
    for lam in (0.0, 0.3, 0.7, 1.0):
        expected = system.free_block((1 - lam) * h_p + lam * h_q).toarray()
        got = blended.matrix(lam).toarray()
        np.testing.assert_array_equal(got, got.T)                           # symmetrised
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-15 * np.abs(expected).max())
        x = blended(lam).solve(b)
        np.testing.assert_allclose(expected @ x, b, atol=1e-9)


@needs_numba
def test_refactorisation_matches_a_new_factor_and_leaves_the_first():
    from core.engine.supernodal import SupernodalCholesky

    h_p, h_q, system, coords = _two_directions()
    blended = BlendedFactor(h_p, h_q, system.free_block, coords, "supernodal")
    assert (blended.matrix(0.0).data == 0).any()   # the grid's right angles: zeros at t = 0, kept
    first = blended(0.2)
    lx = first.lx.copy()
    again, ends = blended(0.8), [blended(0.0), blended(1.0)]
    for other in [again] + ends:   # the first frame's analysis, whatever entries vanish at the ends
        assert other is not first and other.perm is first.perm and other.lx is not first.lx
    np.testing.assert_array_equal(first.lx, lx)           # the first factor is unchanged
    fresh = SupernodalCholesky(blended.matrix(0.8), coords)
    b = np.random.default_rng(1).standard_normal((len(coords), 2))
    np.testing.assert_allclose(again.solve(b), fresh.solve(b), rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="pattern"):
        first.refactored(sp.identity(len(coords), format="csc"))


def test_unavailable_backend_is_a_clear_error(monkeypatch):
    from core.engine import blended_factor

    monkeypatch.setattr(blended_factor, "available_backends", lambda: ["superlu"])
    h_p, h_q, system, coords = _two_directions()
    with pytest.raises(ValueError, match="not available here"):
        BlendedFactor(h_p, h_q, system.free_block, coords, "supernodal")


def test_auto_backend(monkeypatch):
    assert blended_backend(1000, 2, "superlu") == blended_backend(1000, 3, "superlu") == "superlu"
    monkeypatch.setattr(jit, "cached", lambda module, function: (module, function) == SUPERNODAL_KERNEL)
    assert blended_backend(1000, 2) == ("supernodal" if jit.available() else "superlu")
    assert blended_backend(1000, 3) == ("supernodal" if jit.available() else "auto")
    monkeypatch.setattr(jit, "cached", lambda module, function: False)
    assert blended_backend(1000, 2) == "superlu"   # compiling would cost more than it saves
    assert blended_backend(1000, 3) == "auto"


@needs_numba
@pytest.mark.parametrize("dim", [2, 3])
def test_symmetric_frames_agree_across_backends(dim):
    if dim == 2:
        p, t = triangle_grid(20, 8, 3.0, 1.2)
        q = bend(p, 1.5)
    else:
        p, t = tetra_box(8, 3, 3, (3.0, 1.0, 1.0))
        q = twist(p, 1.5)
    ts = np.linspace(0, 1, 7)
    a = ARAPInterpolator(p, q, t, symmetric=True, solver="superlu").frames(ts)
    b = ARAPInterpolator(p, q, t, symmetric=True, solver="supernodal").frames(ts)
    np.testing.assert_allclose(a, b, atol=1e-10)
    np.testing.assert_allclose(b[0], p, atol=1e-10)
    np.testing.assert_allclose(b[-1], q, atol=1e-10)
