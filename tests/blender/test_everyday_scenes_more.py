"""A second round of everyday scenes through the installed extension: what the sidebar says before
the button is pressed, messages of the numerics with the objects named, and scenes not tried in
test_everyday_scenes.py. Results are checked numerically against what Blender shows."""
import sys

import numpy as np
import pytest
from bhelpers import mesh_object, snapshot, tube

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
