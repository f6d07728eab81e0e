"""Everyday scenes tried as a demanding user would, through the installed extension: degenerate
shapes, curves as the viewport shows them, messages that read well. Every refusal is a specific
message naming the object and what to do, with the scene unchanged; every result is checked
numerically against what Blender shows."""
import numpy as np
import pytest
from bhelpers import bezier_outline, blob, mesh_object, snapshot, tube

core = pytest.importorskip("core")


def refused(bpy, op, match, **kw):
    """The operator refuses with a message matching ``match`` and changes nothing."""
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match) as info:
        op(**kw)
    assert repr(snapshot(bpy)) == repr(before)  # (repr: a NaN coordinate equals itself)
    assert "Traceback" not in str(info.value) and "failed:" not in str(info.value)
    return str(info.value)


def keyed_tube(bpy, name, key_co):
    """A tube with shape keys Basis and 'Pose' (coordinates ``key_co``)."""
    v, f = tube(rings=4, segments=8)
    ob = mesh_object(bpy, name, v, f)
    ob.shape_key_add(name="Basis", from_mix=False)
    kb = ob.shape_key_add(name="Pose", from_mix=False)
    kb.data.foreach_set("co", np.asarray(key_co, np.float32).ravel())
    kb.value = 0.0
    return ob, v


# ---------------------------------------------------------------------------------------------
# degenerate shapes: a mesh squashed to a point or onto a line
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("mode", ['SURFACE', 'AUTO'])
def test_a_mesh_without_area_is_named_not_a_traceback(bpy, pair, mode):
    v, f = tube(rings=4, segments=8)
    mesh_object(bpy, "Dot", v * 0.0 + [1, 2, 3], f)
    mesh_object(bpy, "Line", v * [1.0, 0.0, 0.0], f)
    op = bpy.ops.arap_morph.morph_meshes
    for src, tgt, name in (("A", "Dot", "Dot"), ("Dot", "A", "Dot"), ("Line", "A", "Line")):
        msg = refused(bpy, op, f"Mesh '{name}' has no area", source=src, target=tgt, mode=mode,
                      frame_start=1, frame_end=5)
        assert "scale" in msg  # says what to do


def test_a_shape_key_or_sequence_key_without_area_is_named(bpy):
    v, _ = tube(rings=4, segments=8)
    keyed_tube(bpy, "Squashed", v * 0.0)
    refused(bpy, bpy.ops.arap_morph.morph_shape_keys, "Shape key 'Pose' of 'Squashed' has no area",
            object="Squashed", source_key="Basis", target_key="Pose", mode='SURFACE', frame_start=1, frame_end=5)
    refused(bpy, bpy.ops.arap_morph.morph_sequence, "Shape key 'Pose' of 'Squashed' has no area",
            key_source='SHAPE_KEYS', object="Squashed", mode='SURFACE',
            keys=[{"name": "Basis", "frame": 1}, {"name": "Pose", "frame": 5}])
    _, f = tube(rings=4, segments=8)
    mesh_object(bpy, "K1", v, f)
    mesh_object(bpy, "K2", v * [1.0, 0.0, 0.0], f)
    refused(bpy, bpy.ops.arap_morph.morph_sequence, "Mesh 'K2' has no area", mode='SURFACE',
            keys=[{"name": "K1", "frame": 1}, {"name": "K2", "frame": 5}])


def test_a_curve_whose_points_coincide_is_named_not_a_traceback(bpy):
    bezier_outline(bpy, "Shape", blob(8))
    bezier_outline(bpy, "Dot", np.zeros((5, 2)))
    for src, tgt in (("Shape", "Dot"), ("Dot", "Shape")):
        refused(bpy, bpy.ops.arap_morph.morph_curves, "Curve 'Dot' has fewer than 3 distinct points",
                source=src, target=tgt, frame_start=1, frame_end=5)


def shown_world(bpy, obj, frame):
    bpy.context.scene.frame_set(frame)
    from bhelpers import shown_coords
    m = np.array(obj.matrix_world)
    return shown_coords(bpy, obj) @ m[:3, :3].T + m[:3, 3]


@pytest.mark.parametrize("target_scale", [2.0, 0.0])
def test_a_single_triangle_morphs_or_is_named(bpy, target_scale):
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    src = mesh_object(bpy, "Tri", tri, [(0, 1, 2)])
    tgt = mesh_object(bpy, "Big", tri * target_scale, [(0, 1, 2)], location=(3, 0, 0))
    op = bpy.ops.arap_morph.morph_meshes
    if target_scale == 0.0:
        refused(bpy, op, "Mesh 'Big' has no area", source="Tri", target="Big", mode='SURFACE')
        return
    assert op(source="Tri", target="Big", mode='SURFACE', frame_start=1, frame_end=5) == {'FINISHED'}
    new = bpy.data.objects["Tri_ARAP_Big"]
    np.testing.assert_allclose(shown_world(bpy, new, 1), shown_world(bpy, src, 1), atol=1e-6)
    np.testing.assert_allclose(shown_world(bpy, new, 5), shown_world(bpy, tgt, 5), atol=1e-6)
    mid = shown_world(bpy, new, 3)
    np.testing.assert_allclose(np.linalg.norm(mid[1] - mid[0]), 1.5, rtol=1e-4)  # uniform scale halfway


# ---------------------------------------------------------------------------------------------
# messages: object types as the UI names them, with the right article
# ---------------------------------------------------------------------------------------------

def test_non_mesh_keys_and_shape_key_objects_read_well(bpy, pair):
    empty = bpy.data.objects.new("Handle", None)
    bpy.context.scene.collection.objects.link(empty)
    text = bpy.data.objects.new("Title", bpy.data.curves.new("Title", 'FONT'))
    bpy.context.scene.collection.objects.link(text)
    arm = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
    bpy.context.scene.collection.objects.link(arm)
    messages = [
        refused(bpy, bpy.ops.arap_morph.morph_sequence, "'Handle' \\(key 2\\) is an empty object, not a mesh",
                keys=[{"name": "A", "frame": 1}, {"name": "Handle", "frame": 5}]),
        refused(bpy, bpy.ops.arap_morph.morph_shape_keys, "'Title' is a text object; Morph Shape Keys needs a mesh",
                object="Title"),
        refused(bpy, bpy.ops.arap_morph.morph_sequence, "'Rig' is an armature object; a shape-key sequence needs",
                key_source='SHAPE_KEYS', object="Rig"),
    ]
    for m in messages:
        assert " a empty" not in m and " a armature" not in m and "font" not in m


# ---------------------------------------------------------------------------------------------
# Morph Curves morphs what the viewport shows: deform modifiers and shape keys of the curves
# ---------------------------------------------------------------------------------------------

def filled(ob):
    ob.data.dimensions, ob.data.fill_mode = '2D', 'BOTH'
    return ob


@pytest.mark.parametrize("how", ["taper", "shape_key"])
def test_curves_are_morphed_as_shown(bpy, how):
    from bhelpers import star
    from test_curve_shapes import check_morph
    src = filled(bezier_outline(bpy, "Blob", blob(8)))
    tgt = filled(bezier_outline(bpy, "Star", star(), location=(3, 0, 0)))
    base = [tuple(bp.co) for bp in tgt.data.splines[0].bezier_points]
    if how == "taper":
        mod = tgt.modifiers.new("Taper", 'SIMPLE_DEFORM')
        mod.deform_method, mod.deform_axis, mod.factor = 'TAPER', 'Y', 0.8
        mod.use_apply_on_spline = True
    else:
        tgt.shape_key_add(name="Basis")
        wide = tgt.shape_key_add(name="Wide")
        for p in wide.data:
            for attr in ("co", "handle_left", "handle_right"):
                x, y, z = getattr(p, attr)
                setattr(p, attr, (2 * x, y, z))
        wide.value = 1.0
    bpy.context.view_layer.update()
    check_morph(bpy, src, tgt)  # first frame = the blob as shown, last = the star as shown
    assert [tuple(bp.co) for bp in tgt.data.splines[0].bezier_points] == base


def test_a_deform_modifier_on_the_filled_shape_only_is_named(bpy, capfd):
    from bhelpers import star
    src = filled(bezier_outline(bpy, "Blob", blob(8)))
    tgt = filled(bezier_outline(bpy, "Star", star(), location=(3, 0, 0)))
    mod = tgt.modifiers.new("Taper", 'SIMPLE_DEFORM')
    mod.deform_method, mod.deform_axis, mod.factor = 'TAPER', 'Y', 0.8
    tgt.modifiers.new("Thick", 'SOLIDIFY')  # adds geometry: no warning of its own
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_curves(source=src.name, target=tgt.name, frame_start=1, frame_end=5) == {'FINISHED'}
    out = capfd.readouterr().out
    assert ("The target 'Star': its 'Taper' modifier (Simple Deform) deforms the filled shape, not the curve, "
            "so the morph ends on the curve without it; turn on its Apply on Spline") in out
    assert "Thick" not in out and "'Blob'" not in out.split("Info:")[0]
    mod.use_apply_on_spline = True
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_curves(source=src.name, target=tgt.name, frame_start=1, frame_end=5) == {'FINISHED'}
    assert "deforms the filled shape" not in capfd.readouterr().out


# ---------------------------------------------------------------------------------------------
# numbers out of range: named by their UI names, before anything is computed
# ---------------------------------------------------------------------------------------------

def mesh_operators(bpy):
    """(operator, its arguments) for the three operators of same-topology meshes on ``pair``."""
    keyed_tube(bpy, "Keyed", tube(rings=4, segments=8)[0] * [1.0, 1.0, 1.5])
    return [(bpy.ops.arap_morph.morph_meshes, dict(source="A", target="B")),
            (bpy.ops.arap_morph.morph_shape_keys, dict(object="Keyed", source_key="Basis", target_key="Pose")),
            (bpy.ops.arap_morph.morph_sequence, dict(keys=[{"name": "A", "frame": 1}, {"name": "B", "frame": 5}]))]


@pytest.mark.parametrize("kw, match", [
    (dict(t_max=float("inf")), r"T Max \(3\.40282e\+38\) must be a number from -10 to 10"),
    (dict(t_min=float("nan")), r"T Min \(nan\) must be a number from -10 to 10"),
    (dict(t_min=-1e6), r"T Min \(-1e\+06\) must be a number from -10 to 10"),
    (dict(tet_detail=5.0), r"Tet Edge Length \(5\) must be 0 \(automatic\) or from 0\.001 to 1"),
    (dict(tet_detail=1e-7), r"Tet Edge Length \(1e-07\) must be 0 \(automatic\) or from 0\.001 to 1"),
])
def test_out_of_range_numbers_are_refused_by_their_ui_names(bpy, pair, kw, match):
    for op, args in mesh_operators(bpy):
        refused(bpy, op, match, mode='AUTO', **args, **kw)


def test_tet_edge_length_reaches_the_tetrahedraliser_in_auto_mode(bpy, blender, pair, monkeypatch):
    """Morph Meshes, Morph Shape Keys and Morph Sequence pass the Tet Edge Length in Auto mode too."""
    import sys
    seen = []

    def recording(module, name):
        real = getattr(module, name)

        def wrapper(*args, **kw):
            seen.append((module.__name__, kw.get("edge_length")))
            return real(*args, **kw)
        monkeypatch.setattr(module, name, wrapper)
    ops = sys.modules[blender.module.__name__ + ".operators"]
    recording(ops.morph_meshes, "build_mesh_morph")
    recording(ops.morph_shape_keys, "build_mesh_morph")
    for op, args in mesh_operators(bpy):
        assert op(mode='AUTO', tet_detail=0.3, frame_start=1, frame_end=5, **args) == {'FINISHED'}
    record = bpy.context.view_layer.objects.active["arap_morph"]
    assert [el for _, el in seen] == [pytest.approx(0.3), pytest.approx(0.3)]
    assert record["mode"] == 'VOLUME'


# ---------------------------------------------------------------------------------------------
# Morph Shape Keys from a key other than the basis
# ---------------------------------------------------------------------------------------------

def test_shape_key_morph_from_a_key_that_is_off_says_to_turn_it_on(bpy, capfd):
    from bhelpers import evaluated_coords
    v, f = tube(rings=4, segments=8)
    ob = mesh_object(bpy, "Obj", v, f)
    ob.shape_key_add(name="Basis", from_mix=False)
    wide, tall = v * [1.5, 1.0, 1.0], v * [1.0, 1.0, 2.0]
    for name, co in (("Wide", wide), ("Tall", tall)):
        kb = ob.shape_key_add(name=name, from_mix=False)
        kb.data.foreach_set("co", co.astype(np.float32).ravel())
        kb.value = 0.0
    kw = dict(object="Obj", source_key="Wide", target_key="Tall", mode='SURFACE', frame_start=1, frame_end=9)
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_shape_keys(**kw) == {'FINISHED'}
    assert ("The in-betweens are relative to 'Wide', which is at 0: set it to 1 to see the morph start there"
            in capfd.readouterr().out)
    ob.data.shape_keys.key_blocks["Wide"].value = 1.0
    assert bpy.ops.arap_morph.morph_shape_keys(**kw) == {'FINISHED'}  # a re-run replaces the in-betweens
    assert "which is at" not in capfd.readouterr().out
    np.testing.assert_allclose(evaluated_coords(bpy, ob, 1), wide, atol=1e-5)
    np.testing.assert_allclose(evaluated_coords(bpy, ob, 9), tall, atol=1e-5)


def test_a_mirroring_parent_is_named(bpy, pair):
    _, b = pair
    mirror = bpy.data.objects.new("Mirror", None)
    bpy.context.scene.collection.objects.link(mirror)
    mirror.scale = (-1, 1, 1)
    b.parent = mirror
    bpy.context.view_layer.update()
    refused(bpy, bpy.ops.arap_morph.morph_meshes, "The target 'B' is mirrored by its parent 'Mirror' "
            r"\(negative scale\); apply the scale of 'Mirror'", source="A", target="B", mode='SURFACE')


def test_long_shape_key_names_give_distinct_inbetweens_and_controls(bpy):
    """Blender cuts shape-key and property names at 63 bytes: two morphs into long keys that
    differ only at the end keep their own in-betweens, controls and removal."""
    from bhelpers import evaluated_coords
    v, f = tube(rings=4, segments=8)
    ob = mesh_object(bpy, "Obj", v, f)
    ob.shape_key_add(name="Basis", from_mix=False)
    long_names = ["笑顔" * 9 + "K1", "笑顔" * 9 + "K2"]  # 56 bytes each
    poses = {long_names[0]: v * [1.0, 1.0, 2.0], long_names[1]: v * [2.0, 1.0, 1.0]}
    for name, co in poses.items():
        kb = ob.shape_key_add(name=name, from_mix=False)
        kb.data.foreach_set("co", co.astype(np.float32).ravel())
        kb.value = 0.0
    for name in long_names:
        assert bpy.ops.arap_morph.morph_shape_keys(object="Obj", source_key="Basis", target_key=name,
                                                   mode='SURFACE', frame_start=1, frame_end=9, inbetweens=5) \
            == {'FINISHED'}
    record = ob["arap_morph_shape_keys"].to_dict()
    assert len(record) == 2
    for prefix, entry in record.items():
        assert len(prefix.encode()) <= 63 and prefix in ob and entry["control"] == prefix
        assert [k[len(prefix):] for k in entry["keys"]] == [" 001 t=0.250", " 002 t=0.500", " 003 t=0.750",
                                                            " 004 t=1.000"]
    first, second = record
    # both controls are keyed 0 -> 1 over frames 1-9: at frame 9 each morph adds its whole key
    np.testing.assert_allclose(evaluated_coords(bpy, ob, 9), poses[long_names[0]] + poses[long_names[1]] - v,
                               atol=1e-5)
    assert bpy.ops.arap_morph.remove_shape_key_morph(object="Obj", morph=second) == {'FINISHED'}
    assert list(ob["arap_morph_shape_keys"].keys()) == [first]
    assert len(ob.data.shape_keys.key_blocks) == 3 + 4
    assert bpy.ops.arap_morph.morph_sequence(key_source='SHAPE_KEYS', object="Obj", mode='SURFACE', inbetweens=5,
                                             keys=[{"name": "Basis", "frame": 1}, {"name": long_names[0], "frame": 5},
                                                   {"name": long_names[1], "frame": 9}]) == {'FINISHED'}
    prefixes = list(ob["arap_morph_shape_keys"].keys())
    assert len(prefixes) == 2 and all(len(p.encode()) <= 63 and p in ob for p in prefixes)


def test_nan_coordinates_are_named_with_the_vertex_and_what_to_do(bpy, pair):
    v, f = tube(rings=4, segments=8)
    bad = v.copy()
    bad[[3, 7]] = [np.nan, 0.0, np.inf]
    mesh_object(bpy, "Broken", bad, f)
    keyed_tube(bpy, "Keyed", bad)
    todo = r"at vertices 3, 7; move those vertices to real positions or delete them"
    refused(bpy, bpy.ops.arap_morph.morph_meshes, r"Mesh 'Broken' has NaN or infinite coordinates " + todo,
            source="A", target="Broken", mode='SURFACE')
    refused(bpy, bpy.ops.arap_morph.morph_sequence, r"Mesh 'Broken' has NaN or infinite coordinates " + todo,
            mode='SURFACE', keys=[{"name": "Broken", "frame": 1}, {"name": "A", "frame": 5}])
    refused(bpy, bpy.ops.arap_morph.morph_shape_keys,
            r"Shape key 'Pose' of 'Keyed' has NaN or infinite coordinates " + todo,
            object="Keyed", source_key="Basis", target_key="Pose", mode='SURFACE')
    refused(bpy, bpy.ops.arap_morph.morph_sequence,
            r"Shape key 'Pose' of 'Keyed' has NaN or infinite coordinates " + todo, key_source='SHAPE_KEYS',
            object="Keyed", mode='SURFACE', keys=[{"name": "Basis", "frame": 1}, {"name": "Pose", "frame": 5}])


# ---------------------------------------------------------------------------------------------
# a Mirror on both objects, placed differently: it mirrors about each object's own origin
# ---------------------------------------------------------------------------------------------

def assert_ends_as_shown(bpy, new, src, tgt, fs, fe, tol=1e-5):
    a, b = shown_world(bpy, src, fs), shown_world(bpy, tgt, fs)
    first, last = shown_world(bpy, new, fs), shown_world(bpy, new, fe)
    assert first.shape == a.shape and last.shape == b.shape
    size = float(np.linalg.norm(np.ptp(a, axis=0)))
    assert np.abs(first - a).max() <= tol * size and np.abs(last - b).max() <= tol * size


@pytest.mark.parametrize("space", ['WORLD', 'LOCAL'])
def test_mirror_on_both_objects_placed_differently_ends_on_the_target_as_shown(bpy, space):
    v, f = tube(rings=4, segments=8)
    src = mesh_object(bpy, "Half", v, f)
    tgt = mesh_object(bpy, "HalfTall", v * [1.0, 1.0, 1.5], f, location=(2, 1, 0))
    tgt.rotation_euler = (0.0, 0.0, 0.6)
    for ob in (src, tgt):
        ob.modifiers.new("Mirror", 'MIRROR')
        ob.modifiers.new("Subdivision", 'SUBSURF').levels = 1
    bpy.context.view_layer.update()
    assert bpy.ops.arap_morph.morph_meshes(source="Half", target="HalfTall", mode='SURFACE', frame_start=1,
                                           frame_end=5, space=space) == {'FINISHED'}
    new = bpy.data.objects["Half_ARAP_HalfTall"]
    if space == 'WORLD':  # the result cannot mirror about the target's origin: it morphs the mirrored meshes
        assert_ends_as_shown(bpy, new, src, tgt, 1, 5)
        assert not new.modifiers
    else:  # local coordinates: the modifiers run on the morphed cage, as on both ends
        assert [m.type for m in new.modifiers] == ['MIRROR', 'SUBSURF']
        np.testing.assert_allclose(shown_world(bpy, new, 5) - np.array(new.matrix_world)[:3, 3],
                                   np.array(shown_world(bpy, tgt, 5) - np.array(tgt.matrix_world)[:3, 3])
                                   @ np.array(tgt.matrix_world)[:3, :3], atol=1e-5)


def test_subdivision_on_both_objects_placed_differently_stays_on_the_cages(bpy):
    v, f = tube(rings=4, segments=8)
    src = mesh_object(bpy, "Cage", v, f)
    tgt = mesh_object(bpy, "CageTall", v * [1.0, 1.0, 1.5], f, location=(2, 1, 0))
    tgt.rotation_euler = (0.3, 0.0, 0.6)
    for ob in (src, tgt):
        ob.modifiers.new("Subdivision", 'SUBSURF').levels = 1
    bpy.context.view_layer.update()
    assert bpy.ops.arap_morph.morph_meshes(source="Cage", target="CageTall", mode='SURFACE', frame_start=1,
                                           frame_end=5) == {'FINISHED'}
    new = bpy.data.objects["Cage_ARAP_CageTall"]
    assert [m.type for m in new.modifiers] == ['SUBSURF'] and len(new.data.vertices) == len(v)
    assert_ends_as_shown(bpy, new, src, tgt, 1, 5)


def test_sequence_keys_with_a_mirror_placed_differently_are_exact_at_their_frames(bpy):
    v, f = tube(rings=4, segments=8)
    keys = [mesh_object(bpy, f"Pose{i}", v * [1.0, 1.0, 1.0 + 0.3 * i], f, location=(2.5 * i, 0, 0))
            for i in range(3)]
    for ob in keys:
        ob.modifiers.new("Mirror", 'MIRROR')
    bpy.context.view_layer.update()
    assert bpy.ops.arap_morph.morph_sequence(mode='SURFACE', keys=[{"name": k.name, "frame": fr} for k, fr in
                                                                   zip(keys, (1, 5, 9))]) == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    for key, frame in zip(keys, (1, 5, 9)):
        shown, played = shown_world(bpy, key, frame), shown_world(bpy, new, frame)
        assert played.shape == shown.shape and np.abs(played - shown).max() < 1e-5 * 4


def test_absolute_shape_keys_are_refused_and_left_as_they_were(bpy):
    """Absolute shape keys (Relative off) play by their positions on the evaluation time: a new key
    would change what the mesh shows; the in-betweens are relative keys."""
    v, f = tube(rings=4, segments=8)
    ob, _ = keyed_tube(bpy, "Abs", v * [1.0, 1.0, 2.0])
    ob.data.shape_keys.use_relative = False
    ob.data.shape_keys.eval_time = 5.0
    todo = r"Mesh 'Abs' has absolute shape keys \(Relative is off in its Shape Keys panel\); turn Relative on"
    refused(bpy, bpy.ops.arap_morph.morph_shape_keys, todo, object="Abs", source_key="Basis", target_key="Pose",
            mode='SURFACE')
    refused(bpy, bpy.ops.arap_morph.morph_sequence, todo, key_source='SHAPE_KEYS', object="Abs", mode='SURFACE',
            keys=[{"name": "Basis", "frame": 1}, {"name": "Pose", "frame": 5}])
    assert [k.name for k in ob.data.shape_keys.key_blocks] == ["Basis", "Pose"]


def test_a_key_masked_by_a_vertex_group_is_named(bpy, capfd):
    v, _ = tube(rings=4, segments=8)
    ob, _ = keyed_tube(bpy, "Masked", v * [1.0, 1.0, 2.0])
    group = ob.vertex_groups.new(name="Top")
    group.add([0, 1, 2], 1.0, 'REPLACE')
    ob.data.shape_keys.key_blocks["Pose"].vertex_group = "Top"
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_shape_keys(object="Masked", source_key="Basis", target_key="Pose",
                                               mode='SURFACE', frame_start=1, frame_end=5) == {'FINISHED'}
    assert ("Shape key 'Pose' is masked by vertex group 'Top': the morph goes to the whole key; clear its "
            "Vertex Group to see the same") in capfd.readouterr().out
    assert bpy.ops.arap_morph.morph_sequence(key_source='SHAPE_KEYS', object="Masked", mode='SURFACE',
                                             keys=[{"name": "Basis", "frame": 1}, {"name": "Pose", "frame": 5}]) \
        == {'FINISHED'}
    assert "Shape key 'Pose' is masked by vertex group 'Top'" in capfd.readouterr().out


def test_a_refusal_of_the_numerics_names_both_objects(bpy, pair):
    v, f = tube(rings=4, segments=8)
    mesh_object(bpy, "Flat", v * [1.0, 1.0, 0.0], f, location=(2, 0, 0))
    refused(bpy, bpy.ops.arap_morph.morph_meshes,
            r"Cannot morph 'A' into 'Flat': target 'Flat' simplices .* have zero size",
            source="A", target="Flat", mode='SURFACE', method='ARAP_SYMMETRIC')


def test_a_reversed_t_range_says_how_to_play_backwards(bpy, pair):
    for op, args in mesh_operators(bpy):
        refused(bpy, op, r"T Max \(0\) must be above T Min \(1\); to play the morph backwards, swap the source "
                r"and the target \(or edit the t F-curve after the bake\)", t_min=1.0, t_max=0.0, **args)
    filled(bezier_outline(bpy, "C1", blob(8)))
    filled(bezier_outline(bpy, "C2", blob(6), location=(3, 0, 0)))
    refused(bpy, bpy.ops.arap_morph.morph_curves, r"T Max \(0\) must be above T Min \(1\); to play",
            source="C1", target="C2", t_min=1.0, t_max=0.0)
