"""The batch script on outputs a user may give: folders with spaces and non-ASCII names, an output
folder that cannot be made; a refused or failed run never replaces a good earlier file."""

import numpy as np
import pytest
from bhelpers import evaluated_coords, run_batch, tube

core = pytest.importorskip("core")


@pytest.fixture
def objs(tmp_path):
    v, f = tube()
    tris = np.array([(q[0], q[i], q[i + 1]) for q in f for i in range(1, len(q) - 1)])
    core.write_obj(tmp_path / "rest.obj", v, tris)
    core.write_obj(tmp_path / "pose.obj", v * [1.0, 1.0, 1.3] + [0.5, 0, 0], tris)
    return tmp_path


def test_outputs_in_a_folder_with_spaces_and_unicode_play_back(blender, bpy, objs):
    from core.io.cache_formats import read_pc2
    folder = objs / "shots and takes" / "Überblendung ✓"
    res = run_batch(blender, "--obj", "rest.obj", "pose.obj", "--output-blend", folder / "take ö 1.blend", "--pc2",
              folder / "take ö 1.pc2", "--frames", 1, 6, "--mode", "surface", cwd=objs)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in folder.iterdir()) == ["take ö 1.blend", "take ö 1.pc2"]
    cache = read_pc2(folder / "take ö 1.pc2")
    bpy.ops.wm.open_mainfile(filepath=str(folder / "take ö 1.blend"))
    new = bpy.data.objects["rest_ARAP_pose_target"]
    assert new.modifiers[0].filepath == "//take ö 1.pc2"
    for frame in (1, 4, 6):
        np.testing.assert_allclose(evaluated_coords(bpy, new, frame), cache.frames[frame - 1], atol=1e-6)


def test_an_output_folder_that_cannot_be_made_is_refused_before_any_work(blender, objs):
    (objs / "notes").write_text("a file where the output folder should be")
    good = objs / "good.blend"
    good.write_bytes(b"BLENDER-v500 an earlier good result")
    res = run_batch(blender, "--obj", "rest.obj", "pose.obj", "--output-blend", good, "--pc2", "notes/takes/x.pc2",
              "--mode", "surface", cwd=objs)
    assert res.returncode == 2, res.stderr
    assert f"--pc2 notes/takes/x.pc2: '{objs / 'notes'}' is a file, not a folder" in res.stderr
    assert "Traceback" not in res.stderr and "ARAP Morph from" not in res.stdout  # nothing was started
    assert good.read_bytes() == b"BLENDER-v500 an earlier good result"
    assert sorted(p.name for p in objs.iterdir()) == ["good.blend", "notes", "pose.obj", "rest.obj"]


def test_a_tiny_max_edge_is_a_bad_argument(blender, objs):
    res = run_batch(blender, "--obj", "rest.obj", "pose.obj", "--pc2", "x.pc2", "--max-edge", "1e-9", cwd=objs)
    assert res.returncode == 2 and "--max-edge: 0 (automatic) or 0.002 to 1 (relative to the shape size), got 1e-09" \
        in res.stderr


def test_a_scripted_list_of_pairs_with_a_bad_name_in_the_middle(blender, bpy, objs):
    """A shell loop over three pairs of one .blend, the middle one misspelt: the good runs write their
    outputs, the bad one exits 2 naming the object and leaves its earlier good output as it was."""
    from bhelpers import mesh_object
    v, f = tube()
    for name, scale in (("Rest", 1.0), ("PoseA", 1.2), ("PoseB", 1.4), ("PoseC", 0.8)):
        mesh_object(bpy, name, v * [1.0, 1.0, scale], f)
    bpy.ops.wm.save_as_mainfile(filepath=str(objs / "shots.blend"))
    earlier = objs / "out" / "PoseB.pc2"
    earlier.parent.mkdir()
    earlier.write_bytes(b"POINTCACHE2\0 a good earlier take")
    codes = []
    for target in ("PoseA", "PoseBB", "PoseC"):
        out = objs / "out" / ("PoseB.pc2" if target == "PoseBB" else f"{target}.pc2")  # the typo's take
        res = run_batch(blender, "--blend", "shots.blend", "--objects", "Rest", target, "--pc2", out, "--frames", 1, 4,
                  "--mode", "surface", cwd=objs)
        codes.append(res.returncode)
        if target == "PoseBB":
            assert "shots.blend has no object named 'PoseBB' (objects: PoseA, PoseB, PoseC, Rest)" in res.stderr
    assert codes == [0, 2, 0]
    assert earlier.read_bytes() == b"POINTCACHE2\0 a good earlier take"
    assert sorted(p.name for p in (objs / "out").iterdir()) == ["PoseA.pc2", "PoseB.pc2", "PoseC.pc2"]
