"""Morph Shape Keys: the ARAP path between two shape keys of one object, as in-between shape keys of
that object (relative to the source key) driven by one control; callable by object and key names,
from the Shape Keys menu, re-runnable and removable."""
import math
import sys

import numpy as np
import pytest
from bhelpers import evaluated_coords, mesh_object, select, shown_coords, snapshot, triangles, tube

core = pytest.importorskip("core")


def bent(v, angle):
    """The tube bent about the y axis by ``angle`` over its length (a sculpted pose)."""
    r = 4.0 / angle
    theta = v[:, 2] / 4.0 * angle
    x = r - (r - v[:, 0]) * np.cos(theta)
    z = (r - v[:, 0]) * np.sin(theta)
    return np.column_stack([x, v[:, 1], z])


def keyed_tube(bpy, name="Arm", angle=math.radians(150)):
    v, f = tube()
    ob = mesh_object(bpy, name, v, f)
    ob.location = (1, 2, 3)
    ob.shape_key_add(name="Basis", from_mix=False)
    kb = ob.shape_key_add(name="Bend", from_mix=False)
    kb.data.foreach_set("co", bent(v, angle).astype(np.float32).ravel())
    kb.value = 0.0
    ob.active_shape_key_index = 1
    return ob, v, bent(v, angle)


def key_names(ob):
    return [k.name for k in ob.data.shape_keys.key_blocks]


def test_inbetweens_relative_to_the_source_key_driven_by_one_control(bpy):
    ob, basis, pose = keyed_tube(bpy)
    before = key_names(ob)
    res = bpy.ops.arap_morph.morph_shape_keys(object="Arm", source_key="Basis", target_key="Bend", mode='SURFACE',
                                              frame_start=1, frame_end=21)
    assert res == {'FINISHED'}
    names = key_names(ob)
    assert names[:2] == before
    new = [n for n in names[2:]]
    assert new and all(n.startswith("ARAP Basis>Bend ") for n in new) and len(new) <= 48
    blocks = ob.data.shape_keys.key_blocks
    assert all(blocks[n].relative_key == blocks["Basis"] for n in new)
    # the user's keys are unchanged
    np.testing.assert_allclose(coords_of(blocks["Bend"]), pose, atol=1e-6)
    np.testing.assert_allclose(coords_of(blocks["Basis"]), basis, atol=1e-6)
    assert blocks["Bend"].value == 0.0
    # one control on the object, keyed over the range; simple drivers only
    control = '["ARAP Basis>Bend"]'
    assert "ARAP Basis>Bend" in ob
    drivers = ob.data.shape_keys.animation_data.drivers
    assert len(drivers) == len(new)
    assert all(d.driver.is_simple_expression and d.driver.variables[0].targets[0].data_path == control
               for d in drivers)
    diag = float(np.linalg.norm(np.ptp(basis, axis=0)))
    # ends: the source key and the target key, within 1e-5 of the diagonal
    assert np.abs(evaluated_coords(bpy, ob, 1) - basis).max() <= 1e-5 * diag
    assert np.abs(evaluated_coords(bpy, ob, 21) - pose).max() <= 1e-5 * diag
    # in between: the ARAP path (not the linear blend of the two keys)
    ref = core.VolumeMorph(basis, pose, triangles(ob.data), mode="surface")
    mid = evaluated_coords(bpy, ob, 11)
    assert np.linalg.norm(mid - ref(0.5), axis=1).max() <= 1.5e-3 * diag
    assert np.linalg.norm(mid - 0.5 * (basis + pose), axis=1).max() > 0.02 * diag
    # at a key's own t that key alone plays: an inner key is fitted to the path (moved off the exact
    # shape there by about half the chord's sag), so it is within the default Max Deviation (0.1%)
    record = ob["arap_morph_shape_keys"]["ARAP Basis>Bend"]
    assert list(record["keys"]) == new
    middle = len(new) // 2
    t = list(record["ts"])[middle]
    ob.animation_data.action = None
    ob["ARAP Basis>Bend"] = t
    ob.update_tag()
    bpy.context.view_layer.update()
    shown = evaluated_coords_now(bpy, ob)
    np.testing.assert_allclose(shown, coords_of(blocks[new[middle]]), atol=1e-6 * diag)
    assert np.linalg.norm(shown - ref(t), axis=1).max() <= 1e-3 * diag + 2e-5


def coords_of(kb):
    co = np.empty(3 * len(kb.data), dtype=np.float32)
    kb.data.foreach_get("co", co)
    return co.reshape(-1, 3).astype(np.float64)


def evaluated_coords_now(bpy, ob):
    return shown_coords(bpy, ob)


def test_defaults_rerun_and_remove(bpy):
    ob, basis, pose = keyed_tube(bpy)
    select(bpy, [ob], ob)
    with bpy.context.temp_override(active_object=ob, object=ob):
        # defaults: the active object, its active key as the target, that key's reference as the source
        assert bpy.ops.arap_morph.morph_shape_keys(mode='SURFACE', frame_start=1, frame_end=5,
                                                   inbetweens=4) == {'FINISHED'}
    first = key_names(ob)
    assert len(first) == 2 + 3  # t = 0 is Basis itself
    # a re-run replaces its own in-betweens instead of adding more
    assert bpy.ops.arap_morph.morph_shape_keys(object="Arm", mode='SURFACE', target_key="Bend", frame_start=1,
                                               frame_end=5, inbetweens=3) == {'FINISHED'}
    assert len(key_names(ob)) == 2 + 2
    assert bpy.ops.arap_morph.remove_shape_key_morph(object="Arm") == {'FINISHED'}
    assert key_names(ob) == ["Basis", "Bend"]
    assert "ARAP Basis>Bend" not in ob and "arap_morph_shape_keys" not in ob
    assert not ob.data.shape_keys.animation_data or len(ob.data.shape_keys.animation_data.drivers) == 0
    np.testing.assert_allclose(evaluated_coords(bpy, ob, 3), basis, atol=1e-6)


@pytest.mark.parametrize("kw, match", [
    (dict(object="Nope"), "No object named 'Nope'"),
    (dict(object="Arm", target_key="Smile"), r"no shape key named 'Smile' \(the target key\); it has 'Basis', 'Bend'"),
    (dict(object="Arm", source_key="Bend", target_key="Bend"), "same shape key 'Bend'"),
    (dict(object="Plain"), "'Plain' needs at least two shape keys"),
    (dict(object="Arm", active=0), "active shape key of 'Arm' is its reference key 'Basis'"),
])
def test_errors_name_what_is_missing(bpy, kw, match):
    ob, _, _ = keyed_tube(bpy)
    ob.active_shape_key_index = kw.pop("active", 1)
    mesh_object(bpy, "Plain", *tube(rings=3, segments=6))
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match):
        bpy.ops.arap_morph.morph_shape_keys(mode='SURFACE', frame_start=1, frame_end=5, **kw)
    assert snapshot(bpy) == before


def test_a_failure_while_writing_keys_leaves_the_object_as_it_was(bpy, blender, monkeypatch):
    ob, _, _ = keyed_tube(bpy)
    bake = sys.modules[blender.module.__name__ + ".operators.bake"]
    calls = []

    def broken(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise RuntimeError("driver failed")
        return real(*a, **k)
    real = bake.drive
    monkeypatch.setattr(bake, "drive", broken)
    with pytest.raises(RuntimeError, match="driver failed"):
        bpy.ops.arap_morph.morph_shape_keys(object="Arm", mode='SURFACE', frame_start=1, frame_end=5, inbetweens=4)
    assert key_names(ob) == ["Basis", "Bend"] and "arap_morph_shape_keys" not in ob and "ARAP Basis>Bend" not in ob


def test_shape_keys_menu_and_panel(bpy, blender):
    menus = sys.modules[blender.module.__name__ + ".arap_morph_addon.menus"]
    assert menus.draw_shape_key_menu in bpy.types.MESH_MT_shape_key_context_menu._dyn_ui_initialize()
    from test_morph_meshes import _Layout
    ob, _, _ = keyed_tube(bpy)
    assert bpy.ops.arap_morph.morph_shape_keys(object="Arm", mode='SURFACE', frame_start=1, frame_end=5,
                                               inbetweens=3) == {'FINISHED'}
    log = []
    panel = type("P", (), {"layout": _Layout(bpy, log)})()
    with bpy.context.temp_override(active_object=ob, selected_objects=[ob]):
        bpy.types.ARAP_MORPH_PT_main.draw(panel, bpy.context)
    assert ("prop", '["ARAP Basis>Bend"]') in log
    assert ("set", "arap_morph.morph_shape_keys", "object", "Arm") in log
