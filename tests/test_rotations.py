"""Rotation parameters and branch consistency (eq. 5 and beyond the paper)."""
import numpy as np
from scipy.spatial.transform import Rotation

from core.engine.primitives import triangle_grid
from core.engine.rotations import consistent_branches, rotation_from_vector, rotation_vector
from core.engine.topology import simplex_adjacency

rng = np.random.default_rng(3)


def test_rotation_vector_roundtrip_including_near_pi_and_identity():
    v = rng.normal(size=(300, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    angles = np.r_[rng.uniform(0, np.pi, 294), 0.0, 1e-9, np.pi - 1e-9, np.pi, np.pi - 1e-4, 1e-5]
    rv = v * angles[:, None]
    r = Rotation.from_rotvec(rv).as_matrix()
    back = rotation_vector(r)
    assert np.allclose(rotation_from_vector(back), r, atol=1e-9)
    assert np.allclose(np.linalg.norm(back, axis=1), angles, atol=1e-6)


def test_branches_unwrap_a_smoothly_varying_angle_along_a_strip():
    pts, tris = triangle_grid(60, 2, width=10)
    adj = simplex_adjacency(tris)
    x = pts[tris].mean(axis=1)[:, 0]
    true = np.deg2rad(300) * x / 10  # 0 .. 300 degrees
    principal = np.angle(np.exp(1j * true))
    out = consistent_branches(principal, adj)
    assert np.allclose(out, true, atol=1e-12)


def test_root_is_the_smallest_rotation_so_rigid_turns_go_the_short_way():
    pts, tris = triangle_grid(5, 5)
    adj = simplex_adjacency(tris)
    principal = np.full(len(tris), np.deg2rad(-10.0))  # a 350 degree turn = -10 degrees
    assert np.allclose(consistent_branches(principal, adj), principal)


def test_branches_3d_unwrap_a_twist_beyond_pi():
    n = 80
    adj = simplex_adjacency(np.c_[np.arange(n), np.arange(n) + 1, np.arange(n) + 2])  # a chain
    angle = np.linspace(0, np.deg2rad(330), n)
    axis = np.array([0.0, 0.0, 1.0])
    r = Rotation.from_rotvec(angle[:, None] * axis).as_matrix()
    out = consistent_branches(rotation_vector(r), adj)
    assert np.allclose(out, angle[:, None] * axis, atol=1e-9)


def test_each_component_keeps_its_own_smallest_rotation():
    tris = np.array([[0, 1, 2], [1, 3, 2], [4, 5, 6], [5, 7, 6]])
    adj = simplex_adjacency(tris)
    vals = np.array([0.1, 3.0, -3.0, 2.9])  # second pair: -3.0 is nearer 0 than 2.9? no: 2.9 is
    out = consistent_branches(vals, adj)
    assert np.isclose(out[0], 0.1) and np.isclose(out[1], 3.0)
    assert np.isclose(out[3], 2.9) and np.isclose(out[2], -3.0 + 2 * np.pi)
