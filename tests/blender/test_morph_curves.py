"""Morph Curves on the built extension: two Bézier outlines → a mesh with UV maps that morphs with
valid triangles at every baked frame."""
import numpy as np
import pytest
from bhelpers import (
    bezier_outline,
    blob,
    coords,
    evaluated_coords,
    polygon_area,
    signed_areas_xy,
    snapshot,
    star,
    triangles,
)

core = pytest.importorskip("core")


def _sampled_outline(bpy, ob):
    """The outline as Blender evaluates it (curve → mesh), world space, for area checks."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    try:
        co = coords(me)
        m = np.array(ob.matrix_world)
        return co @ m[:3, :3].T + m[:3, 3]
    finally:
        ev.to_mesh_clear()


def test_bezier_outlines_to_mesh_with_uvs(bpy):
    src = bezier_outline(bpy, "Blob", blob(), resolution=6)
    tgt = bezier_outline(bpy, "Star", star(), location=(3, 0.5, 0), handles='VECTOR', resolution=2)
    before = snapshot(bpy)
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        res = bpy.ops.arap_morph.morph_curves(output='SHAPE_KEYS', frame_start=1, frame_end=9, max_edge=0.25,
                                             inbetweens=9)
    assert res == {'FINISHED'}
    assert {k: v for k, v in snapshot(bpy).items() if k in ("Blob", "Star")} == \
        {k: v for k, v in before.items() if k in ("Blob", "Star")}
    new = bpy.data.objects["Blob_ARAP_Star"]
    assert new.type == 'MESH' and bpy.context.view_layer.objects.active == new
    me = new.data
    assert [uv.name for uv in me.uv_layers] == ["UVMap", "UVMap Target"]
    for layer in me.uv_layers:
        uv = np.empty(2 * len(me.loops), dtype=np.float32)
        layer.data.foreach_get("uv", uv)
        assert uv.min() >= -1e-6 and uv.max() <= 1 + 1e-6 and np.ptp(uv) > 0.99
    tris = triangles(me)
    assert len(me.shape_keys.key_blocks) == 1 + 9  # Basis and one in-between per frame, driven by t
    m = np.array(new.matrix_world)
    frames = {}
    for frame in range(1, 10):
        co = evaluated_coords(bpy, new, frame) @ m[:3, :3].T + m[:3, 3]
        areas = signed_areas_xy(co, tris)
        assert np.all(areas > 0), f"flipped or degenerate triangle at frame {frame}"
        assert np.allclose(co[:, 2], 0.0, atol=1e-6)
        frames[frame] = co
    # the triangles tile the source outline at frame 1 and the target outline at frame 9
    src_area = abs(polygon_area(_sampled_outline(bpy, src)))
    tgt_area = abs(polygon_area(_sampled_outline(bpy, tgt)))
    assert signed_areas_xy(frames[1], tris).sum() == pytest.approx(src_area, rel=1e-4)
    assert signed_areas_xy(frames[9], tris).sum() == pytest.approx(tgt_area, rel=1e-4)
    # the in-betweens are the core's ARAP morph of the two triangulations
    ref = core.ARAPInterpolator(frames[1][:, :2], frames[9][:, :2], tris)
    for frame in (3, 5, 7):
        np.testing.assert_allclose(frames[frame][:, :2], ref((frame - 1) / 8), atol=2e-5)


def test_poly_outlines_point_cache_and_anchors(bpy):
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    src = bezier_outline(bpy, "Square", sq, kind='POLY')
    tgt = bezier_outline(bpy, "Diamond", star(n=4, r_out=1.5, r_in=0.9), kind='POLY', location=(0, 0, 0))
    for p in src.data.splines[0].points:
        p.select = False
    for p in tgt.data.splines[0].points:
        p.select = False
    src.data.splines[0].points[0].select = True
    tgt.data.splines[0].points[4].select = True
    res = bpy.ops.arap_morph.morph_curves(source="Square", target="Diamond", output='POINT_CACHE',
                                          use_anchors=True, frame_start=1, frame_end=5, max_edge=0.3)
    assert res == {'FINISHED'}
    new = bpy.data.objects["Square_ARAP_Diamond"]
    assert new.modifiers[0].type == 'MESH_CACHE'
    tris = triangles(new.data)
    co1 = evaluated_coords(bpy, new, 1)
    co5 = evaluated_coords(bpy, new, 5)
    for frame in range(1, 6):
        assert np.all(signed_areas_xy(evaluated_coords(bpy, new, frame), tris) > 0)
    # the anchor: the source corner (0, 0) ends on the target's point 4
    corner = int(np.argmin(np.linalg.norm(co1[:, :2] - [0, 0], axis=1)))
    want = np.array(tgt.data.splines[0].points[4].co)[:2]
    np.testing.assert_allclose(co5[corner, :2], want, atol=1e-5)


@pytest.mark.parametrize("case, match", [
    ("open", "Curve 'A' is open"),
    ("nonplanar", "Curve 'A' is not planar"),
    ("selfintersecting", "source curve 'A'"),
    ("two_splines", r"Curve 'A' \(outline 1\) has fewer than 3 distinct points; move its control points apart"),
    ("tilted", "lie in planes 90.0° apart"),
    ("anchors", r"same number of control points on both curves \(source 'A': 1, target 'B': 0\)"),
])
def test_curve_errors(bpy, case, match):
    pts = blob()
    kw = {}
    if case == "open":
        a = bezier_outline(bpy, "A", pts, cyclic=False)
    elif case == "nonplanar":
        a = bezier_outline(bpy, "A", pts, z=[0, 0.3, 0, 0, 0, 0, 0, 0])
    elif case == "selfintersecting":
        a = bezier_outline(bpy, "A", [[0, 0], [1, 1], [1, 0], [0, 1]], kind='POLY')
    elif case == "two_splines":
        a = bezier_outline(bpy, "A", pts)
        sp = a.data.splines.new('POLY')
        sp.points.add(2)
        sp.use_cyclic_u = True
    else:
        a = bezier_outline(bpy, "A", pts)
    b = bezier_outline(bpy, "B", star(), location=(3, 0, 0))
    if case == "tilted":
        b.rotation_euler = (np.pi / 2, 0, 0)
    if case == "anchors":
        kw["use_anchors"] = True
        for ob in (a, b):
            for bp in ob.data.splines[0].bezier_points:
                bp.select_control_point = False
        a.data.splines[0].bezier_points[0].select_control_point = True
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match):
        bpy.ops.arap_morph.morph_curves(source="A", target="B", frame_start=1, frame_end=3, **kw)
    assert snapshot(bpy) == before


def test_flipped_triangles_are_reported(bpy, capfd):
    """Linear blending of an L into itself turned by 180° collapses it halfway: the operator says so
    (and records it) instead of silently baking inverted triangles; ARAP turns it rigidly."""
    ell = np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]], float) - 1.0
    bezier_outline(bpy, "L", ell, kind='POLY')
    bezier_outline(bpy, "Turned", -ell, kind='POLY', location=(5, 0, 0))
    for name in ("L", "Turned"):  # anchor: corner 0 <-> corner 0 (the turned copy)
        for i, p in enumerate(bpy.data.objects[name].data.splines[0].points):
            p.select = i == 0
    kw = dict(source="L", target="Turned", use_anchors=True, frame_start=1, frame_end=5, max_edge=0.3)
    assert bpy.ops.arap_morph.morph_curves(method='LINEAR', **kw) == {'FINISHED'}
    out = capfd.readouterr()
    assert "have flipped or degenerate triangles" in out.out + out.err
    assert bpy.data.objects["L_ARAP_Turned"]["arap_morph"]["flipped_shapes"] >= 1
    assert bpy.ops.arap_morph.morph_curves(method='ARAP', **kw) == {'FINISHED'}
    out = capfd.readouterr()
    assert "flipped" not in out.out + out.err
    assert bpy.context.view_layer.objects.active["arap_morph"]["flipped_shapes"] == 0


def test_curve_with_nan_or_no_area(bpy):
    a = bezier_outline(bpy, "A", blob())
    bezier_outline(bpy, "B", star(), location=(3, 0, 0))
    a.data.splines[0].bezier_points[0].co = (float("nan"), 0.0, 0.0)
    for src, match in (("A", "Curve 'A' has non-finite control point coordinates"),
                       ("Line", "Curve 'Line' encloses no area")):
        if src == "Line":
            bezier_outline(bpy, "Line", [[0, 0], [1, 0], [2, 0], [3, 0]], kind='POLY')
        before = snapshot(bpy)
        with pytest.raises(RuntimeError, match=match) as info:
            bpy.ops.arap_morph.morph_curves(source=src, target="B", frame_start=1, frame_end=3)
        assert "Traceback" not in str(info.value)
        assert snapshot(bpy) == before


def test_extrapolated_range_does_not_fold_with_the_default_stretch(bpy):
    """L -> T baked over t = -0.5 ... 1.5: the paper's linear stretch folds the extrapolated shapes,
    the default (log stretch outside [0, 1], nearer end, rotations refitted) bakes none folded."""
    bezier_outline(bpy, "L", np.array([[0, 0], [3, 0], [3, 1], [1, 1], [1, 4], [0, 4]], float), kind='POLY')
    bezier_outline(bpy, "T", np.array([[1, 0], [2, 0], [2, 3], [3.5, 3], [3.5, 4], [-0.5, 4], [-0.5, 3], [1, 3]],
                                      float), kind='POLY', location=(5, 0, 0))
    flipped = {}
    for stretch in ('LINEAR', 'AUTO'):
        assert bpy.ops.arap_morph.morph_curves(source="L", target="T", stretch=stretch, detail=4.0, t_min=-0.5,
                                               t_max=1.5, output='SHAPE_KEYS', frame_start=1, frame_end=9,
                                               inbetweens=9) == {'FINISHED'}
        new = bpy.context.view_layer.objects.active
        flipped[stretch] = new["arap_morph"]["flipped_shapes"]
        tris = triangles(new.data)
        sign = np.sign(signed_areas_xy(evaluated_coords(bpy, new, 3), tris))    # frame 3: t = 0
        folded = [int((signed_areas_xy(evaluated_coords(bpy, new, f), tris) * sign <= 0).sum()) for f in (1, 9)]
        assert (folded == [0, 0]) == (stretch == 'AUTO'), (stretch, folded)
        bpy.data.objects.remove(new)
    assert flipped['AUTO'] == 0 < flipped['LINEAR'], flipped
