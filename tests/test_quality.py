"""Quality measures: signed sizes, flips, rigidity error, area/volume ratio."""
import numpy as np
from scipy.spatial.transform import Rotation

from core import count_flipped, flipped_simplices, rigidity_error, signed_volumes, volume_ratio
from core.engine.primitives import tetra_box, triangle_grid


def test_signed_volumes_sum_to_the_box():
    p, t = tetra_box(4, 3, 5, (2.0, 1.0, 3.0))
    v = signed_volumes(p, t)
    assert np.all(v > 0) and np.isclose(v.sum(), 6.0)
    p2, t2 = triangle_grid(5, 4, 2.0, 3.0)
    a = signed_volumes(p2, t2)
    assert np.all(a > 0) and np.isclose(a.sum(), 6.0)


def test_flips_are_counted_against_the_reference_orientation():
    p, t = triangle_grid(4, 4)
    q = p.copy()
    q[5] = [2.0, 2.0]  # an interior vertex pulled far out flips some of its triangles
    flipped = flipped_simplices(q, t)
    assert len(flipped) > 0 and count_flipped(q, t) == len(flipped)
    assert np.all(signed_volumes(q, t)[flipped] <= 0)
    mirror = p * [-1, 1]
    assert count_flipped(mirror, t) == len(t)
    assert count_flipped(mirror, t, reference_sign=-np.ones(len(t))) == 0


def test_rigidity_error_is_zero_for_rigid_motion_and_grows_with_stretch():
    p, t = tetra_box(3, 3, 3)
    r = Rotation.from_rotvec([0.3, -1.0, 2.0]).as_matrix()
    assert rigidity_error(p, p @ r.T + 4, t) < 1e-20
    e1 = rigidity_error(p, p * [1.1, 1, 1], t)
    e2 = rigidity_error(p, p * [1.5, 1, 1], t)
    assert np.isclose(e1, 0.01) and np.isclose(e2, 0.25)


def test_volume_ratio():
    p, t = tetra_box(3, 3, 3)
    assert np.allclose(volume_ratio(p, p * [2, 1, 1.5], t), 3.0)
