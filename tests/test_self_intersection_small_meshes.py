"""The self-intersection check on meshes too small to intersect: one face, or every point at one spot."""
import numpy as np

from core.volume.mesh_checks import mesh_warnings, self_intersections


def test_one_face_or_one_point_reports_no_pairs_and_no_skipped_faces():
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    quad = np.array([[0, 1, 2], [0, 2, 1]])
    for points, faces in ((tri, np.array([[0, 1, 2]])), (tri * 0.0, quad)):
        report = {}
        assert self_intersections(points, faces, report=report).shape == (0, 2)
        assert report == {"skipped_faces": 0}


def test_mesh_warnings_of_a_single_triangle():
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    warnings, topo = mesh_warnings(tri, 2 * tri, np.array([[0, 1, 2]]), True)
    assert topo["source_self_intersections"] == 0 and topo["boundary_edges"] == 3
    assert not any("self-intersects" in w for w in warnings)
