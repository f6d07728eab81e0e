"""The batch script end to end on OBJ files (python scripts/arap_morph_batch.py ... with the bpy module),
using the built extension installed by the session fixture."""

import numpy as np
import pytest
from bhelpers import evaluated_coords, run_batch, tube

core = pytest.importorskip("core")


def _triangulated(faces):
    out = []
    for q in faces:
        out += [(q[0], q[i], q[i + 1]) for i in range(1, len(q) - 1)]
    return np.array(out)


@pytest.fixture
def obj_pair(tmp_path):
    v, f = tube()
    ang = 0.6 * v[:, 2]
    w = v.copy()
    w[:, 0] = v[:, 0] * np.cos(ang) - v[:, 1] * np.sin(ang)
    w[:, 1] = v[:, 0] * np.sin(ang) + v[:, 1] * np.cos(ang)
    tris = _triangulated(f)
    core.write_obj(tmp_path / "rest.obj", v, tris)
    core.write_obj(tmp_path / "twist.obj", w + [0.5, 0, 0], tris)
    v2, f2 = tube(rings=5)
    core.write_obj(tmp_path / "other.obj", v2, _triangulated(f2))
    return tmp_path


def test_batch_obj_to_blend_and_pc2(blender, bpy, obj_pair):
    from core.io.cache_formats import read_pc2
    d = obj_pair
    res = run_batch(blender, "--obj", "rest.obj", "twist.obj", "--output-blend", "out/morph.blend", "--pc2",
              "out/morph.pc2", "--frames", 1, 12, "--mode", "surface", cwd=d)
    assert res.returncode == 0, res.stderr
    assert "ARAP Morph from bl_ext.user_default.arap_morph" in res.stdout  # the installed extension
    assert "object 'rest_ARAP_twist_target'" in res.stdout
    cache = read_pc2(d / "out" / "morph.pc2")
    assert cache.frame_count == 12 and cache.start == 1.0 and cache.vertex_count == 110
    assert not (d / "out" / "morph.blend1").exists()
    # the written .blend plays the cache through a Mesh Cache modifier (relative path)
    bpy.ops.wm.open_mainfile(filepath=str(d / "out" / "morph.blend"))
    new = bpy.data.objects["rest_ARAP_twist_target"]
    mod = new.modifiers[0]
    assert mod.type == 'MESH_CACHE' and mod.filepath == "//morph.pc2"
    for frame in (1, 6, 12):
        np.testing.assert_allclose(evaluated_coords(bpy, new, frame), cache.frames[frame - 1], atol=1e-6)
    # frames 1 and 12 are the two OBJ shapes (as imported: Y-up converted to Z-up)
    src, tgt = bpy.data.objects["rest"], bpy.data.objects["twist_target"]
    np.testing.assert_allclose(cache.frames[0], np.array([v.co for v in src.data.vertices]), atol=1e-5)
    m = np.linalg.inv(np.array(src.matrix_world)) @ np.array(tgt.matrix_world)
    tco = np.array([v.co for v in tgt.data.vertices]) @ m[:3, :3].T + m[:3, 3]
    np.testing.assert_allclose(cache.frames[-1], tco, atol=1e-5)


def test_batch_shape_keys_blend(blender, bpy, obj_pair):
    d = obj_pair
    res = run_batch(blender, "--obj", "rest.obj", "twist.obj", "--output-blend", "keys.blend", "--frames", 1, 20,
              "--inbetweens", 5, "--method", "linear", cwd=d)
    assert res.returncode == 0, res.stderr
    assert "5 shape keys" in res.stdout
    bpy.ops.wm.open_mainfile(filepath=str(d / "keys.blend"))
    new = bpy.data.objects["rest_ARAP_twist_target"]
    assert len(new.data.shape_keys.key_blocks) == 6
    assert len(new.data.shape_keys.animation_data.drivers) == 5 and new.animation_data.action is not None


@pytest.mark.parametrize("args, code, message", [
    (("--obj", "rest.obj", "other.obj", "--pc2", "x.pc2", "--mode", "surface"), 1,
     "Topology differs: source 'rest' has 110 vertices, target 'other_target' has 62"),
    (("--obj", "rest.obj", "missing.obj", "--pc2", "x.pc2"), 2, "no such file: missing.obj"),
    (("--obj", "rest.obj", "twist.obj"), 2, "nothing to write"),
    (("--obj", "rest.obj", "twist.obj", "--pc2", "x.pc2", "--frames", 5, 5), 2, "must be after START"),
])
def test_batch_bad_input(blender, obj_pair, args, code, message):
    res = run_batch(blender, *args, cwd=obj_pair)
    assert res.returncode == code
    assert message in res.stderr
    assert not (obj_pair / "x.pc2").exists()


def test_batch_help(blender, obj_pair):
    res = run_batch(blender, "--help", cwd=obj_pair)
    assert res.returncode == 0 and "--output-blend" in res.stdout and "blender -b --python" in res.stdout


def test_batch_curves_from_blend(blender, bpy, tmp_path):
    from bhelpers import bezier_outline, blob, star
    bezier_outline(bpy, "Blob", blob())
    bezier_outline(bpy, "Star", star(), handles='VECTOR', resolution=2)
    scene_file = tmp_path / "curves.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene_file))
    bpy.ops.wm.read_homefile(use_empty=True)
    res = run_batch(blender, "--blend", scene_file, "--objects", "Blob", "Star", "--curves",
              "--frames", 1, 6, "--max-edge", 0.3,
              "--output-blend", tmp_path / "morphed.blend", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    bpy.ops.wm.open_mainfile(filepath=str(tmp_path / "morphed.blend"))
    new = bpy.data.objects["Blob_ARAP_Star"]
    assert 3 <= len(new.data.shape_keys.key_blocks) <= 1 + 48 and len(new.data.uv_layers) == 2
    assert "arap_morph_t" in new
    res = run_batch(blender, "--blend", scene_file, "--objects", "Blob", "Nope", "--pc2", "x.pc2", cwd=tmp_path)
    assert res.returncode == 2 and "has no object named 'Nope'" in res.stderr


def test_batch_unexpected_failure_is_a_message_and_exit_code(blender, obj_pair):
    """Under `blender -b` an uncaught traceback would end with exit code 0: every failure must be
    one line on stderr and a non-zero exit code."""
    bad = obj_pair / "broken.blend"
    bad.write_bytes(b"BLENDER-v500 this is not a real .blend file")
    res = run_batch(blender, "--blend", bad, "--objects", "A", "B", "--pc2", "x.pc2", cwd=obj_pair)
    assert res.returncode == 1, res.stderr
    assert "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("arap_morph_batch: error: ")
    res = run_batch(blender, "--obj", "rest.obj", "twist.obj", "--pc2", "x.pc2", "--inbetweens", "-3", cwd=obj_pair)
    assert res.returncode == 2 and "--inbetweens" in res.stderr


def test_batch_replaces_its_own_pc2_output(blender, obj_pair):
    """An explicit --pc2 output is replaced on a re-run (like --output-blend), atomically."""
    out = obj_pair / "again.pc2"
    out.write_bytes(b"old")
    res = run_batch(blender, "--obj", "rest.obj", "twist.obj", "--pc2", out, "--frames", 1, 3, "--mode", "surface",
              "--method", "linear", cwd=obj_pair)
    assert res.returncode == 0, res.stderr
    assert out.read_bytes()[:12] == b"POINTCACHE2\0"


def test_failed_run_leaves_existing_outputs_byte_identical(blender, obj_pair):
    """The morph fails (topology differs) after the .blend was first saved: both existing outputs
    are exactly as they were, and no partial file is left behind."""
    out = obj_pair / "out"
    out.mkdir()
    (out / "shot.blend").write_bytes(b"BLENDER-v500 the user's real scene")
    (out / "shot.pc2").write_bytes(b"POINTCACHE2\0 the user's real cache")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    res = run_batch(blender, "--obj", "rest.obj", "other.obj", "--output-blend", "out/shot.blend", "--pc2",
              "out/shot.pc2", "--mode", "surface", cwd=obj_pair)
    assert res.returncode == 1 and "Topology differs" in res.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_successful_run_leaves_no_partial_files(blender, obj_pair):
    for _ in range(2):  # the second run replaces the first run's outputs
        res = run_batch(blender, "--obj", "rest.obj", "twist.obj", "--output-blend", "res/m.blend",
                        "--pc2", "res/m.pc2", "--frames", 1, 3, "--mode", "surface", cwd=obj_pair)
        assert res.returncode == 0, res.stderr
        assert sorted(p.name for p in (obj_pair / "res").iterdir()) == ["m.blend", "m.pc2"]


@pytest.mark.parametrize("args, message", [
    (("--pc2", "out/a.blend"), "--pc2 out/a.blend: the file name must end with .pc2"),
    (("--output-blend", "out/a.pc2"), "--output-blend out/a.pc2: the file name must end with .blend"),
    (("--pc2", "rest.pc2", "--t-range", 0, "inf"), "--t-range: TMIN and TMAX must be finite numbers, got 0.0 inf"),
    (("--pc2", "rest.pc2", "--t-range", "nan", 1), "--t-range: TMIN and TMAX must be finite"),
    (("--pc2", "rest.pc2", "--t-range", 0.5, 0.5), "TMIN and TMAX are equal"),
    (("--pc2", "rest.pc2", "--t-range", 0, 1e38), "--t-range: TMIN and TMAX must be from -10 to 10"),
    (("--pc2", "rest.pc2", "--tet-edge-length", -1), "--tet-edge-length: 0 (automatic) or 0.001 to 1"),
    (("--pc2", "rest.pc2", "--tet-edge-length", "inf"), "--tet-edge-length: 0 (automatic) or 0.001 to 1"),
    (("--pc2", "rest.pc2", "--max-edge", "nan"), "--max-edge: 0 (automatic) or 0.002 to 1"),
    (("--pc2", "outdir.pc2"), "--pc2 outdir.pc2 is a folder"),
])
def test_batch_refuses_bad_outputs_and_numbers(blender, obj_pair, args, message):
    (obj_pair / "outdir.pc2").mkdir()
    before = sorted(p.name for p in obj_pair.rglob("*"))
    res = run_batch(blender, "--obj", "rest.obj", "twist.obj", *args, cwd=obj_pair)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr
    assert sorted(p.name for p in obj_pair.rglob("*")) == before


def test_batch_refuses_to_write_over_its_input(blender, bpy, obj_pair):
    from bhelpers import mesh_object
    v, f = tube(rings=3, segments=6)
    mesh_object(bpy, "A", v, f)
    mesh_object(bpy, "B", v * 1.2, f)
    scene_file = obj_pair / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene_file))
    bpy.ops.wm.read_homefile(use_empty=True)
    original = scene_file.read_bytes()
    res = run_batch(blender, "--blend", "scene.blend", "--objects", "A", "B", "--output-blend", "./scene.blend",
              cwd=obj_pair)
    assert res.returncode == 2 and "--output-blend ./scene.blend is an input file" in res.stderr
    assert scene_file.read_bytes() == original


def test_batch_morphs_what_the_viewport_shows(blender, bpy, tmp_path):
    """A target bent by an unapplied Simple Deform: the batch run ends at the bent shape, --base-mesh at
    the straight base mesh."""
    from bhelpers import mesh_object
    v, f = tube()
    mesh_object(bpy, "Rod", v, f)
    bent = mesh_object(bpy, "RodBent", v, f, location=(2, 0, 0))
    mod = bent.modifiers.new("bend", 'SIMPLE_DEFORM')
    mod.deform_method, mod.deform_axis, mod.angle = 'BEND', 'X', 1.5
    shown = evaluated_coords(bpy, bent, 1) + [2, 0, 0]
    scene_file = tmp_path / "rods.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(scene_file))
    diag = np.linalg.norm(np.ptp(shown, axis=0))
    for extra, expected in (((), shown), (("--base-mesh",), v + [2, 0, 0])):
        out = tmp_path / f"morph{len(extra)}.blend"
        res = run_batch(blender, "--blend", scene_file, "--objects", "Rod", "RodBent", "--frames", 1, 10,
                  "--mode", "surface", "--output-blend", out, *extra, cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        bpy.ops.wm.open_mainfile(filepath=str(out))
        new = bpy.data.objects["Rod_ARAP_RodBent"]
        m = np.array(new.matrix_world)
        last = evaluated_coords(bpy, new, 10) @ m[:3, :3].T + m[:3, 3]
        assert np.abs(last - expected).max() < 1e-5 * diag, extra
