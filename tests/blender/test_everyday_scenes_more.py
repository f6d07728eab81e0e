"""A second round of everyday scenes through the installed extension: what the sidebar says before
the button is pressed, messages of the numerics with the objects named, and scenes not tried in
test_everyday_scenes.py. Results are checked numerically against what Blender shows."""
import re
import sys
import types

import numpy as np
import pytest
from bhelpers import blob, mesh_object, snapshot, tube

core = pytest.importorskip("core")


def refused(bpy, op, match, **kw):
    """The operator refuses with a message matching ``match`` and changes nothing."""
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match) as info:
        op(**kw)
    assert repr(snapshot(bpy)) == repr(before)
    assert "Traceback" not in str(info.value)
    return str(info.value)


def addon_module(blender, name):
    return sys.modules[f"{blender.module.__name__}.{name}"]


def folded(v):
    """A tube whose second ring is pushed through the axis: the surface self-intersects there."""
    w = v.copy()
    w[8:16, 0] *= -3
    return w


# ---------------------------------------------------------------------------------------------
# messages of the numerics name the objects, not "source" / "target"
# ---------------------------------------------------------------------------------------------

def test_warnings_of_the_numerics_name_the_target(bpy, capfd):
    v, f = tube(rings=4, segments=8)
    mesh_object(bpy, "Rest", v, f)
    mesh_object(bpy, "Pose", folded(v), f, location=(2, 0, 0))
    mesh_object(bpy, "Flat", v * [1.0, 1.0, 0.0], f, location=(4, 0, 0))
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Pose", mode='SURFACE', frame_start=1,
                                           frame_end=5) == {'FINISHED'}
    assert "Warning: target 'Pose' surface self-intersects: 16 intersecting face pairs" in capfd.readouterr().out
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Flat", mode='SURFACE', frame_start=1,
                                           frame_end=5) == {'FINISHED'}
    out = capfd.readouterr().out
    assert "Warning: target 'Flat' has 48 degenerate (zero-area) faces" in out
    inverted = [line for line in out.splitlines() if "inverted" in line]
    assert inverted == ["Warning: 48 tetrahedra are inverted in the target 'Flat' (its surface folds, "
                        "self-overlaps or is degenerate there)"]  # said once, with the object named


def test_a_target_the_numerics_refuse_is_named(bpy):
    v, f = tube(rings=4, segments=8)
    mesh_object(bpy, "Rest", v, f)
    mesh_object(bpy, "Flat", v * [1.0, 1.0, 0.0], f, location=(2, 0, 0))
    refused(bpy, bpy.ops.arap_morph.morph_meshes, "Cannot morph 'Rest' into 'Flat': target 'Flat' simplices 0, 1, 2",
            source="Rest", target="Flat", mode='SURFACE', method='ARAP_SYMMETRIC')


def test_shape_key_and_sequence_warnings_name_the_keys(bpy, capfd):
    v, f = tube(rings=4, segments=8)
    ob = mesh_object(bpy, "Body", v, f)
    ob.shape_key_add(name="Basis", from_mix=False)
    kb = ob.shape_key_add(name="Crumple", from_mix=False)
    kb.data.foreach_set("co", folded(v).astype(np.float32).ravel())
    assert bpy.ops.arap_morph.morph_shape_keys(object="Body", source_key="Basis", target_key="Crumple",
                                               mode='SURFACE', frame_start=1, frame_end=5) == {'FINISHED'}
    assert "target key 'Crumple' of 'Body' surface self-intersects" in capfd.readouterr().out
    for name, co in (("K1", v), ("K2", v * [1.0, 1.0, 1.2]), ("K3", folded(v))):
        mesh_object(bpy, name, co, f)
    assert bpy.ops.arap_morph.morph_sequence(mode='SURFACE', keys=[{"name": "K1", "frame": 1}, {"name": "K2",
                                             "frame": 5}, {"name": "K3", "frame": 9}]) == {'FINISHED'}
    out = capfd.readouterr().out
    assert "key 'K3' surface self-intersects" in out and "key shape" not in out


# ---------------------------------------------------------------------------------------------
# the sidebar says what the button would do: "Ready" only when the operator would start
# ---------------------------------------------------------------------------------------------

def text_object(bpy, name, body, *, location=(0, 0, 0), resolution=4):
    cu = bpy.data.curves.new(name, 'FONT')
    cu.body, cu.resolution_u = body, resolution
    ob = bpy.data.objects.new(name, cu)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def panel_line(bpy, blender, src, tgt, kind):
    panels = addon_module(blender, "arap_morph_addon.panels")
    s = bpy.context.scene.arap_morph
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        ok, _, _, msg = panels.selection_status(bpy.context, kind, s.space, evaluated=s.use_evaluated)
    return ok, msg


def operator_error(bpy, src, tgt, kind):
    """The operator's refusal for the pair with the sidebar's settings ('' when it runs)."""
    s = bpy.context.scene.arap_morph
    op = bpy.ops.arap_morph.morph_meshes if kind == 'MESH' else bpy.ops.arap_morph.morph_curves
    kw = dict(source=src.name, target=tgt.name, t_min=s.t_min, t_max=s.t_max, inbetweens=s.inbetweens)
    if not s.use_scene_range:
        kw.update(frame_start=s.frame_start, frame_end=s.frame_end)
    if kind == 'MESH':
        kw.update(mode='SURFACE', use_evaluated=s.use_evaluated)
    else:
        kw.update(mirror_target=s.mirror_target, pairing=s.pairing, use_anchors=s.use_anchors)
    before = snapshot(bpy)
    try:
        op(**kw)
    except RuntimeError as exc:
        assert repr(snapshot(bpy)) == repr(before)
        return str(exc).removeprefix("Error: ").strip()
    return ""


def mesh_case(bpy, case):
    v, f = tube(rings=4, segments=8)
    src = mesh_object(bpy, "Src", v, f)
    if case == "no area":
        tgt = mesh_object(bpy, "Tgt", v * 0.0 + [1, 2, 3], f)
    elif case == "vertex order":
        tgt = mesh_object(bpy, "Tgt", v, [tuple(reversed(face)) for face in f], location=(2, 0, 0))
    elif case == "nan":
        w = v.copy()
        w[5, 1] = np.nan
        tgt = mesh_object(bpy, "Tgt", w, f, location=(2, 0, 0))
    elif case == "shown flat":  # flat only as shown: through a shape key at 1
        tgt = mesh_object(bpy, "Tgt", v, f, location=(2, 0, 0))
        tgt.shape_key_add(name="Basis", from_mix=False)
        kb = tgt.shape_key_add(name="Flat", from_mix=False)
        kb.data.foreach_set("co", (v * [1.0, 0.0, 0.0]).astype(np.float32).ravel())
        kb.value = 1.0
    else:
        tgt = mesh_object(bpy, "Tgt", v * [1.0, 1.0, 1.3], f, location=(2, 0, 0))
    return src, tgt


@pytest.mark.parametrize("case, want", [
    ("no area", "Mesh 'Tgt' has no area"),
    ("vertex order", r"Topology differs: face 0 uses vertices \(0, 1, 9, 8\) in 'Src' but \(8, 9, 1, 0\) in 'Tgt'"),
    ("nan", "Mesh 'Tgt' has NaN or infinite coordinates at vertex 5"),
    ("shown flat", "Mesh 'Tgt' has no area"),
    ("fine", "Ready: 34 vertices, 40 faces each"),
])
def test_the_panel_reads_the_meshes_as_the_operator_does(bpy, blender, case, want):
    src, tgt = mesh_case(bpy, case)
    ok, msg = panel_line(bpy, blender, src, tgt, 'MESH')
    assert re.match(want, msg), msg
    assert ok == (case == "fine")
    assert operator_error(bpy, src, tgt, 'MESH') == ("" if ok else msg)


@pytest.mark.parametrize("a, b, want", [
    ("i", "O", r"source text 'Src' has 2 islands, target text 'Tgt' has 1 island"),
    ("O", "C", r"island 0: source text 'Src' has 1 hole, target text 'Tgt' has 0 holes"),
    ("O", "Q", r"Ready"),
])
def test_the_panel_counts_parts_and_holes_of_text(bpy, blender, a, b, want):
    src, tgt = text_object(bpy, "Src", a), text_object(bpy, "Tgt", b, location=(2, 0, 0))
    ok, msg = panel_line(bpy, blender, src, tgt, 'CURVE')
    assert re.match(want, msg) and ok == (want == "Ready"), msg
    err = operator_error(bpy, src, tgt, 'CURVE')
    assert err == ("" if ok else msg)


def test_the_panel_names_a_curve_that_crosses_itself_or_leaves_its_plane(bpy, blender):
    from bhelpers import bezier_outline, blob, star
    a = bezier_outline(bpy, "A", [[0, 0], [3, 1], [3, 0], [0, 2]], kind='POLY')  # a bow tie, lobes unequal
    b = bezier_outline(bpy, "B", star(), location=(3, 0, 0))
    ok, msg = panel_line(bpy, blender, a, b, 'CURVE')
    assert not ok and msg.startswith("source curve 'A': self-intersecting outline"), msg
    assert operator_error(bpy, a, b, 'CURVE') == msg
    c = bezier_outline(bpy, "C", blob())
    assert panel_line(bpy, blender, c, b, 'CURVE')[0]
    b.rotation_euler = (np.pi / 2, 0, 0)  # a transform moves a curve's plane: read again
    bpy.context.view_layer.update()
    ok, msg = panel_line(bpy, blender, c, b, 'CURVE')
    assert not ok and "lie in planes 90.0° apart" in msg
    assert operator_error(bpy, c, b, 'CURVE') == msg


@pytest.mark.parametrize("setting, value, want", [
    ("t_max", -1.0, r"T Max \(-1\) must be above T Min \(0\)"),
    ("t_min", 11.0, r"T Min \(11\) must be a number from -10 to 10"),
    ("inbetweens", 1, "In-betweens: need 0 \\(automatic\\) or at least 2"),
    ("use_scene_range", False, r"Frame End \(1\) must be after Frame Start \(5\)"),
    ("scene_end", 1, r"Frame End \(1\) must be after Frame Start \(1\)"),
])
def test_the_panel_checks_the_settings_the_operator_refuses(bpy, blender, setting, value, want):
    src, tgt = mesh_case(bpy, "fine")
    s = bpy.context.scene.arap_morph
    if setting == "use_scene_range":
        s.use_scene_range, s.frame_start, s.frame_end = False, 5, 1
    elif setting == "scene_end":
        bpy.context.scene.frame_end = 1
    else:
        setattr(s, setting, value)
    ok, msg = panel_line(bpy, blender, src, tgt, 'MESH')
    assert not ok and re.match(want, msg), msg
    assert operator_error(bpy, src, tgt, 'MESH') == msg


def test_the_panel_reads_the_shapes_again_only_when_they_change(bpy, blender, monkeypatch):
    pair_status = addon_module(blender, "operators.pair_status")
    reads = []
    original = pair_status.read_mesh_object
    monkeypatch.setattr(pair_status, "read_mesh_object", lambda obj, *a, **kw: reads.append(obj.name) or
                        original(obj, *a, **kw))
    src, tgt = mesh_case(bpy, "fine")
    bpy.context.view_layer.update()
    assert panel_line(bpy, blender, src, tgt, 'MESH')[0]
    assert reads == ["Src", "Tgt"]
    for _ in range(3):  # redraws: no reading
        assert panel_line(bpy, blender, src, tgt, 'MESH')[0]
    tgt.location = (3, 1, 0)  # moving a mesh changes none of its checks: no reading
    bpy.context.view_layer.update()
    assert panel_line(bpy, blender, src, tgt, 'MESH')[0]
    assert len(reads) == 2
    co = np.zeros(3 * len(tgt.data.vertices), dtype=np.float32)
    tgt.data.vertices.foreach_set("co", co)  # squashed to a point
    tgt.data.update()
    bpy.context.view_layer.update()
    ok, msg = panel_line(bpy, blender, src, tgt, 'MESH')
    assert not ok and msg.startswith("Mesh 'Tgt' has no area") and len(reads) == 4
    bpy.context.scene.frame_set(2)  # a frame change may move what is shown
    panel_line(bpy, blender, src, tgt, 'MESH')
    assert len(reads) == 6
    bpy.context.scene.arap_morph.use_evaluated = False  # the base meshes: read once, whatever the frame
    panel_line(bpy, blender, src, tgt, 'MESH')
    bpy.context.scene.frame_set(3)
    panel_line(bpy, blender, src, tgt, 'MESH')
    assert len(reads) == 8


def test_the_sequence_panel_reads_the_keys_as_the_operator_does(bpy, blender):
    sequence_keys = addon_module(blender, "operators.sequence_keys")
    v, f = tube(rings=4, segments=8)
    for name, co in (("K1", v), ("K2", v * [1.0, 1.0, 1.2]), ("K3", v * [1.0, 0.0, 0.0])):
        mesh_object(bpy, name, co, f)
    mesh_object(bpy, "K4", v, [tuple(reversed(face)) for face in f])
    seq = bpy.context.scene.arap_morph_sequence
    for keys, want in ((("K1", "K2"), "Ready: 2 keys, 34 vertices each"), (("K1", "K3"), "Mesh 'K3' has no area"),
                       (("K1", "K4"), "Topology differs: face 0 of key 'K4' uses other vertices")):
        seq.keys.clear()
        for i, name in enumerate(keys):
            item = seq.keys.add()
            item.name, item.frame = name, 1 + 4 * i
        ok, msg = sequence_keys.sequence_status(bpy.context, seq, 'WORLD', True)
        assert msg.startswith(want) and ok == want.startswith("Ready"), msg
        if not ok:
            with pytest.raises(RuntimeError, match=re.escape(msg)):
                bpy.ops.arap_morph.morph_sequence(mode='SURFACE', keys=[{"name": k, "frame": 1 + 4 * i}
                                                                        for i, k in enumerate(keys)])
    ob = bpy.data.objects["K1"]
    ob.shape_key_add(name="Basis", from_mix=False)
    kb = ob.shape_key_add(name="Line", from_mix=False)
    kb.data.foreach_set("co", (v * [1.0, 0.0, 0.0]).astype(np.float32).ravel())
    seq.key_source, seq.object = 'SHAPE_KEYS', "K1"
    seq.keys.clear()
    for i, name in enumerate(("Basis", "Line")):
        item = seq.keys.add()
        item.name, item.frame = name, 1 + 4 * i
    ok, msg = sequence_keys.sequence_status(bpy.context, seq, 'WORLD', False)
    assert not ok and msg.startswith("Shape key 'Line' of 'K1' has no area"), msg


# ---------------------------------------------------------------------------------------------
# Morph Curves: NURBS as Blender draws them, parents, bevel and extrude
# ---------------------------------------------------------------------------------------------

def nurbs_circle(bpy, name, *, endpoint, bezier, order=3, location=(0, 0, 0)):
    """Blender's NURBS circle (8 weighted points; Add ▸ Curve ▸ Nurbs Circle has Endpoint and Bézier
    on), filled."""
    bpy.ops.curve.primitive_nurbs_circle_add(radius=1.0, location=location)
    ob = bpy.context.object
    ob.name = name
    ob.data.dimensions, ob.data.fill_mode = '2D', 'BOTH'
    sp = ob.data.splines[0]
    sp.use_endpoint_u, sp.use_bezier_u, sp.order_u = endpoint, bezier, order
    return ob


@pytest.mark.parametrize("endpoint, bezier, order", [(True, True, 3), (True, False, 4), (False, True, 3)])
def test_nurbs_splines_with_endpoint_or_bezier_knots_morph_as_shown(bpy, endpoint, bezier, order):
    from test_curve_shapes import check_morph
    src = nurbs_circle(bpy, "Ring", endpoint=endpoint, bezier=bezier, order=order)
    tgt = bezier_outline_filled(bpy, "Blob", blob(7, 1.3, 0.8), location=(3, 0, 0), kind='BEZIER', resolution=12)
    check_morph(bpy, src, tgt)  # ends on the shown shapes (area, outline), no flips, the core's path
    check_morph(bpy, tgt, src)


def bezier_outline_filled(bpy, name, points, kind='POLY', **kw):
    from bhelpers import bezier_outline
    ob = bezier_outline(bpy, name, points, kind=kind, **kw)
    ob.data.dimensions, ob.data.fill_mode = '2D', 'BOTH'
    return ob


def test_nurbs_bezier_knots_that_blender_cannot_draw_are_named(bpy):
    src = nurbs_circle(bpy, "Ring", endpoint=False, bezier=True, order=4)  # 8 points: not a multiple of 3
    bezier_outline_filled(bpy, "Quad", [[3, -1], [5, -0.8], [4.8, 1.2], [3.2, 0.9]])
    refused(bpy, bpy.ops.arap_morph.morph_curves, r"Curve 'Ring': a NURBS spline with Bézier knots and order 4 "
            r"needs a multiple of 3 points \(it has 8\), so Blender draws nothing", source=src.name, target="Quad",
            frame_start=1, frame_end=5)


def test_curves_under_a_sheared_parent_end_on_the_shown_shapes_and_keep_the_parent(bpy):
    """Text parented to a rotated, non-uniformly scaled empty (its world matrix shears): the
    result is placed like the source (same parent), so its ends are the shapes as shown."""
    from test_curve_shapes import check_morph, text_object, world_frames
    rig = bpy.data.objects.new("Rig", None)
    bpy.context.scene.collection.objects.link(rig)
    rig.location, rig.rotation_euler, rig.scale = (1, 2, 3), (0.4, 0.9, -0.3), (1.5, 0.7, 1.2)
    src = text_object(bpy, "Src", "i", rotation=(0, 0, 0.3))
    tgt = text_object(bpy, "Tgt", "j", location=(2.5, 0.5, 0))
    for ob in (src, tgt):
        ob.parent = rig
    new, frames, _ = check_morph(bpy, src, tgt)
    assert new.parent == rig
    np.testing.assert_allclose(np.array(new.matrix_world), np.array(src.matrix_world), atol=1e-6)
    rig.location = (-2, 0, 1)  # the result follows its parent like the source does
    bpy.context.view_layer.update()
    moved = world_frames(bpy, new, [1])[1]
    np.testing.assert_allclose(moved - frames[1], np.broadcast_to([-3, -2, -2], moved.shape), atol=1e-5)


@pytest.mark.parametrize("output", ['SHAPE_KEYS', 'POINT_CACHE'])
def test_extruded_curves_give_a_solid_morph_of_the_flat_shapes(bpy, capfd, output):
    """A curve shown with Extrude (and Bevel): the morph is of the flat filled shapes, and the result
    is as thick as the source's extrusion (a Solidify modifier, centred on the plane), said so."""
    from bhelpers import bezier_outline, evaluated_coords, star
    src = bezier_outline(bpy, "A", blob(8))
    tgt = bezier_outline(bpy, "B", star(), location=(3, 0, 0))
    for ob in (src, tgt):
        ob.data.dimensions, ob.data.fill_mode = '2D', 'BOTH'
    src.data.extrude, src.data.bevel_depth = 0.3, 0.05
    assert bpy.ops.arap_morph.morph_curves(source="A", target="B", output=output, frame_start=1, frame_end=5,
                                           inbetweens=5 if output == 'SHAPE_KEYS' else 0) == {'FINISHED'}
    out = capfd.readouterr().out
    assert ("The source 'A' is shown with Extrude and Bevel: the morph is of the flat filled shapes; the result "
            "gets a Solidify modifier 0.6 thick (the source's Extrude), not the target's 0; the bevel is not "
            "morphed") in out
    new = bpy.data.objects["A_ARAP_B"]
    assert [m.type for m in new.modifiers][-1] == 'SOLIDIFY'
    for frame in (1, 3, 5):
        z = evaluated_coords(bpy, new, frame)[:, 2]
        np.testing.assert_allclose([z.min(), z.max()], [-0.3, 0.3], atol=1e-5)  # as thick as the extrusion
    new.modifiers["Solidify"].show_viewport = False
    flat = evaluated_coords(bpy, new, 5)
    assert np.ptp(flat[:, 2]) < 1e-6 and abs(flat[:, 0].mean() - 3) < 0.2  # the flat target shape at the end


# ---------------------------------------------------------------------------------------------
# huge values
# ---------------------------------------------------------------------------------------------

def test_a_point_cache_that_would_not_fit_on_the_disk_is_refused_before_writing(bpy, blender, pair, monkeypatch,
                                                                                tmp_path):
    import collections
    bake = addon_module(blender, "operators.bake")
    usage = collections.namedtuple("usage", "total used free")
    monkeypatch.setattr(bake, "shutil", types.SimpleNamespace(disk_usage=lambda path: usage(10**9, 10**9 - 10**6,
                                                                                             10**6)))
    cache = tmp_path / "shot" / "big.pc2"
    msg = refused(bpy, bpy.ops.arap_morph.morph_meshes, "would take", source="A", target="B", mode='SURFACE',
                  output='POINT_CACHE', cache_path=str(cache), frame_start=1, frame_end=5000)
    assert (f"The point cache '{cache}' would take 2.0 MB (5,000 frames of 34 vertices) but only 1.0 MB are free "
            "there; shorten the frame range, free some space, or use Shape Keys") in msg
    assert not cache.exists() and not any(tmp_path.rglob("*.pc2"))
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                                           cache_path=str(cache), frame_start=1, frame_end=2000) == {'FINISHED'}
    assert cache.stat().st_size == 32 + 12 * 2000 * 34  # what fits is written


def test_a_huge_in_between_count_is_refused_by_every_operator(bpy, pair):
    v, f = tube(rings=4, segments=8)
    ob = mesh_object(bpy, "Keyed", v, f, location=(5, 0, 0))
    ob.shape_key_add(name="Basis", from_mix=False)
    ob.shape_key_add(name="Pose", from_mix=False).data.foreach_set("co", (v * 1.2).astype(np.float32).ravel())
    want = r"In-betweens \(100000\): at most 1000 shape keys .*; for one exact shape per frame use Output: Point Cache"
    for op, kw in ((bpy.ops.arap_morph.morph_meshes, dict(source="A", target="B")),
                   (bpy.ops.arap_morph.morph_shape_keys, dict(object="Keyed", source_key="Basis", target_key="Pose")),
                   (bpy.ops.arap_morph.morph_sequence,
                    dict(keys=[{"name": "A", "frame": 1}, {"name": "B", "frame": 9}]))):
        refused(bpy, op, want, mode='SURFACE', inbetweens=100000, **kw)
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', inbetweens=1000,
                                           frame_start=1, frame_end=9) == {'FINISHED'}
    assert len(bpy.data.objects["A_ARAP_B"].data.shape_keys.key_blocks) == 1 + 1000  # the basis and the 1000


@pytest.mark.parametrize("kw, want", [
    (dict(detail=1e6), r"Detail \(1e\+06\) must be from 1 to 400 \(the triangle count grows with it"),
    (dict(max_edge=1e-9), r"Max Edge \(1e-09\) must be 0 \(from Detail\) or from 0.002 to 1"),
    (dict(max_edge=5.0), r"Max Edge \(5\) must be 0 \(from Detail\) or from 0.002 to 1"),
])
def test_huge_curve_detail_is_refused_not_a_crash(bpy, blender, kw, want):
    """Detail 1e6 (or a tiny Max Edge) asked for billions of triangles and the session died."""
    from bhelpers import bezier_outline, star
    a, b = bezier_outline(bpy, "C1", blob(8)), bezier_outline(bpy, "C2", star(), location=(3, 0, 0))
    refused(bpy, bpy.ops.arap_morph.morph_curves, want, source="C1", target="C2", frame_start=1, frame_end=5, **kw)
    s = bpy.context.scene.arap_morph
    for name, value in kw.items():
        setattr(s, name, value)
    ok, msg = panel_line(bpy, blender, a, b, 'CURVE')
    assert not ok and re.match(want, msg)


def test_remove_shape_key_morph_of_a_missing_object_says_so(bpy, pair):
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=r"No object named 'Zzz'$"):
        bpy.ops.arap_morph.remove_shape_key_morph(object="Zzz", morph="x")
    with pytest.raises(RuntimeError, match=r"'A' has no ARAP shape-key morph"):
        bpy.ops.arap_morph.remove_shape_key_morph(object="A")
    assert snapshot(bpy) == before


def test_the_panel_status_follows_a_file_loaded_in_the_same_session(bpy, blender, tmp_path):
    """Two .blend files with the same object names, one pair fine and one with a flat target: the
    cached status of the first file is not shown for the second (nor after File ▸ New)."""
    src, tgt = mesh_case(bpy, "fine")
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "fine.blend"))
    tgt.data.vertices.foreach_set("co", np.zeros(3 * len(tgt.data.vertices), dtype=np.float32))
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "flat.blend"))
    for name, want in (("fine", "Ready"), ("flat", "Mesh 'Tgt' has no area"), ("fine", "Ready")):
        bpy.ops.wm.open_mainfile(filepath=str(tmp_path / f"{name}.blend"))
        ok, msg = panel_line(bpy, blender, bpy.data.objects["Src"], bpy.data.objects["Tgt"], 'MESH')
        assert msg.startswith(want), (name, msg)
    bpy.ops.wm.read_homefile(use_empty=True)
    src, tgt = mesh_case(bpy, "no area")
    assert panel_line(bpy, blender, src, tgt, 'MESH')[1].startswith("Mesh 'Tgt' has no area")


# ---------------------------------------------------------------------------------------------
# Morph Sequence on the horse gallop: uneven frames, retiming, a re-run after editing one key
# ---------------------------------------------------------------------------------------------

def test_gallop_sequence_retimed_and_rerun_after_editing_one_key(bpy, blender, shared_data):
    from bhelpers import coords, evaluated_coords
    folder = shared_data / "3d" / "sumner_horse_gallop_cragl"
    keys = []
    for name in ("0001", "0003", "0005", "0007"):
        v, f = core.read_obj(folder / f"{name}.obj")
        keys.append(v)
        mesh_object(bpy, f"Gallop{name}", v, f)
    d = float(np.linalg.norm(np.ptp(keys[0], axis=0)))
    spec = [{"name": "Gallop0001", "frame": 1}, {"name": "Gallop0003", "frame": 7},
            {"name": "Gallop0005", "frame": 20}, {"name": "Gallop0007", "frame": 24}]   # uneven spacing

    def error(obj, frame, key):
        return np.linalg.norm(evaluated_coords(bpy, obj, frame) - key, axis=1).max() / d

    assert bpy.ops.arap_morph.morph_sequence(keys=spec, mode='SURFACE') == {'FINISHED'}
    first = bpy.data.objects["Gallop0001_ARAP_Sequence"]
    for item, key in zip(spec, keys):
        assert error(first, item["frame"], key) <= 1e-5, item
    # retime: drag the third key's keyframe of t from frame 20 to frame 14; that pose plays there now
    fc = first.animation_data.action.layers[0].strips[0].channelbags[0].fcurves[0]
    kp = next(k for k in fc.keyframe_points if k.co[0] == 20)
    kp.co.x, kp.handle_left.x, kp.handle_right.x = 14.0, 14.0, 14.0
    fc.update()
    assert error(first, 14, keys[2]) <= 1e-5 and error(first, 24, keys[3]) <= 1e-5
    # edit one key (lift the second pose by a tenth of the diagonal) and bake again: the new bake
    # goes through the edited key, the first bake and the other keys are as they were
    edited = bpy.data.objects["Gallop0003"]
    edited.data.vertices.foreach_set("co", (keys[1] + [0, 0, 0.1 * d]).astype(np.float32).ravel())
    edited.data.update()
    before = evaluated_coords(bpy, first, 7)
    assert bpy.ops.arap_morph.morph_sequence(keys=spec, mode='SURFACE') == {'FINISHED'}
    second = bpy.data.objects["Gallop0001_ARAP_Sequence.001"]
    assert error(second, 7, keys[1] + [0, 0, 0.1 * d]) <= 1e-5
    for item, key in zip(spec[::2], keys[::2]):
        assert error(second, item["frame"], key) <= 1e-5
    np.testing.assert_allclose(evaluated_coords(bpy, first, 7), before, atol=1e-6)
    for name, key in (("Gallop0001", keys[0]), ("Gallop0007", keys[3])):
        np.testing.assert_allclose(coords(bpy.data.objects[name].data), key, atol=1e-6)
