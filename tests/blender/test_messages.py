"""Messages read well and name what the UI shows: articles, a hint for text objects, UI setting
names instead of Python arguments, and a result in a hidden collection is reported as such."""
import re

import pytest
from bhelpers import snapshot


def refused(bpy, op, **kw):
    before = snapshot(bpy)
    with pytest.raises(RuntimeError) as info:
        op(**kw)
    assert snapshot(bpy) == before
    return str(info.value)


def test_wrong_object_types_read_well(bpy, pair):
    empty = bpy.data.objects.new("Nothing", None)
    bpy.context.scene.collection.objects.link(empty)
    arm = bpy.data.objects.new("Rig", bpy.data.armatures.new("Rig"))
    bpy.context.scene.collection.objects.link(arm)
    messages = [refused(bpy, bpy.ops.arap_morph.morph_meshes, source="A", target="Nothing"),
                refused(bpy, bpy.ops.arap_morph.morph_meshes, source="Rig", target="B"),
                refused(bpy, bpy.ops.arap_morph.morph_curves, source="A", target="B")]
    assert "The target 'Nothing' is an empty object, not a mesh" in messages[0]
    assert "The source 'Rig' is an armature object, not a mesh" in messages[1]
    assert "The source 'A' is a mesh object, not a curve; use Morph Meshes for two meshes" in messages[2]
    for m in messages:
        assert not re.search(r"\ba [aeiou]", m) and "meshe " not in m


def test_text_objects_given_to_morph_meshes_get_a_hint(bpy, pair):
    text = bpy.data.objects.new("Title", bpy.data.curves.new("Title", 'FONT'))
    bpy.context.scene.collection.objects.link(text)
    msg = refused(bpy, bpy.ops.arap_morph.morph_meshes, source="A", target="Title")
    assert ("The target 'Title' is a text object, not a mesh; use Morph Curves for two text objects, "
            "or convert it with Object ▸ Convert ▸ Mesh") in msg
    assert "font" not in msg


@pytest.mark.parametrize("how, expected", [
    ("exclude", "which is excluded from the view layer"),
    ("hide", "which is hidden (eye icon in the Outliner)"),
    ("disable", "which is disabled in viewports"),
])
def test_result_in_a_hidden_collection_is_reported(bpy, capfd, how, expected):
    from bhelpers import mesh_object, tube
    coll = bpy.data.collections.new("Props")
    bpy.context.scene.collection.children.link(coll)
    v, f = tube(rings=4, segments=8)
    a = mesh_object(bpy, "A", v, f)
    b = mesh_object(bpy, "B", v * [1.0, 1.0, 1.3], f, location=(2, 0, 0))
    for ob in (a, b):
        bpy.context.scene.collection.objects.unlink(ob)
        coll.objects.link(ob)
    lc = bpy.context.view_layer.layer_collection.children["Props"]
    if how == "exclude":
        lc.exclude = True
    elif how == "hide":
        lc.hide_viewport = True
    else:
        coll.hide_viewport = True
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', frame_start=1,
                                           frame_end=3) == {'FINISHED'}
    out = capfd.readouterr().out
    assert f"The result 'A_ARAP_B' was created in collection 'Props', {expected}" in out
    assert "show that collection in the Outliner to see it" in out


def test_visible_result_has_no_visibility_warning(bpy, pair, capfd):
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', frame_start=1,
                                           frame_end=3) == {'FINISHED'}
    assert "The result" not in capfd.readouterr().out
