"""One animatable Morph control t: the in-between shape keys and the point cache follow it through
simple-expression drivers, t is keyed over the frame range by default, and each bake reports how far
the played-back blend strays from the exact ARAP path."""
import math
import re

import numpy as np
import pytest
from bhelpers import mesh_object, shown_coords, triangles, tube, world_coords

core = pytest.importorskip("core")

T = "arap_morph_t"


def fcurves(id_data):
    from bpy_extras.anim_utils import animdata_get_channelbag_for_assigned_slot
    return list(animdata_get_channelbag_for_assigned_slot(id_data.animation_data).fcurves)


def t_keys(obj):
    """(frame, value) of the keyframes of the Morph control."""
    fc = next(fc for fc in fcurves(obj) if fc.data_path == f'["{T}"]')
    return [tuple(round(float(x), 6) for x in kp.co) for kp in fc.keyframe_points]


def shown_at_t(bpy, obj, t):
    """Local coordinates of ``obj`` with its Morph control set to ``t`` (scrubbed: its keys unassigned,
    the drivers kept)."""
    obj.animation_data.action = None
    obj[T] = float(t)
    obj.update_tag()
    return shown_coords(bpy, obj)


def twisted_pair(bpy, turns=0.5):
    """A tube and the same tube twisted by ``turns`` full turns along its axis (a bending path)."""
    v, f = tube(rings=12, segments=12)
    a = v[:, 2:3] / 4.0 * turns * 2 * np.pi
    c, s = np.cos(a[:, 0]), np.sin(a[:, 0])
    w = np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])
    return mesh_object(bpy, "Rest", v, f), mesh_object(bpy, "Twist", w, f, location=(3, 0, 0))


def reported_deviation(capfd):
    out = capfd.readouterr()
    found = re.findall(r"within ([0-9.e+-]+)% of the bounding-box diagonal", out.out + out.err)
    assert found, out.out + out.err
    return float(found[-1]) / 100


def test_default_bake_is_few_keys_driven_by_one_keyed_t_within_the_deviation(bpy, capfd):
    src, tgt = twisted_pair(bpy)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 250
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Twist", mode='SURFACE') == {'FINISHED'}
    new = bpy.data.objects["Rest_ARAP_Twist"]
    keys = new.data.shape_keys.key_blocks[1:]
    assert 3 <= len(keys) <= 24  # far fewer than the 250 frames
    # t is keyed from the range's start to its end, linearly, and is the only thing animated
    assert t_keys(new) == [(1.0, 0.0), (250.0, 1.0)]
    assert new.data.shape_keys.animation_data.action is None
    drivers = new.data.shape_keys.animation_data.drivers
    assert len(drivers) == len(keys)
    for d in drivers:
        assert d.driver.is_simple_expression, d.driver.expression
        assert d.driver.variables[0].targets[0].id == new and len(d.driver.variables) == 1
    deviation = reported_deviation(capfd)
    assert 0 < deviation <= 1e-3
    assert new["arap_morph"]["max_deviation"] == pytest.approx(deviation, rel=1e-3)
    # the blend at t between keys: the exact path within (about) the reported deviation, and exactly
    # the linear blend of its two neighbouring keys
    ref = core.VolumeMorph(world_coords(src), world_coords(tgt), triangles(src.data), mode="surface")
    diag = float(np.linalg.norm(np.ptp(world_coords(src), axis=0)))
    key_ts = np.array([float(k.name.split("t=")[1]) for k in keys])
    worst = 0.0
    for t in np.linspace(0, 1, 23):
        got = shown_at_t(bpy, new, t)
        worst = max(worst, np.linalg.norm(got - ref(t), axis=1).max() / diag)
    assert worst <= 1.5e-3, worst
    assert worst > 1e-6  # the check can fail: between keys the blend is not the exact path
    # ends: exactly the source and the target; beyond the baked range the ends hold
    np.testing.assert_allclose(shown_at_t(bpy, new, 0.0), world_coords(src), atol=2e-5)
    np.testing.assert_allclose(shown_at_t(bpy, new, 1.0), world_coords(tgt), atol=2e-5)
    np.testing.assert_allclose(shown_at_t(bpy, new, 1.3), world_coords(tgt), atol=2e-5)
    assert key_ts[0] == 0.0 and key_ts[-1] == 1.0


def test_tighter_max_deviation_places_more_keys_where_the_path_bends(bpy, capfd):
    twisted_pair(bpy, turns=0.75)
    kw = dict(source="Rest", target="Twist", mode='SURFACE', frame_start=1, frame_end=50)
    assert bpy.ops.arap_morph.morph_meshes(max_deviation=1.0, **kw) == {'FINISHED'}
    loose = len(bpy.context.view_layer.objects.active.data.shape_keys.key_blocks)
    assert reported_deviation(capfd) <= 1e-2
    assert bpy.ops.arap_morph.morph_meshes(max_deviation=0.02, **kw) == {'FINISHED'}
    tight = len(bpy.context.view_layer.objects.active.data.shape_keys.key_blocks)
    assert reported_deviation(capfd) <= 2e-4
    assert tight > loose


def test_retiming_the_one_fcurve_retimes_the_morph(bpy):
    src, tgt = twisted_pair(bpy, turns=0.25)
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Twist", mode='SURFACE', frame_start=1,
                                           frame_end=21, inbetweens=5) == {'FINISHED'}
    new = bpy.data.objects["Rest_ARAP_Twist"]
    fc = next(fc for fc in fcurves(new) if fc.data_path == f'["{T}"]')
    # a hold: from frame 21 on t stays 1; move the end key to frame 11 -> the morph is twice as fast
    fc.keyframe_points[1].co = (11.0, 1.0)
    fc.keyframe_points[1].handle_left = fc.keyframe_points[1].handle_right = (11.0, 1.0)
    fc.update()
    ref = core.VolumeMorph(world_coords(src), world_coords(tgt), triangles(src.data), mode="surface")
    from bhelpers import evaluated_coords
    np.testing.assert_allclose(evaluated_coords(bpy, new, 6), ref(0.5), atol=2e-5)  # a key at t = 0.5
    np.testing.assert_allclose(evaluated_coords(bpy, new, 16), world_coords(tgt), atol=2e-5)


def test_point_cache_plays_by_t_in_factor_mode(bpy, capfd):
    src, tgt = twisted_pair(bpy, turns=0.25)
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Twist", mode='SURFACE', output='POINT_CACHE',
                                           frame_start=1, frame_end=9, t_min=-0.5, t_max=1.5) == {'FINISHED'}
    new = bpy.data.objects["Rest_ARAP_Twist"]
    mod = new.modifiers["ARAP Morph Cache"]
    assert mod.time_mode == 'FACTOR' and mod.play_mode == 'CUSTOM'
    (d,) = new.animation_data.drivers
    assert d.data_path == f'modifiers["{mod.name}"].eval_factor' and d.driver.is_simple_expression
    assert t_keys(new) == [(1.0, -0.5), (9.0, 1.5)]
    assert reported_deviation(capfd) < 1e-2
    ref = core.VolumeMorph(world_coords(src), world_coords(tgt), triangles(src.data), mode="surface")
    for t in (-0.5, 0.0, 0.25, 1.0, 1.5):  # cache samples at every 0.25
        np.testing.assert_allclose(shown_at_t(bpy, new, t), ref(t), atol=2e-5, err_msg=f"t = {t}")
    # between samples: the linear blend of the two neighbouring samples
    np.testing.assert_allclose(shown_at_t(bpy, new, 0.1), 0.6 * ref(0.0) + 0.4 * ref(0.25), atol=2e-5)


def test_saved_and_reloaded_the_drivers_are_simple_and_play(bpy, tmp_path):
    """Simple expressions are evaluated without Python, so they also run where Python auto-run is off
    (render farms). (The bpy module always allows Python drivers, so that part cannot be reproduced
    here: the drivers' is_simple_expression is what is checked.)"""
    src, tgt = twisted_pair(bpy, turns=0.25)
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Twist", mode='SURFACE', frame_start=1,
                                           frame_end=5, inbetweens=3) == {'FINISHED'}
    path = tmp_path / "morph.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    try:
        bpy.ops.wm.open_mainfile(filepath=str(path))
        from bhelpers import evaluated_coords
        src, tgt, new = (bpy.data.objects[n] for n in ("Rest", "Twist", "Rest_ARAP_Twist"))
        drivers = new.data.shape_keys.animation_data.drivers
        assert len(drivers) == 3 and all(d.driver.is_simple_expression and d.driver.is_valid for d in drivers)
        ref = core.VolumeMorph(world_coords(src), world_coords(tgt), triangles(src.data), mode="surface")
        np.testing.assert_allclose(evaluated_coords(bpy, new, 3), ref(0.5), atol=2e-5)
        np.testing.assert_allclose(evaluated_coords(bpy, new, 5), world_coords(tgt), atol=2e-5)
    finally:
        bpy.ops.wm.read_homefile(use_empty=True)


def test_panel_shows_the_t_slider_of_the_active_result(bpy, blender):
    from test_morph_meshes import _Layout
    twisted_pair(bpy, turns=0.1)
    assert bpy.ops.arap_morph.morph_meshes(source="Rest", target="Twist", mode='SURFACE', frame_start=1,
                                           frame_end=5) == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    log = []
    panel = type("P", (), {"layout": _Layout(bpy, log)})()
    with bpy.context.temp_override(active_object=new, selected_objects=[new]):
        bpy.types.ARAP_MORPH_PT_main.draw(panel, bpy.context)
    assert ("prop", f'["{T}"]') in log and ("label", "Morph: Rest_ARAP_Twist") in log
    assert math.isclose(new.id_properties_ui(T).as_dict()["soft_max"], 1.0)
