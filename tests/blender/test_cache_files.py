"""Point caches are never lost: each bake owns its file (a unique id on the object and in the file
name), another .blend's cache in the shared cache folder is never overwritten, and saving an
unsaved .blend moves its caches next to it (relinked as //<name>)."""
import os

import numpy as np
from bhelpers import evaluated_coords

KW = dict(source="A", target="B", mode='SURFACE', output='POINT_CACHE', frame_start=1, frame_end=5)


def cache_of(bpy, obj):
    return bpy.path.abspath(obj.modifiers[0].filepath)


def test_unsaved_file_says_where_the_cache_went(bpy, blender, pair, capfd):
    capfd.readouterr()
    assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
    new = bpy.data.objects["A_ARAP_B"]
    path = cache_of(bpy, new)
    assert os.path.dirname(path) == str(blender.cache_dir)
    assert os.path.basename(path) == f"A_ARAP_B_{new['arap_morph_cache']['id']}.pc2"
    out = capfd.readouterr().out
    assert f"written to {path} (the .blend is unsaved, so it is in the cache folder for now" in out


def test_another_files_cache_in_the_shared_folder_is_never_overwritten(bpy, blender):
    """Two unsaved files with the same object names bake into the same cache folder: the first
    file's cache stays byte-identical (it used to be reused as 'free' once nothing played it)."""
    from bhelpers import mesh_object, tube
    v, f = tube(rings=4, segments=8)

    def bake(stretch):
        mesh_object(bpy, "A", v, f)
        mesh_object(bpy, "B", v * [1.0, 1.0, stretch], f, location=(2, 0, 0))
        assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
        return cache_of(bpy, bpy.data.objects["A_ARAP_B"])
    first = bake(1.3)
    first_bytes = open(first, "rb").read()
    bpy.ops.wm.read_homefile(use_empty=True)  # another (unsaved) file, the same names
    second = bake(1.6)
    assert second != first and open(first, "rb").read() == first_bytes
    assert open(second, "rb").read() != first_bytes


def test_saving_moves_the_cache_next_to_the_blend(bpy, blender, pair, tmp_path):
    assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
    new = bpy.data.objects["A_ARAP_B"]
    in_folder = cache_of(bpy, new)
    name = os.path.basename(in_folder)
    expected = evaluated_coords(bpy, new, 3)
    blend = tmp_path / "shot" / "shot.blend"
    blend.parent.mkdir()
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    assert new.modifiers[0].filepath == "//" + name
    assert (blend.parent / name).is_file() and not os.path.exists(in_folder)
    np.testing.assert_allclose(evaluated_coords(bpy, new, 3), expected, atol=1e-6)
    # the saved file plays it after reopening
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    again = bpy.data.objects["A_ARAP_B"]
    assert again.modifiers[0].filepath == "//" + name
    np.testing.assert_allclose(evaluated_coords(bpy, again, 3), expected, atol=1e-6)
    # a later bake in the saved file goes next to it directly, nothing lands in the cache folder
    before = sorted(os.listdir(blender.cache_dir))
    assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
    assert os.path.dirname(cache_of(bpy, bpy.context.view_layer.objects.active)) == str(blend.parent)
    assert sorted(os.listdir(blender.cache_dir)) == before


def test_save_copy_keeps_the_open_file_playing_its_cache(bpy, blender, pair, tmp_path):
    assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
    new = bpy.data.objects["A_ARAP_B"]
    in_folder = cache_of(bpy, new)
    copy = tmp_path / "copy.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(copy), copy=True)
    assert bpy.data.filepath == ""  # still the unsaved file
    assert cache_of(bpy, new) == in_folder and os.path.isfile(in_folder)
    assert (tmp_path / os.path.basename(in_folder)).is_file()  # the copy plays its own file
    bpy.ops.wm.open_mainfile(filepath=str(copy))
    assert bpy.data.objects["A_ARAP_B"].modifiers[0].filepath == "//" + os.path.basename(in_folder)


def test_an_existing_file_next_to_the_blend_is_not_replaced(bpy, blender, pair, tmp_path):
    assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
    new = bpy.data.objects["A_ARAP_B"]
    name = os.path.basename(cache_of(bpy, new))
    squatter = tmp_path / name
    squatter.write_bytes(b"not ours")
    bpy.ops.wm.save_as_mainfile(filepath=str(tmp_path / "shot.blend"))
    assert squatter.read_bytes() == b"not ours"
    stem = os.path.splitext(name)[0]
    assert new.modifiers[0].filepath == f"//{stem}_001.pc2" and (tmp_path / f"{stem}_001.pc2").is_file()


def test_a_file_that_an_object_plays_is_never_rewritten(bpy, blender, pair):
    """Even with the run's own id (the redo panel), a file that an object of this .blend plays is
    kept: the run takes a new id."""
    assert bpy.ops.arap_morph.morph_meshes(**KW) == {'FINISHED'}
    hero = bpy.data.objects["A_ARAP_B"]
    hero.name = "Hero"  # frees the name, so the repeated run would pick the same file name
    cache_id, path = hero["arap_morph_cache"]["id"], cache_of(bpy, hero)
    played = open(path, "rb").read()
    assert bpy.ops.arap_morph.morph_meshes(cache_id=cache_id, **KW) == {'FINISHED'}
    new = bpy.data.objects["A_ARAP_B"]
    assert new["arap_morph_cache"]["id"] != cache_id and cache_of(bpy, new) != path
    assert open(path, "rb").read() == played
