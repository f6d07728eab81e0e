"""Review fixes: no traceback ever reaches the user, nothing on disk is overwritten, a failed run
leaves no file behind, and the redo panel shows the frame range really used."""
import os
import sys
import types

import pytest
from bhelpers import snapshot


def _module(blender, name):
    return sys.modules[f"{blender.module.__name__}.operators.{name}"]


def fails_cleanly(bpy, match, op=None, **kw):
    """The operator raises (ERROR report) with ``match``, no traceback, scene unchanged."""
    op = op or bpy.ops.arap_morph.morph_meshes
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match) as info:
        op(**kw)
    assert "Traceback" not in str(info.value)
    assert snapshot(bpy) == before
    return str(info.value)


def test_unwritable_point_cache_is_an_error_not_a_traceback(bpy, pair, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    fails_cleanly(bpy, "Cannot write the point cache .*a_file", source="A", target="B", mode='SURFACE',
                  output='POINT_CACHE', cache_path=str(blocker / "sub" / "x.pc2"), frame_start=1, frame_end=3)
    fails_cleanly(bpy, "is a folder", source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                  cache_path=str(tmp_path), frame_start=1, frame_end=3)


def test_unexpected_exception_is_reported(bpy, blender, pair, monkeypatch):
    mm = _module(blender, "morph_meshes")

    def broken(*a, **k):
        raise ZeroDivisionError("boom")
    monkeypatch.setattr(mm, "build_mesh_morph", broken)
    fails_cleanly(bpy, r"ARAP Morph failed: ZeroDivisionError: boom \(details in the console\)",
                  source="A", target="B", mode='SURFACE', frame_start=1, frame_end=3)


def test_failure_after_the_cache_was_written_removes_it(bpy, blender, pair, monkeypatch):
    bake = _module(blender, "bake")

    def broken(*a, **k):
        raise RuntimeError("modifier failed")
    monkeypatch.setattr(bake, "add_mesh_cache_modifier", broken)
    cache_dir = blender.cache_dir
    before_files = sorted(os.listdir(cache_dir))
    fails_cleanly(bpy, "ARAP Morph failed: RuntimeError: modifier failed", source="A", target="B",
                  mode='SURFACE', output='POINT_CACHE', frame_start=1, frame_end=3)
    assert sorted(os.listdir(cache_dir)) == before_files


def test_existing_point_cache_is_never_overwritten(bpy, blender, pair, tmp_path):
    precious = blender.cache_dir / "A_ARAP_B.pc2"
    precious.write_bytes(b"someone else's cache")
    try:
        res = bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                                              frame_start=1, frame_end=3)
        assert res == {'FINISHED'}
        assert precious.read_bytes() == b"someone else's cache"
        new = bpy.data.objects["A_ARAP_B"]
        cache_id = new["arap_morph_cache"]["id"]
        path = bpy.path.abspath(new.modifiers[0].filepath)
        assert os.path.basename(path) == f"A_ARAP_B_{cache_id}.pc2" and os.path.getsize(path) > 32
        # the redo panel repeats the run with its id: once the object is gone, its own file is rewritten
        mesh = new.data
        bpy.data.objects.remove(new)
        bpy.data.meshes.remove(mesh)
        assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                                               frame_start=1, frame_end=4, cache_id=cache_id) == {'FINISHED'}
        again = bpy.data.objects["A_ARAP_B"]
        assert bpy.path.abspath(again.modifiers[0].filepath) == path and again["arap_morph_cache"]["id"] == cache_id
        # ... but not while an object still plays it
        played = open(path, "rb").read()
        assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                                               frame_start=1, frame_end=5, cache_id=cache_id) == {'FINISHED'}
        third = bpy.context.view_layer.objects.active
        assert bpy.path.abspath(third.modifiers[0].filepath) != path and open(path, "rb").read() == played
    finally:
        precious.unlink()


def test_explicit_cache_file_needs_overwrite(bpy, pair, tmp_path):
    target = tmp_path / "mine.pc2"
    target.write_bytes(b"keep me")
    fails_cleanly(bpy, "mine.pc2' already exists", source="A", target="B", mode='SURFACE',
                  output='POINT_CACHE', cache_path=str(target), frame_start=1, frame_end=3)
    assert target.read_bytes() == b"keep me"
    res = bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                                          cache_path=str(target), overwrite_cache=True, frame_start=1,
                                          frame_end=3)
    assert res == {'FINISHED'} and target.read_bytes()[:12] == b"POINTCACHE2\0"
    # the file is now played by the new object: a second run must not replace it silently
    fails_cleanly(bpy, "already exists", source="A", target="B", mode='SURFACE', output='POINT_CACHE',
                  cache_path=str(target), frame_start=1, frame_end=5)


def test_cancel_after_the_worker_finished_removes_its_file(bpy, blender, tmp_path):
    runner = _module(blender, "runner")
    path = tmp_path / "late.pc2"

    def compute(job, progress, is_cancelled):
        path.write_bytes(b"x")
        job.written_files = [str(path)]
    job = runner.Job()
    runner.start_worker(job, compute).join(30)
    assert job.done and path.exists()
    runner.cancel_job(job)  # Esc pressed before the timer saw the finished job
    assert not path.exists()


def test_frame_range_is_written_back_for_the_redo_panel(bpy, blender):
    common = _module(blender, "common")
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 3, 48

    class Props:
        def __init__(self, set_names):
            self.set_names = set_names

        def is_property_set(self, name):
            return name in self.set_names
    op = types.SimpleNamespace(frame_start=1, frame_end=250, properties=Props(set()))
    assert common.frame_range(op, bpy.context) == (3, 48)
    assert (op.frame_start, op.frame_end) == (3, 48)
    op = types.SimpleNamespace(frame_start=10, frame_end=250, properties=Props({"frame_start"}))
    assert common.frame_range(op, bpy.context) == (10, 48)
    assert (op.frame_start, op.frame_end) == (10, 48)
    # the written-back range is not remembered for the next run: a changed scene range applies
    rna = bpy.ops.arap_morph.morph_meshes.get_rna_type()
    for name in ("frame_start", "frame_end", "mode"):
        assert rna.properties[name].is_skip_save, name


def test_next_run_follows_the_scene_range(bpy, pair):
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 6
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE') == {'FINISHED'}
    scene.frame_start, scene.frame_end = 2, 5
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode='SURFACE') == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    assert (new["arap_morph"]["frame_start"], new["arap_morph"]["frame_end"]) == (2, 5)
    from test_morph_control import t_keys
    assert t_keys(new) == [(2.0, 0.0), (5.0, 1.0)]
