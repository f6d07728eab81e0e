"""Every bad input gives a specific ERROR report, CANCELLED, and leaves the scene unchanged."""
import numpy as np
import pytest
from bhelpers import mesh_object, select, snapshot, tube


def run_fails(bpy, op, match, **kw):
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match):
        op(**kw)
    assert snapshot(bpy) == before


def test_wrong_selection(bpy, pair):
    a, b = pair
    op = bpy.ops.arap_morph.morph_meshes
    select(bpy, [a], a)
    run_fails(bpy, op, "Select exactly two mesh objects")
    c = mesh_object(bpy, "C", *tube(rings=4, segments=8))
    select(bpy, [a, b, c], a)
    run_fails(bpy, op, r"Select exactly two mesh objects .*3 selected")
    select(bpy, [a, b], None)
    run_fails(bpy, op, "the target first, then the source")
    run_fails(bpy, op, "No object named 'Nope'", source="Nope", target="B")
    run_fails(bpy, op, "same object 'A'", source="A", target="A")
    cu = bpy.data.curves.new("Curve", 'CURVE')
    cob = bpy.data.objects.new("Curve", cu)
    bpy.context.scene.collection.objects.link(cob)
    run_fails(bpy, op, "target 'Curve' is a curve object, not a mesh", source="A", target="Curve")
    run_fails(bpy, bpy.ops.arap_morph.morph_curves, "source 'A' is a mesh object, not a curve",
              source="A", target="Curve")


def test_topology_mismatch_says_what_differs(bpy, pair):
    a, _ = pair
    v2, f2 = tube(rings=5, segments=8)
    mesh_object(bpy, "D", v2, f2)
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, r"source 'A' has 34 vertices, target 'D' has 42",
              source="A", target="D", mode='SURFACE')
    v, f = tube(rings=4, segments=8)
    f = list(f)
    f[3] = f[3][::-1]  # same counts, one face wound the other way
    mesh_object(bpy, "E", v, f)
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, r"face 3 uses vertices \(3, 4, 12, 11\) in 'A' but "
              r"\(11, 12, 4, 3\) in 'E'", source="A", target="E", mode='SURFACE')
    tri = [tuple(x) for x in f[:1]] + [(0, 1, 2)] + [tuple(x) for x in f[2:]]
    mesh_object(bpy, "F", v, tri)
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, "face 1 has 4 corners in 'A' but 3 in 'F'",
              source="A", target="F", mode='SURFACE')


def test_empty_meshes(bpy, pair):
    a, _ = pair
    e = bpy.data.objects.new("Empty", bpy.data.meshes.new("EmptyMesh"))
    bpy.context.scene.collection.objects.link(e)
    e2 = bpy.data.objects.new("Empty2", bpy.data.meshes.new("EmptyMesh2"))
    bpy.context.scene.collection.objects.link(e2)
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, "Mesh 'Empty' is empty", source="Empty", target="Empty2")
    mesh_object(bpy, "Points", np.zeros((34, 3)) + np.arange(34)[:, None], [])
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, "Mesh 'Points' has no faces", source="Points", target="A")


def test_negative_scale(bpy, pair):
    a, b = pair
    b.scale = (1, -1, 1)
    bpy.context.view_layer.update()
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, "target 'B' has an unapplied negative scale",
              source="A", target="B", mode='SURFACE')


def test_bad_frame_range(bpy, pair):
    run_fails(bpy, bpy.ops.arap_morph.morph_meshes, r"Frame End \(5\) must be after Frame Start \(5\)",
              source="A", target="B", frame_start=5, frame_end=5, mode='SURFACE')
