"""Morph Sequence: one ARAP path through several key meshes (or shape keys of one mesh), baked to one
result played by one Morph control t, each key exact at its frame; the list, its order, and the
messages for bad input."""
import sys

import numpy as np
import pytest
from bhelpers import coords, data_dir, evaluated_coords, mesh_object, select, snapshot, triangles, tube

core = pytest.importorskip("core")

GALLOP = ("0001", "0003", "0005", "0007")


def bent(v, angle):
    """The tube bent about the y axis by ``angle`` over its length."""
    if angle == 0:
        return v.copy()
    r = 4.0 / angle
    theta = v[:, 2] / 4.0 * angle
    return np.column_stack([r - (r - v[:, 0]) * np.cos(theta), v[:, 1], (r - v[:, 0]) * np.sin(theta)])


def diag(v):
    return float(np.linalg.norm(np.ptp(v, axis=0)))


def tubes(bpy, angles=(0.0, 1.0, 2.0), rings=5, segments=6):
    """One small tube object per bend angle, named K0, K1, ...; returns (objects, key vertex arrays, faces)."""
    v, f = tube(rings=rings, segments=segments)
    keys = [bent(v, a) for a in angles]
    objs = [mesh_object(bpy, f"K{i}", k, f, location=(0, 0, 0)) for i, k in enumerate(keys)]
    return objs, keys, f


@pytest.mark.slow
def test_horse_gallop_keys_exact_at_their_frames_and_the_core_path_between(bpy, shared_data):
    folder = data_dir("3d", "sumner_horse_gallop_cragl")
    if folder is None:
        pytest.skip("shared horse gallop data not available")
    keys, faces = [], None
    for name in GALLOP:
        v, f = core.read_obj(folder / f"{name}.obj")
        keys.append(v)
        faces = f if faces is None else faces
        mesh_object(bpy, f"Horse{name}", v, f)
    frames = [1, 3, 5, 7]
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": f"Horse{n}", "frame": fr} for n, fr in zip(GALLOP, frames)],
                                            mode='SURFACE')
    assert res == {'FINISHED'}
    new = bpy.data.objects["Horse0001_ARAP_Sequence"]
    assert list(new["arap_morph"]["keys"]) == [f"Horse{n}" for n in GALLOP]
    d = diag(keys[0])
    for key, frame in zip(keys, frames):
        assert np.linalg.norm(evaluated_coords(bpy, new, frame) - key, axis=1).max() <= 1e-5 * d, frame
    # between keys: the core sequence at the same t (frame 4 is t = 0.5), within Max Deviation
    tris = triangles(bpy.data.objects["Horse0001"].data)
    ref = core.VolumeSequence(keys, tris, [0.0, 1 / 3, 2 / 3, 1.0], mode="surface")
    mid = evaluated_coords(bpy, new, 4)
    assert np.linalg.norm(mid - ref(0.5), axis=1).max() <= 1.5e-3 * d
    # ... which is not the linear blend of the two neighbouring keys
    assert np.linalg.norm(mid - 0.5 * (keys[1] + keys[2]), axis=1).max() > 5e-3 * d
    # a point cache holds one exact frame per frame: frame 2 (t = 1/6) is the core sequence itself
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": f"Horse{n}", "frame": fr} for n, fr in zip(GALLOP, frames)],
                                            mode='SURFACE', output='POINT_CACHE')
    assert res == {'FINISHED'}
    cached = bpy.data.objects["Horse0001_ARAP_Sequence.001"]
    assert np.linalg.norm(evaluated_coords(bpy, cached, 2) - ref(1 / 6), axis=1).max() <= 1e-5 * d

    # between the keys the edges keep (within 1% on average) the key lengths blended by the same spline
    def lengths(v):
        return np.linalg.norm(v[tris[:, [1, 2, 0]]] - v[tris], axis=2)
    key_lengths = np.array([lengths(v) for v in keys])
    for obj, frame in ((cached, 2), (cached, 4), (cached, 6), (new, 4)):
        blended = ref.tet_sequence.spline(key_lengths, (frame - 1) / 6)
        assert np.mean(np.abs(lengths(evaluated_coords(bpy, obj, frame)) / blended - 1)) < 0.01, (obj.name, frame)
    # the user's meshes are untouched
    for name, key in zip(GALLOP, keys):
        np.testing.assert_allclose(coords(bpy.data.objects[f"Horse{name}"].data), key, atol=1e-6)


def test_objects_in_name_order_spread_over_the_range_one_control(bpy):
    objs, keys, f = tubes(bpy, angles=(0.0, 0.9, 1.8, 2.4))
    select(bpy, reversed(objs), objs[2])
    before = {o.name: coords(o.data) for o in objs}
    res = bpy.ops.arap_morph.morph_sequence(mode='SURFACE', frame_start=1, frame_end=31)
    assert res == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    assert new.name == "K0_ARAP_Sequence"
    assert list(new["arap_morph"]["keys"]) == ["K0", "K1", "K2", "K3"]
    assert list(new["arap_morph"]["frames"]) == [1, 11, 21, 31]
    # one control t, keyed at each key's frame with t_k = (f_k - f_0) / (f_m - f_0)
    fcurves = list(new.animation_data.action.layers[0].strips[0].channelbags[0].fcurves)
    assert [fc.data_path for fc in fcurves] == ['["arap_morph_t"]']
    points = [(kp.co[0], kp.co[1]) for kp in fcurves[0].keyframe_points]
    np.testing.assert_allclose(points, [(1, 0), (11, 1 / 3), (21, 2 / 3), (31, 1)], atol=1e-6)
    drivers = new.data.shape_keys.animation_data.drivers
    assert all(d.driver.is_simple_expression for d in drivers)
    d = diag(keys[0])
    for key, frame in zip(keys, (1, 11, 21, 31)):
        assert np.linalg.norm(evaluated_coords(bpy, new, frame) - key, axis=1).max() <= 1e-5 * d
    ref = core.VolumeSequence(keys, triangles(objs[0].data), [0, 1 / 3, 2 / 3, 1], mode="surface")
    assert np.linalg.norm(evaluated_coords(bpy, new, 16) - ref(0.5), axis=1).max() <= 1.5e-3 * d
    for o in objs:
        np.testing.assert_allclose(coords(o.data), before[o.name])
        assert o.data.shape_keys is None and o.animation_data is None


def test_point_cache_output_exact_at_the_keys(bpy):
    objs, keys, f = tubes(bpy)
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": "K0", "frame": 1}, {"name": "K1", "frame": 4},
                                                  {"name": "K2", "frame": 10}], mode='SURFACE', output='POINT_CACHE')
    assert res == {'FINISHED'}
    new = bpy.data.objects["K0_ARAP_Sequence"]
    assert new.modifiers[0].type == 'MESH_CACHE'
    d = diag(keys[0])
    for key, frame in zip(keys, (1, 4, 10)):  # key 1 at t = 1/3, on the cache's one-sample-per-frame grid
        assert np.linalg.norm(evaluated_coords(bpy, new, frame) - key, axis=1).max() <= 1e-5 * d


def test_the_list_order_is_the_frame_order_and_up_down_reorders(bpy):
    objs, keys, f = tubes(bpy)
    select(bpy, objs, objs[0])
    seq = bpy.context.scene.arap_morph_sequence
    bpy.context.scene.frame_start, bpy.context.scene.frame_end = 1, 9
    assert bpy.ops.arap_morph.sequence_fill() == {'FINISHED'}
    assert [(k.name, k.frame) for k in seq.keys] == [("K0", 1), ("K1", 5), ("K2", 9)]
    seq.active = 2
    assert bpy.ops.arap_morph.sequence_move(direction='UP') == {'FINISHED'}
    assert [(k.name, k.frame) for k in seq.keys] == [("K0", 1), ("K2", 5), ("K1", 9)]  # frames stay in place
    assert seq.active == 1
    assert bpy.ops.arap_morph.sequence_move(direction='UP') == {'FINISHED'}
    assert bpy.ops.arap_morph.sequence_move(direction='UP') == {'CANCELLED'}  # already first
    assert [k.name for k in seq.keys] == ["K2", "K0", "K1"]
    assert bpy.ops.arap_morph.morph_sequence(from_list=True, mode='SURFACE') == {'FINISHED'}
    new = bpy.data.objects["K2_ARAP_Sequence"]
    assert list(new["arap_morph"]["keys"]) == ["K2", "K0", "K1"]
    d = diag(keys[0])
    for key, frame in zip((keys[2], keys[0], keys[1]), (1, 5, 9)):
        assert np.linalg.norm(evaluated_coords(bpy, new, frame) - key, axis=1).max() <= 1e-5 * d
    # given frames order the keys (the list need not be sorted)
    assert bpy.ops.arap_morph.morph_sequence(keys=[{"name": "K1", "frame": 20}, {"name": "K0", "frame": 2}],
                                             mode='SURFACE', inbetweens=3) == {'FINISHED'}
    assert list(bpy.context.view_layer.objects.active["arap_morph"]["keys"]) == ["K0", "K1"]
    # the redo panel's up/down buttons: a pressed button swaps a key with its neighbour, frames in place
    up = [False] * 32
    up[1] = True
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": "K0", "frame": 2}, {"name": "K1", "frame": 7},
                                                  {"name": "K2", "frame": 9}], move_up=up, mode='SURFACE')
    assert res == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    assert list(new["arap_morph"]["keys"]) == ["K1", "K0", "K2"] and list(new["arap_morph"]["frames"]) == [2, 7, 9]
    assert bpy.ops.arap_morph.sequence_remove() == {'FINISHED'}
    assert len(seq.keys) == 2


def test_shape_keys_of_one_mesh(bpy):
    v, f = tube(rings=5, segments=6)
    ob = mesh_object(bpy, "Arm", v, f)
    ob.shape_key_add(name="Basis", from_mix=False)
    poses = [bent(v, a) for a in (0.8, 1.6, 2.4)]
    for i, p in enumerate(poses):
        kb = ob.shape_key_add(name=f"Bend{i + 1}", from_mix=False)
        kb.data.foreach_set("co", p.astype(np.float32).ravel())
        kb.value = 0.0
    names = ["Basis", "Bend1", "Bend2", "Bend3"]
    frames = [1, 5, 13, 17]
    res = bpy.ops.arap_morph.morph_sequence(key_source='SHAPE_KEYS', object="Arm", mode='SURFACE',
                                            keys=[{"name": n, "frame": fr} for n, fr in zip(names, frames)])
    assert res == {'FINISHED'}
    blocks = ob.data.shape_keys.key_blocks
    prefix = "ARAP Basis>Bend3 (4 keys)"
    new = [k.name for k in blocks][4:]
    assert new and all(n.startswith(prefix + " ") for n in new)
    assert all(blocks[n].relative_key == blocks["Basis"] for n in new)
    assert prefix in ob["arap_morph_shape_keys"]  # removable like Morph Shape Keys
    fc = next(fc for fc in ob.animation_data.action.layers[0].strips[0].channelbags[0].fcurves
              if fc.data_path == f'["{prefix}"]')
    assert [kp.co[0] for kp in fc.keyframe_points] == frames
    d = diag(v)
    for key, frame in zip([v] + poses, frames):
        assert np.linalg.norm(evaluated_coords(bpy, ob, frame) - key, axis=1).max() <= 1e-5 * d, frame
    # the user's keys are unchanged
    for n, p in zip(names[1:], poses):
        co = np.empty(3 * len(v), np.float32)
        blocks[n].data.foreach_get("co", co)
        np.testing.assert_allclose(co.reshape(-1, 3), p, atol=1e-6)
    assert bpy.ops.arap_morph.remove_shape_key_morph(object="Arm") == {'FINISHED'}
    assert [k.name for k in blocks] == names
    # every frame 0: spread evenly over Frame Start–End
    res = bpy.ops.arap_morph.morph_sequence(key_source='SHAPE_KEYS', object="Arm", mode='SURFACE', frame_start=1,
                                            frame_end=10, keys=[{"name": n, "frame": 0} for n in names])
    assert res == {'FINISHED'}
    fc = next(fc for fc in ob.animation_data.action.layers[0].strips[0].channelbags[0].fcurves
              if fc.data_path == f'["{prefix}"]')
    assert [kp.co[0] for kp in fc.keyframe_points] == [1, 4, 7, 10]
    assert abs(np.linalg.norm(evaluated_coords(bpy, ob, 7) - poses[1], axis=1).max()) <= 1e-5 * d
    # no keys given: the object's own shape keys, not the in-betweens of the morph before (re-run replaces them)
    count = len(blocks)
    res = bpy.ops.arap_morph.morph_sequence(key_source='SHAPE_KEYS', object="Arm", mode='SURFACE', frame_start=1,
                                            frame_end=10)
    assert res == {'FINISHED'}
    assert len(blocks) == count
    assert abs(np.linalg.norm(evaluated_coords(bpy, ob, 10) - poses[2], axis=1).max()) <= 1e-5 * d


@pytest.mark.parametrize("case, match", [
    ("one key", r"needs at least two keys; got 1 \('K0'\)"),
    ("topology", r"Topology differs: key 'Other' has 26 vertices, the first key 'K0' has 32"),
    ("non-mesh", r"'Lamp' \(key 2\) is a light object, not a mesh"),
    ("vertex order", r"Topology differs: face 0 of key 'Shuffled' uses other vertices than in the first key 'K0'"),
    ("same frame", r"Keys 'K0' and 'K1' are both at frame 3"),
    ("missing", r"No object named 'Nope' \(key 2 of the sequence\)"),
    ("shape key", r"Mesh 'K0' needs at least two shape keys"),
    ("mirrored", r"The key 2 'K1' has an unapplied negative scale"),
])
def test_bad_input_gives_a_specific_message_and_changes_nothing(bpy, case, match):
    objs, keys, f = tubes(bpy)
    other = mesh_object(bpy, "Other", *tube(rings=4, segments=6))
    mesh_object(bpy, "Shuffled", keys[1], [tuple(face[1:]) + (face[0],) for face in f])
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", 'POINT'))
    bpy.context.scene.collection.objects.link(lamp)
    kw = dict(mode='SURFACE')
    if case == "one key":
        select(bpy, [objs[0]], objs[0])
    elif case == "topology":
        kw["keys"] = [{"name": "K0", "frame": 1}, {"name": "Other", "frame": 5}]
    elif case == "vertex order":
        kw["keys"] = [{"name": "K0", "frame": 1}, {"name": "Shuffled", "frame": 5}]
    elif case == "non-mesh":
        select(bpy, [objs[0], lamp], objs[0])
    elif case == "same frame":
        kw["keys"] = [{"name": "K0", "frame": 3}, {"name": "K1", "frame": 3}]
    elif case == "missing":
        kw["keys"] = [{"name": "K0", "frame": 1}, {"name": "Nope", "frame": 5}]
    elif case == "mirrored":
        objs[1].scale = (-1, 1, 1)
        kw["keys"] = [{"name": "K0", "frame": 1}, {"name": "K1", "frame": 5}]
    else:
        kw.update(key_source='SHAPE_KEYS', object="K0")
    del other
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match):
        bpy.ops.arap_morph.morph_sequence(**kw)
    assert snapshot(bpy) == before


def shown_world(bpy, obj, frame):
    co = evaluated_coords(bpy, obj, frame)
    m = np.array(obj.matrix_world)
    return co @ m[:3, :3].T + m[:3, 3]


def test_keys_as_the_viewport_shows_them(bpy):
    """A key with an unapplied Simple Deform and a moved, rotated key are morphed as shown; the result
    (a copy of the first key without its deformers) shows each key at its frame in world space."""
    v, f = tube(rings=5, segments=6)
    k0 = mesh_object(bpy, "K0", v, f)
    k1 = mesh_object(bpy, "K1", v, f, location=(2, 0, 0))
    k1.rotation_euler = (0, 0, 0.4)
    mod = k1.modifiers.new("Bend", 'SIMPLE_DEFORM')
    mod.deform_method, mod.deform_axis, mod.angle = 'BEND', 'X', 1.2
    k2 = mesh_object(bpy, "K2", bent(v, 1.5), f, location=(4, 0, 0))
    k0.modifiers.new("Twist", 'SIMPLE_DEFORM').angle = 0.3  # the first key's deformer is in the morph, too
    bpy.context.view_layer.update()
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": n, "frame": fr} for n, fr in (("K0", 1), ("K1", 6),
                                                                                          ("K2", 11))],
                                            mode='SURFACE')
    assert res == {'FINISHED'}
    new = bpy.data.objects["K0_ARAP_Sequence"]
    assert [m.type for m in new.modifiers] == []  # the deformation is in the morph: not applied again
    for obj, frame in ((k0, 1), (k1, 6), (k2, 11)):
        want = shown_world(bpy, obj, frame)
        assert np.abs(shown_world(bpy, new, frame) - want).max() <= 1e-5 * diag(want), obj.name
    assert list(k1.modifiers) == [mod] and mod.show_viewport


def test_subdivision_on_every_key_runs_on_the_cages_and_stays_on_the_result(bpy):
    objs, keys, f = tubes(bpy)
    for o in objs:
        o.modifiers.new("Subdivision", 'SUBSURF').levels = 1
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": o.name, "frame": 1 + 4 * i} for i, o in enumerate(objs)],
                                            mode='SURFACE')
    assert res == {'FINISHED'}
    new = bpy.data.objects["K0_ARAP_Sequence"]
    assert [m.type for m in new.modifiers] == ['SUBSURF']
    assert len(new.data.vertices) == len(keys[0])
    for o, frame in zip(objs, (1, 5, 9)):
        want = evaluated_coords(bpy, o, frame)
        assert np.abs(evaluated_coords(bpy, new, frame) - want).max() <= 1e-5 * diag(want)
    assert all(m.show_viewport for o in objs for m in o.modifiers)


def test_subdivision_on_one_key_only_names_the_modifier(bpy):
    objs, keys, f = tubes(bpy)
    objs[1].modifiers.new("Subdivision", 'SUBSURF').levels = 1
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=r"'Subdivision' modifier \(Subdivision Surface\) changes the topology"):
        bpy.ops.arap_morph.morph_sequence(keys=[{"name": o.name, "frame": 1 + 4 * i} for i, o in enumerate(objs)],
                                          mode='SURFACE')
    assert snapshot(bpy) == before


def test_volume_mode_exact_at_the_keys(bpy):
    objs, keys, f = tubes(bpy, angles=(0.0, 1.2, 2.0))
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": o.name, "frame": 1 + 5 * i} for i, o in enumerate(objs)],
                                            mode='VOLUME')
    assert res == {'FINISHED'}
    new = bpy.data.objects["K0_ARAP_Sequence"]
    assert new["arap_morph"]["mode"] == 'VOLUME'
    for key, frame in zip(keys, (1, 6, 11)):
        assert np.linalg.norm(evaluated_coords(bpy, new, frame) - key, axis=1).max() <= 1e-5 * diag(key)


def test_auto_mode_volume_for_closed_surface_for_open(blender):
    """Mode Auto decides as Morph Meshes does: Volume for a closed tube, Surface for an open sheet."""
    seq = sys.modules[blender.module.__name__ + ".operators.sequence_build"]
    v, f = tube(rings=3, segments=6)
    tris = np.array([t for q in f for t in ([(q[0], q[1], q[2]), (q[0], q[2], q[3])] if len(q) == 4 else [q])])
    mode, why = seq.auto_mode(v[None], tris)
    assert (mode, why) == ('VOLUME', "the surface is closed") or "not available" in why
    grid = np.array([(x, y, 0.0) for x in range(4) for y in range(4)], float)
    sheet = np.array([t for i in range(3) for j in range(3)
                      for t in ((4 * i + j, 4 * i + j + 4, 4 * i + j + 5), (4 * i + j, 4 * i + j + 5, 4 * i + j + 1))])
    mode, why = seq.auto_mode(grid[None], sheet)
    assert mode == 'SURFACE' and why.startswith("the surface is open (12 boundary edges")


def test_pair_only_method_is_replaced_and_said(bpy, capfd):
    objs, keys, f = tubes(bpy)
    select(bpy, objs, objs[0])
    res = bpy.ops.arap_morph.morph_sequence(mode='SURFACE', method='ARAP_SYMMETRIC', frame_start=1, frame_end=9)
    assert res == {'FINISHED'}
    assert "ARAP Symmetric is a pair method: the sequence uses As-Rigid-As-Possible" in capfd.readouterr().out
    assert bpy.data.objects["K0_ARAP_Sequence"]["arap_morph"]["method"] == 'ARAP'


def test_linear_method_goes_straight_from_key_to_key(bpy):
    objs, keys, f = tubes(bpy)
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": o.name, "frame": 1 + 4 * i} for i, o in enumerate(objs)],
                                            method='LINEAR', inbetweens=5)
    assert res == {'FINISHED'}
    new = bpy.data.objects["K0_ARAP_Sequence"]
    np.testing.assert_allclose(evaluated_coords(bpy, new, 3), 0.5 * (keys[0] + keys[1]), atol=1e-5)
    np.testing.assert_allclose(evaluated_coords(bpy, new, 7), 0.5 * (keys[1] + keys[2]), atol=1e-5)


def test_sidebar_panel_lists_the_keys_and_runs_the_list(bpy, blender):
    from test_morph_meshes import _Layout

    class Layout(_Layout):
        def _sub(self, *a, **k):
            return Layout(self.bpy, self.log)
        box = column = row = _sub

        def template_list(self, list_type, list_id, data, prop, active_data, active_prop, **k):
            assert prop in data.bl_rna.properties and active_prop in active_data.bl_rna.properties
            self.log.append(("list", list_type, [item.name for item in getattr(data, prop)]))

    objs, keys, f = tubes(bpy)
    select(bpy, objs, objs[0])
    assert bpy.ops.arap_morph.sequence_fill() == {'FINISHED'}
    log = []
    panel = type("P", (), {"layout": Layout(bpy, log)})()
    with bpy.context.temp_override(active_object=objs[0], selected_objects=objs):
        bpy.types.ARAP_MORPH_PT_sequence.draw(panel, bpy.context)
    assert ("list", "ARAP_MORPH_UL_sequence_keys", ["K0", "K1", "K2"]) in log
    assert ("set", "arap_morph.morph_sequence", "from_list", True) in log
    assert ("set", "arap_morph.morph_sequence", "key_spline", 'CUBIC') in log
    assert ("operator", "arap_morph.sequence_move") in log
    assert ("label", "Ready: 3 keys, 32 vertices each") in log
    # the panel refuses with the operator's words
    mesh_object(bpy, "Other", *tube(rings=4, segments=6))
    bpy.context.scene.arap_morph_sequence.keys[2].name = "Other"
    log.clear()
    bpy.types.ARAP_MORPH_PT_sequence.draw(panel, bpy.context)
    problem = "Topology differs: key 'Other' has 26 vertices, the first key 'K0' has 32"
    assert any(e[0] == "label" and e[1].startswith(problem) for e in log)
    with pytest.raises(RuntimeError, match=problem):
        bpy.ops.arap_morph.morph_sequence(from_list=True, mode='SURFACE')
    bpy.context.scene.arap_morph_sequence.keys[2].name = "K2"
    # a run from the menu starts from the selection again, not from the last run's keys
    rna = bpy.ops.arap_morph.morph_sequence.get_rna_type().properties
    assert rna["keys"].is_skip_save and rna["object"].is_skip_save
    # Object ▸ Animation offers it too
    assert bpy.ops.arap_morph.morph_sequence(from_list=True, mode='SURFACE') == {'FINISHED'}
    menus = sys.modules[blender.module.__name__ + ".arap_morph_addon.menus"]
    log = []
    menus.draw_animation_menu(type("M", (), {"layout": Layout(bpy, log)})(), bpy.context)
    assert ("operator", "arap_morph.morph_sequence") in log


def test_extrapolated_range_keeps_the_keys_exact(bpy):
    objs, keys, f = tubes(bpy)
    res = bpy.ops.arap_morph.morph_sequence(keys=[{"name": o.name, "frame": 1 + 4 * i} for i, o in enumerate(objs)],
                                            mode='SURFACE', t_min=-0.25, t_max=1.25)
    assert res == {'FINISHED'}
    new = bpy.data.objects["K0_ARAP_Sequence"]
    names = [k.name for k in new.data.shape_keys.key_blocks]
    assert names[1].endswith("t=-0.250") and names[-1].endswith("t=1.250")
    ui = new.id_properties_ui("arap_morph_t").as_dict()
    assert (ui["soft_min"], ui["soft_max"]) == (-0.25, 1.25)
    for key, frame in zip(keys, (1, 5, 9)):  # t is keyed 0 ... 1 over the keys' frames: the keys stay on them
        assert np.linalg.norm(evaluated_coords(bpy, new, frame) - key, axis=1).max() <= 1e-5 * diag(key)
    new.animation_data.action = None
    new["arap_morph_t"] = 1.25  # overshoot, as an edited F-curve would
    new.update_tag()
    ref = core.VolumeSequence(keys, triangles(objs[0].data), [0, 0.5, 1], mode="surface")
    bpy.context.view_layer.update()
    dg = bpy.context.evaluated_depsgraph_get()
    me = new.evaluated_get(dg).to_mesh()
    assert np.linalg.norm(coords(me) - ref(1.25), axis=1).max() <= 1e-5 * diag(keys[0])


def test_auto_mode_falls_back_to_surface_where_volume_fails(blender):
    """Mode Auto (offered where the Mode setting has it) took Volume for a closed surface; where the
    tetrahedraliser then makes nothing of the keys it goes on in Surface mode and says why."""
    mod = sys.modules[blender.module.__name__ + ".operators.morph_sequence"]
    build = sys.modules[blender.module.__name__ + ".operators.sequence_build"]
    runner = sys.modules[blender.module.__name__ + ".operators.runner"]
    x, y = np.meshgrid(np.linspace(0, 1, 5), np.linspace(0, 1, 5))
    flat = np.column_stack([x.ravel(), y.ravel(), np.zeros(25)])
    quads = [(5 * r + c, 5 * r + c + 1, 5 * r + c + 6, 5 * r + c + 5) for r in range(4) for c in range(4)]
    tris = np.array([t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))])
    keys = np.stack([flat, flat + [0, 0, 0.2] * flat[:, :1] ** 2, flat + [0, 0, 0.4] * flat[:, :1] ** 2])
    plan = runner.OutputPlan('SHAPE_KEYS', 1, 9, 0.0, 1.0, "Sheet", inbetweens=3)
    work = build.SequenceWork(source_name="A", target_name="C", method='ARAP', space='LOCAL', plan=plan,
                            names=["A", "B", "C"], frames=[1, 5, 9], times=np.array([0, 0.5, 1.0]), keys=keys,
                            faces=tris, mode='VOLUME', auto_reason="the surface is closed", use_cache=False)
    result = mod.ARAP_MORPH_OT_morph_sequence.compute(runner.Job(work=work), lambda f, m: None, lambda: False)
    assert work.mode == 'SURFACE'
    assert result.messages[0][1].startswith("Auto mode used Surface mode: Volume mode failed (the tetrahedraliser "
                                            "(fTetWild) found no interior")
    np.testing.assert_allclose(result.coords[[0, 1, 2]], keys, atol=1e-9)  # keys at t = 0, 0.5, 1: exact
