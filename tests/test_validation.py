"""Bad input to ARAPInterpolator: a ValueError that names the problem and the first offenders."""
import numpy as np
import pytest

from core import ARAPInterpolator
from core.engine.primitives import tetra_box, triangle_grid

P2, T2 = triangle_grid(4, 3)
P3, T3 = tetra_box(3, 3, 3)


def err(*args, **kw):
    with pytest.raises(ValueError) as e:
        ARAPInterpolator(*args, **kw)
    return str(e.value)


def test_mismatched_shapes():
    assert "same shape" in err(P2, P2[:-1], T2)
    assert "same shape" in err(P2, np.c_[P2, P2[:, 0]], T2)


def test_points_must_be_2d_or_3d():
    assert "(n, 2) or (n, 3)" in err(np.zeros((5, 4)), np.zeros((5, 4)), [[0, 1, 2]])
    assert "(n, 2) or (n, 3)" in err(np.zeros(6), np.zeros(6), [[0, 1, 2]])


def test_wrong_arity():
    msg = err(P2, P2, T3[:, :4] % len(P2))
    assert "triangles of shape (m, 3)" in msg
    msg = err(P3, P3, T2)
    assert "tetrahedra of shape (m, 4)" in msg


def test_indices_out_of_range_name_the_simplex():
    t = T2.copy()
    t[4, 1] = 99
    msg = err(P2, P2, t)
    assert "out of range" in msg and "simplices 4" in msg and "99" in msg
    t[4, 1] = -1
    assert "simplices 4" in err(P2, P2, t)


def test_unused_vertices():
    p = np.vstack([P2, [[5.0, 5.0]]])
    msg = err(p, p, T2)
    assert "vertices 12 belong to no simplex" in msg


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_nan_and_inf_coordinates(bad):
    q = P2.copy()
    q[7, 0] = bad
    msg = err(P2, q, T2)
    assert "target" in msg and "vertices 7" in msg and "NaN or infinite" in msg
    msg = err(q, P2, T2)
    assert "source" in msg


def test_degenerate_source_simplices():
    p = P2.copy()
    t = np.vstack([T2, [[0, 1, 2]]])  # collinear points of the bottom row
    msg = err(p, p, t)
    assert "zero area" in msg and f"simplices {len(T2)}" in msg
    p3 = P3.copy()
    t3 = np.vstack([T3, [[0, 1, 2, 3]]])  # 4 coplanar grid points (bottom face)
    p3_bottom = np.flatnonzero(np.isclose(P3[:, 2], 0))[:4]
    t3[-1] = p3_bottom
    assert "zero volume" in err(p3, p3, t3)


def test_repeated_vertex_in_a_simplex():
    t = T2.copy()
    t[2] = [3, 3, 4]
    assert "simplices 2 repeat a vertex" in err(P2, P2, t)


def test_flipped_target_is_reported_not_reflected():
    q = P2.copy()
    q[:, 0] *= -1  # mirror: every triangle flips
    msg = err(P2, q, T2)
    assert "flipped" in msg and "target simplices 0, 1" in msg
    m = ARAPInterpolator(P2, q, T2, allow_flipped=True)
    assert len(m.flipped_input) == len(T2)
    assert np.all(np.isfinite(m(0.5)))
    assert np.allclose(m(1.0), q, atol=1e-9)


def test_bad_options():
    assert "rotation must be one of" in err(P2, P2, T2, rotation="quat")
    assert "weighting must be one of" in err(P2, P2, T2, weighting="cot")
    assert "anchor" in err(P2, P2, T2, anchor=100)
    assert "anchor" in err(P2, P2, T2, anchor="first")
    assert "integers" in err(P2, P2, T2 + 0.5)


def test_non_finite_t():
    m = ARAPInterpolator(P2, P2 * 2, T2)
    with pytest.raises(ValueError, match="finite"):
        m(np.nan)
    with pytest.raises(ValueError, match="finite"):
        m.frames([0.0, np.inf])
