"""Morph what the viewport shows: unapplied deforming modifiers, active shape keys, posed armatures,
object transforms and parenting are part of the two shapes, and the result does not apply them again.
A Subdivision Surface on both is kept and the morph runs on the cages; a topology-changing modifier on
one side only is an error naming it."""
import math

import numpy as np
import pytest
from bhelpers import evaluated_coords, mesh_object, select, shown_mesh, snapshot, triangles, tube

core = pytest.importorskip("core")


def shown_world(bpy, obj, frame):
    """World coordinates of what the viewport shows of ``obj`` at ``frame``."""
    co = evaluated_coords(bpy, obj, frame)
    m = np.array(obj.matrix_world)
    return co @ m[:3, :3].T + m[:3, 3]


def diagonal(co):
    return float(np.linalg.norm(np.ptp(co, axis=0)))


def shown_triangles(bpy, obj):
    with shown_mesh(bpy, obj) as me:
        return triangles(me)


def assert_ends_match(bpy, new, src, tgt, fs, fe, tol=1e-5):
    """First frame = the source as shown, last = the target as shown, within tol x the diagonal."""
    a, b = shown_world(bpy, src, fs), shown_world(bpy, tgt, fs)
    first, last = shown_world(bpy, new, fs), shown_world(bpy, new, fe)
    assert np.abs(first - a).max() <= tol * diagonal(a), np.abs(first - a).max()
    assert np.abs(last - b).max() <= tol * diagonal(b), np.abs(last - b).max()
    return a, b


def bend(obj, angle, axis='X'):
    mod = obj.modifiers.new("Bend", 'SIMPLE_DEFORM')
    mod.deform_method, mod.deform_axis, mod.angle = 'BEND', axis, angle
    return mod


def test_target_with_unapplied_simple_deform_and_lattice(bpy):
    v, f = tube()
    src = mesh_object(bpy, "Straight", v, f)
    tgt = mesh_object(bpy, "Bent", v, f, location=(3, 0, 0))
    tgt.rotation_euler = (0, 0, math.radians(30))
    tgt.scale = (1.2, 1.2, 1.2)
    bend(tgt, math.radians(100))
    lat = bpy.data.objects.new("Lattice", bpy.data.lattices.new("Lattice"))
    bpy.context.scene.collection.objects.link(lat)
    lat.location, lat.scale = (0, 0, 1.5), (2, 2, 2)
    bpy.context.view_layer.update()
    lat.data.points[0].co_deform = (-1.2, -1.2, -0.5)
    mod = tgt.modifiers.new("Lattice", 'LATTICE')
    mod.object = lat
    before = snapshot(bpy)
    assert bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1,
                                           frame_end=5, inbetweens=5) == {'FINISHED'}
    new = bpy.data.objects["Straight_ARAP_Bent"]
    for name in ("Straight", "Bent"):
        assert snapshot(bpy)[name] == before[name]
    assert len(new.modifiers) == 0
    a, b = assert_ends_match(bpy, new, src, tgt, 1, 5)
    assert np.abs(shown_world(bpy, tgt, 1) - (np.array(tgt.matrix_world)[:3, :3] @ v.T).T
                  - np.array(tgt.matrix_world)[:3, 3]).max() > 0.3  # the modifiers really deform it
    ref = core.VolumeMorph(a, b, triangles(src.data), mode="surface")
    np.testing.assert_allclose(shown_world(bpy, new, 3), ref(0.5), atol=2e-5)


def test_active_shape_keys_on_both(bpy):
    v, f = tube()
    src = mesh_object(bpy, "Keyed", v, f)
    tgt = mesh_object(bpy, "KeyedToo", v, f, location=(0, 3, 0))
    for ob, push, value in ((src, [0.4, 0.0, 0.0], 0.7), (tgt, [0.0, 0.0, 0.8], 1.0)):
        ob.shape_key_add(name="Basis", from_mix=False)
        kb = ob.shape_key_add(name="Sculpt", from_mix=False)
        kb.data.foreach_set("co", (v + push * (v[:, 2:3] > 0)).astype(np.float32).ravel())
        kb.value = value
        ob.active_shape_key_index = 1
    assert bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1,
                                           frame_end=5, inbetweens=5) == {'FINISHED'}
    new = bpy.data.objects["Keyed_ARAP_KeyedToo"]
    assert [k.name for k in new.data.shape_keys.key_blocks][0] == "Basis"
    assert "Sculpt" not in new.data.shape_keys.key_blocks  # the source's keys are in the morph, not copied
    assert_ends_match(bpy, new, src, tgt, 1, 5)
    # the base mesh differs from what is shown, so the old behaviour (base meshes) would fail here
    assert np.abs(shown_world(bpy, src, 1) - v).max() > 0.2


def rigged_tube(bpy, name, angle, location=(0, 0, 0)):
    """A tube parented to a transformed armature whose upper bone is posed by ``angle``."""
    v, f = tube()
    arm = bpy.data.armatures.new(name + "Rig")
    rig = bpy.data.objects.new(name + "Rig", arm)
    bpy.context.scene.collection.objects.link(rig)
    rig.location, rig.rotation_euler = location, (0, 0, math.radians(20))
    select(bpy, [rig], rig)
    with bpy.context.temp_override(active_object=rig, object=rig):
        bpy.ops.object.mode_set(mode='EDIT')
        lower = arm.edit_bones.new("Lower")
        lower.head, lower.tail = (0, 0, -2), (0, 0, 0)
        upper = arm.edit_bones.new("Upper")
        upper.head, upper.tail, upper.parent = (0, 0, 0), (0, 0, 2), lower
        bpy.ops.object.mode_set(mode='OBJECT')
    ob = mesh_object(bpy, name, v, f)
    ob.parent = rig
    for bone in ("Lower", "Upper"):
        group = ob.vertex_groups.new(name=bone)
        up = v[:, 2] > 0
        idx = np.flatnonzero(up if bone == "Upper" else ~up)
        group.add([int(i) for i in idx], 1.0, 'REPLACE')
    ob.modifiers.new("Armature", 'ARMATURE').object = rig
    pb = rig.pose.bones["Upper"]
    pb.rotation_mode = 'XYZ'
    pb.rotation_euler = (angle, 0, 0)
    bpy.context.view_layer.update()
    return ob, rig


def test_posed_armature_is_not_applied_twice(bpy):
    src, rig = rigged_tube(bpy, "Arm", math.radians(60))
    v, f = tube()
    tgt = mesh_object(bpy, "Pose", v, f, location=(4, 0, 0))
    bend(tgt, math.radians(-90))
    assert bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1,
                                           frame_end=4, inbetweens=4) == {'FINISHED'}
    new = bpy.data.objects["Arm_ARAP_Pose"]
    assert new.parent == rig and [m.type for m in new.modifiers] == []
    a, _ = assert_ends_match(bpy, new, src, tgt, 1, 4)
    # the pose matters: without it the source would look different
    assert np.abs(a - (v @ np.array(src.matrix_world)[:3, :3].T + np.array(src.matrix_world)[:3, 3])).max() > 0.5


def subdivided(obj, levels=1):
    mod = obj.modifiers.new("Subdivision", 'SUBSURF')
    mod.levels = levels
    return mod


def test_subdivision_on_both_is_kept_and_the_morph_runs_on_the_cages(bpy):
    v, f = tube(rings=5, segments=8)
    src = mesh_object(bpy, "Cage", v, f)
    tgt = mesh_object(bpy, "CageBent", v, f, location=(3, 0, 0))
    bend(tgt, math.radians(90))
    subdivided(src)
    subdivided(tgt)
    assert bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1,
                                           frame_end=3, inbetweens=3) == {'FINISHED'}
    new = bpy.data.objects["Cage_ARAP_CageBent"]
    assert [m.type for m in new.modifiers] == ['SUBSURF'] and new.modifiers[0].levels == 1
    assert len(new.data.vertices) == len(v)  # the cage
    assert len(evaluated_coords(bpy, new, 1)) > len(v)
    assert_ends_match(bpy, new, src, tgt, 1, 3)


def test_topology_modifier_on_one_side_names_it_in_the_panel_and_the_operator(bpy, blender):
    import sys
    panels = sys.modules[blender.module.__name__ + ".arap_morph_addon.panels"]
    v, f = tube(rings=5, segments=8)
    src = mesh_object(bpy, "Plain", v, f)
    tgt = mesh_object(bpy, "Smooth", v, f, location=(3, 0, 0))
    subdivided(tgt)
    want = r"target 'Smooth' shows \d+ vertices.*'Subdivision' modifier \(Subdivision Surface\).*Viewport Shapes"
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        ok, _, _, msg = panels.selection_status(bpy.context, 'MESH', 'WORLD', evaluated=True)
    assert not ok and "'Subdivision' modifier (Subdivision Surface)" in msg
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=want):
        bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1, frame_end=3)
    assert snapshot(bpy) == before
    # different subdivision levels are not "the same modifiers": also refused, naming it
    subdivided(src, levels=2)
    with pytest.raises(RuntimeError, match="'Subdivision' modifier"):
        bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1, frame_end=3)
    # the base meshes can still be morphed; the result keeps the source's modifiers then
    assert bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1,
                                           frame_end=3, use_evaluated=False) == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    assert [m.type for m in new.modifiers] == ['SUBSURF'] and new.modifiers[0].levels == 2


def test_base_mesh_option_keeps_the_old_behaviour(bpy):
    v, f = tube()
    src = mesh_object(bpy, "Src", v, f)
    bend(src, math.radians(60))
    tgt = mesh_object(bpy, "Tgt", v * [1, 1, 1.5], f, location=(0, 3, 0))
    assert bpy.ops.arap_morph.morph_meshes(source="Src", target="Tgt", mode='SURFACE', frame_start=1, frame_end=3,
                                           use_evaluated=False) == {'FINISHED'}
    new = bpy.data.objects["Src_ARAP_Tgt"]
    assert [m.type for m in new.modifiers] == ['SIMPLE_DEFORM']
    np.testing.assert_allclose(new.data.vertices[0].co, v[0], atol=1e-6)
    # the morph ran on the base meshes: the last key is the target's base mesh (world), not bent
    last = new.data.shape_keys.key_blocks[-1]
    co = np.empty(3 * len(v), dtype=np.float32)
    last.data.foreach_get("co", co)
    np.testing.assert_allclose(co.reshape(-1, 3), v * [1, 1, 1.5] + np.array(tgt.location), atol=2e-5)
