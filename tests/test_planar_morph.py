"""core.plane_frame / core.PlanarMorph: a 2D morph placed back into the 3D plane of the outlines."""
import numpy as np

from core import ARAPInterpolator, LinearBlend, PlanarMorph, plane_frame


def _square(origin, u, v):
    xy = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    return origin + xy[:, :1] * u + xy[:, 1:] * v


def test_plane_frame_of_a_tilted_square_round_trips():
    u = np.array([1.0, 0.0, 0.0])
    v = np.array([0.0, np.cos(0.3), np.sin(0.3)])
    pts = _square(np.array([1.0, 2.0, 3.0]), u, v)
    plane = plane_frame(pts)
    assert plane.deviation < 1e-12 and plane.flatness > 0.5
    np.testing.assert_allclose(abs(plane.n @ np.cross(u, v)), 1.0)
    assert plane.v[2] > 0  # upright
    morph = PlanarMorph(LinearBlend(plane.to_plane(pts), plane.to_plane(pts)), plane, 0.0)
    np.testing.assert_allclose(morph.frames([0.0])[0], pts, atol=1e-12)


def test_collinear_points_have_no_extent():
    pts = np.column_stack([np.arange(5.0), np.zeros(5), np.zeros(5)])
    assert plane_frame(pts).flatness < 1e-9


def test_offset_moves_along_the_normal_and_flips_are_counted():
    pts = _square(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    plane = plane_frame(pts)
    xy = plane.to_plane(pts)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    if np.cross(xy[1] - xy[0], xy[2] - xy[0]) < 0:
        tris = tris[:, ::-1]
    # linear blend into the square turned by 180°: it collapses to a point at t = 0.5
    turned = -xy
    lin = PlanarMorph(LinearBlend(xy, turned), plane, 2.0, triangles=tris)
    f = lin.frames([0.0, 0.5, 1.0])
    np.testing.assert_allclose(plane.height(f[2]), 2.0)
    np.testing.assert_allclose(plane.height(f[1]), 1.0)
    assert set(lin.flipped) == {0.5}
    arap = PlanarMorph(ARAPInterpolator(xy, turned, tris), plane, 0.0, triangles=tris)
    arap.frames(np.linspace(0, 1, 9))
    assert arap.flipped == {}
