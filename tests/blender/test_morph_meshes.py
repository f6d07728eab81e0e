"""Morph Meshes on the built extension: shape keys, point cache, equality with the core morph."""
import math

import numpy as np
import pytest
from bhelpers import (
    coords,
    data_dir,
    evaluated_coords,
    mesh_object,
    select,
    shown_coords,
    snapshot,
    triangles,
    tube,
    world_coords,
)

core = pytest.importorskip("core")


def bent_pair(bpy, angle=math.radians(120)):
    v, f = tube()
    src = mesh_object(bpy, "Tube", v, f)
    tgt = mesh_object(bpy, "TubeBent", v, f, location=(3.0, 0.0, 0.0))
    mod = tgt.modifiers.new("Bend", 'SIMPLE_DEFORM')
    mod.deform_method = 'BEND'
    mod.deform_axis = 'X'
    mod.angle = angle
    with bpy.context.temp_override(object=tgt, active_object=tgt):
        bpy.ops.object.modifier_apply(modifier=mod.name)
    assert len(tgt.modifiers) == 0
    assert np.abs(coords(tgt.data) - v).max() > 0.5  # really bent
    return src, tgt


def reference(src, tgt, mode="surface", symmetric=False):
    return core.VolumeMorph(world_coords(src), world_coords(tgt), triangles(src.data),
                            mode=mode, symmetric=symmetric)


def test_extension_is_the_built_one(blender):
    bpy = blender.bpy
    mod = blender.module
    assert str(blender.repo_dir) in mod.__file__
    assert hasattr(bpy.types, "ARAP_MORPH_OT_morph_meshes")
    assert hasattr(bpy.types, "ARAP_MORPH_OT_morph_curves")
    assert hasattr(bpy.types, "ARAP_MORPH_PT_main")
    import sys
    prefs_mod = sys.modules[mod.__name__ + ".arap_morph_addon.preferences"]
    assert prefs_mod.ARAP_MORPH_AP_preferences.bl_idname == mod.__name__
    prefs = bpy.context.preferences.addons[mod.__name__].preferences
    assert prefs.default_mode == 'AUTO'
    # core inside the extension never imports bpy
    ext_core = __import__(mod.__name__ + ".core", fromlist=["x"])
    assert "bpy" not in open(ext_core.__file__).read()


def test_shape_keys_match_core_morph(bpy):
    src, tgt = bent_pair(bpy)
    before = snapshot(bpy)
    select(bpy, [src, tgt], src)
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        res = bpy.ops.arap_morph.morph_meshes(output='SHAPE_KEYS', mode='SURFACE', frame_start=1,
                                              frame_end=11, inbetweens=11)
    assert res == {'FINISHED'}
    new = bpy.context.view_layer.objects.active
    assert new not in (src, tgt) and new.name.startswith("Tube_ARAP_TubeBent")
    assert new.data not in (src.data, tgt.data)
    # source and target unchanged
    after = snapshot(bpy)
    for name in ("Tube", "TubeBent"):
        assert after[name] == before[name]
    keys = new.data.shape_keys.key_blocks
    assert len(keys) == 1 + 11 and keys[0].name == "Basis"
    assert all(k.relative_key == keys[0] for k in keys[1:])
    # key i is driven by t: fully on at t = i / 10, off at its neighbours' t
    drivers = {d.data_path: d.driver for d in new.data.shape_keys.animation_data.drivers}
    assert len(drivers) == 11 and all(d.is_simple_expression for d in drivers.values())
    ref = reference(src, tgt)
    for frame in (1, 3, 6, 11):
        t = (frame - 1) / 10
        np.testing.assert_allclose(evaluated_coords(bpy, new, frame), ref(t), atol=2e-5)
    # between keys (a subframe) the blend is linear between the neighbouring exact keys
    bpy.context.scene.frame_set(3, subframe=0.25)
    got = shown_coords(bpy, new)
    np.testing.assert_allclose(got, 0.75 * ref(0.2) + 0.25 * ref(0.3), atol=2e-5)


def test_inbetweens_extrapolation_and_local_space(bpy):
    src, tgt = bent_pair(bpy)
    res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, output='SHAPE_KEYS',
                                          mode='SURFACE', frame_start=10, frame_end=30, inbetweens=5,
                                          t_min=-0.5, t_max=1.5, space='LOCAL', method='ARAP_SYMMETRIC')
    assert res == {'FINISHED'}
    new = bpy.data.objects["Tube_ARAP_TubeBent"]
    assert len(new.data.shape_keys.key_blocks) == 6
    ref = core.VolumeMorph(coords(src.data), coords(tgt.data), triangles(src.data), mode="surface",
                           symmetric=True)
    for frame, t in ((10, -0.5), (15, 0.0), (25, 1.0), (30, 1.5), (5, -0.5), (40, 1.5)):
        np.testing.assert_allclose(evaluated_coords(bpy, new, frame), ref(t), atol=5e-5)


def test_point_cache_unsaved_file_goes_to_cache_folder(bpy, blender):
    from core.io.cache_formats import read_pc2
    src, tgt = bent_pair(bpy)
    src.location = (0.0, 1.0, 0.5)  # world space: the result lives in the source's local frame
    bpy.context.view_layer.update()
    res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, output='POINT_CACHE',
                                          mode='SURFACE', frame_start=5, frame_end=15)
    assert res == {'FINISHED'}
    new = bpy.data.objects["Tube_ARAP_TubeBent"]
    mod = new.modifiers[0]
    assert mod.type == 'MESH_CACHE' and mod.cache_format == 'PC2'
    path = bpy.path.abspath(mod.filepath)
    assert path.startswith(str(blender.cache_dir))
    cache = read_pc2(path)
    assert cache.start == 5.0 and cache.frame_count == 11 and cache.vertex_count == len(src.data.vertices)
    assert new.data.shape_keys is None
    ref = reference(src, tgt)
    inv = np.linalg.inv(np.array(src.matrix_world))
    for frame in (5, 6, 10, 15):
        t = (frame - 5) / 10
        want = ref(t) @ inv[:3, :3].T + inv[:3, 3]
        np.testing.assert_allclose(evaluated_coords(bpy, new, frame), want, atol=2e-5)
    # the source itself still evaluates to itself
    np.testing.assert_allclose(evaluated_coords(bpy, src, 10), coords(src.data), atol=1e-6)


def test_point_cache_next_to_saved_blend_is_relative(bpy, tmp_path):
    src, tgt = bent_pair(bpy)
    blend = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    try:
        res = bpy.ops.arap_morph.morph_meshes(source="Tube", target="TubeBent", output='POINT_CACHE',
                                              method='LINEAR', frame_start=1, frame_end=4)
        assert res == {'FINISHED'}
        new = bpy.data.objects["Tube_ARAP_TubeBent"]
        mod = new.modifiers["ARAP Morph Cache"]
        assert mod.filepath.startswith("//")
        assert (tmp_path / mod.filepath[2:]).is_file()
        v0, v1 = world_coords(bpy.data.objects["Tube"]), world_coords(bpy.data.objects["TubeBent"])
        np.testing.assert_allclose(evaluated_coords(bpy, new, 3), v0 + (v1 - v0) * 2 / 3, atol=2e-5)
    finally:
        bpy.ops.wm.read_homefile(use_empty=True)


def _import_obj(bpy, path, name):
    bpy.ops.wm.obj_import(filepath=str(path), forward_axis='Y', up_axis='Z')
    ob = bpy.context.selected_objects[0]
    ob.name = name
    return ob


@pytest.mark.slow
def test_cragl_cylinder_volume_mode_and_cache_reuse(bpy):
    folder = data_dir("3d", "cragl_cylinder")
    if folder is None:
        pytest.skip("cragl_cylinder data not present")
    src = _import_obj(bpy, folder / "cylinder.obj", "Rest")
    tgt = _import_obj(bpy, folder / "poses-2" / "cylinder-2.obj", "Pose")
    file_v, _ = core.read_obj(folder / "cylinder.obj")
    np.testing.assert_allclose(coords(src.data), file_v, atol=1e-5)  # importer keeps vertex order
    res = bpy.ops.arap_morph.morph_meshes(source="Rest", target="Pose", mode='VOLUME', tet_detail=0.1,
                                          frame_start=1, frame_end=9, output='SHAPE_KEYS', inbetweens=9)
    assert res == {'FINISHED'}
    new = bpy.data.objects["Rest_ARAP_Pose"]
    info = new["arap_morph"]
    assert info["mode"] == 'VOLUME' and not info["cached"]
    ref = core.VolumeMorph.load(info["cache_file"])  # the operator's own precompute (fTetWild varies)
    for frame in (1, 3, 5, 9):
        np.testing.assert_allclose(evaluated_coords(bpy, new, frame), ref((frame - 1) / 8), atol=5e-5)
    np.testing.assert_allclose(evaluated_coords(bpy, new, 9), world_coords(tgt), atol=5e-5)
    # re-baking with other frame settings reuses the precompute
    res = bpy.ops.arap_morph.morph_meshes(source="Rest", target="Pose", mode='VOLUME', tet_detail=0.1,
                                          frame_start=1, frame_end=100, output='POINT_CACHE')
    assert res == {'FINISHED'}
    again = bpy.context.view_layer.objects.active
    assert again["arap_morph"]["cached"]
    np.testing.assert_allclose(evaluated_coords(bpy, again, 51), ref(50 / 99), atol=5e-5)


def test_without_pytetwild_volume_falls_back_to_surface(bpy, blender, monkeypatch):
    import sys
    mm = sys.modules[blender.module.__name__ + ".operators.morph_meshes"]
    monkeypatch.setattr(mm, "volume_mode_available", lambda: False)
    src, tgt = bent_pair(bpy)
    res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='VOLUME',
                                          frame_start=1, frame_end=3)
    assert res == {'FINISHED'}
    assert bpy.data.objects["Tube_ARAP_TubeBent"]["arap_morph"]["mode"] == 'SURFACE'


def test_panel_and_menu(bpy, blender):
    import sys
    panels = sys.modules[blender.module.__name__ + ".arap_morph_addon.panels"]
    menus = sys.modules[blender.module.__name__ + ".arap_morph_addon.menus"]
    assert bpy.types.ARAP_MORPH_PT_main.bl_category == "ARAP Morph"
    assert bpy.types.ARAP_MORPH_PT_main.bl_region_type == 'UI'
    assert menus.draw_animation_menu in bpy.types.VIEW3D_MT_object_animation._dyn_ui_initialize()
    src, tgt = bent_pair(bpy)
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        ok, s, t, msg = panels.selection_status(bpy.context, 'MESH')
    assert ok and (s, t) == (src, tgt) and msg.startswith("Ready")
    with bpy.context.temp_override(active_object=src, selected_objects=[src]):
        ok, _, _, msg = panels.selection_status(bpy.context, 'MESH')
    assert not ok and "exactly two" in msg
    assert bpy.context.scene.arap_morph.method == 'ARAP'


def test_evaluated_mesh_uses_modifiers_and_drops_them_on_the_result(bpy):
    v, f = tube()
    src = mesh_object(bpy, "Live", v, f)
    mod = src.modifiers.new("Bend", 'SIMPLE_DEFORM')
    mod.deform_method, mod.deform_axis, mod.angle = 'BEND', 'X', math.radians(60)
    tgt = mesh_object(bpy, "Straight", v, f, location=(0, 2, 0))
    res = bpy.ops.arap_morph.morph_meshes(source="Live", target="Straight", use_evaluated=True, mode='SURFACE',
                                          frame_start=1, frame_end=5)
    assert res == {'FINISHED'}
    new = bpy.data.objects["Live_ARAP_Straight"]
    assert len(new.modifiers) == 0 and len(src.modifiers) == 1
    bent = evaluated_coords(bpy, src, 1)
    np.testing.assert_allclose(coords(new.data), bent, atol=1e-5)      # basis = evaluated source
    np.testing.assert_allclose(evaluated_coords(bpy, new, 1), bent, atol=1e-5)
    np.testing.assert_allclose(evaluated_coords(bpy, new, 5), world_coords(tgt) - [0, 0, 0], atol=2e-5)


def test_worker_thread_computes_and_cancels(bpy, blender, tmp_path):
    """The UI path runs compute() in a worker thread (modal timer); check it, and that a cancel
    leaves no file behind."""
    import sys

    from core.io.cache_formats import read_pc2
    runner = sys.modules[blender.module.__name__ + ".operators.runner"]
    mm = sys.modules[blender.module.__name__ + ".operators.morph_meshes"]
    v, f = tube()
    tris = np.array([(q[0], q[i], q[i + 1]) for q in f for i in range(1, len(q) - 1)])
    w = v * [1.0, 1.0, 1.5]

    def job(name):
        plan = runner.OutputPlan(output='POINT_CACHE', frame_start=1, frame_end=10, t_min=0.0, t_max=1.0,
                                 new_name="A_ARAP_B", cache_file=str(tmp_path / name))
        return runner.Job(work=mm.MeshWork(source_name="A", target_name="B", method='ARAP', space='LOCAL',
                                           plan=plan, mode='SURFACE', use_cache=False, source_co=v, target_co=w,
                                           faces=tris, cache_path=str(tmp_path / "p_{key}.npz")))
    ok = job("ok.pc2")
    runner.start_worker(ok, mm.ARAP_MORPH_OT_morph_meshes.compute).join(120)
    assert ok.done and ok.error is None, ok.traceback
    assert read_pc2(ok.work.plan.cache_file).frame_count == 10 and 0 < ok.fraction <= 0.85
    stop = job("stop.pc2")
    stop.cancelled = True
    runner.start_worker(stop, mm.ARAP_MORPH_OT_morph_meshes.compute).join(120)
    assert stop.done and type(stop.error).__name__ == "MorphCancelled"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.pc2"]
    # cancelled in the middle of the precompute: the core's progress callback raises and unwinds
    mid = job("mid.pc2")
    calls = []

    def compute(j, progress, is_cancelled):
        def spy(fraction=None, text=None):
            calls.append(fraction)
            if fraction is not None and fraction > 0.05:
                j.cancelled = True
            progress(fraction, text)
        mm.ARAP_MORPH_OT_morph_meshes.compute(j, spy, is_cancelled)
    runner.start_worker(mid, compute).join(120)
    assert type(mid.error).__name__ == "MorphCancelled" and len(calls) >= 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ok.pc2"]


class _Layout:
    """Records a panel's draw calls; checks every prop/operator property name really exists."""

    def __init__(self, bpy, log):
        self.bpy, self.log = bpy, log
        self.use_property_split = self.use_property_decorate = self.enabled = self.active = True
        self.scale_y = 1.0

    def _sub(self, *a, **k):
        return _Layout(self.bpy, self.log)
    box = column = row = _sub

    def separator(self, *a, **k):
        pass

    def label(self, text="", **k):
        self.log.append(("label", text))

    def prop(self, data, name, **k):
        custom = name.startswith('["') and name[2:-2] in data.keys()  # an ID property by its path
        assert custom or name in data.bl_rna.properties, name
        self.log.append(("prop", name))

    def operator(self, idname, **k):
        mod, name = idname.split(".")
        rna = getattr(getattr(self.bpy.ops, mod), name).get_rna_type()
        log = self.log

        class Props:
            def __setattr__(self, key, value):
                assert key in rna.properties, key
                log.append(("set", idname, key, value))
        log.append(("operator", idname))
        return Props()


def test_panel_draw_shows_selection_and_passes_settings(bpy, blender):
    src, tgt = bent_pair(bpy)
    log = []
    panel = type("P", (), {"layout": _Layout(bpy, log)})()
    bpy.context.scene.arap_morph.output = 'POINT_CACHE'
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        bpy.types.ARAP_MORPH_PT_main.draw(panel, bpy.context)
    labels = [e[1] for e in log if e[0] == "label"]
    assert "Source: Tube" in labels and "Target: TubeBent" in labels
    assert any(t.startswith("Ready: 110 vertices") for t in labels)
    assert ("operator", "arap_morph.morph_meshes") in log and ("operator", "arap_morph.morph_curves") in log
    assert ("set", "arap_morph.morph_meshes", "output", 'POINT_CACHE') in log
    assert not any(e[:3] == ("set", "arap_morph.morph_meshes", "mode") for e in log)  # DEFAULT → prefs


def test_fewer_inbetweens_than_frames_blend_between_keys(bpy):
    """4 keys over frames 1..11 sit at t = 0, 1/3, 2/3, 1 (frames 1, 4.33, 7.67, 11): every frame in
    between shows the linear blend of its two neighbouring keys, each key being the core morph at its
    own t."""
    src, tgt = bent_pair(bpy)
    res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE', frame_start=1,
                                          frame_end=11, inbetweens=4)
    assert res == {'FINISHED'}
    new = bpy.data.objects["Tube_ARAP_TubeBent"]
    keys = new.data.shape_keys.key_blocks
    assert [k.name for k in keys] == ["Basis", "ARAP 000 t=0.000", "ARAP 001 t=0.333", "ARAP 002 t=0.667",
                                      "ARAP 003 t=1.000"]
    ref = reference(src, tgt)
    key_frames = 1 + 10 * np.arange(4) / 3
    for frame in range(1, 12):
        i = min(int(np.searchsorted(key_frames, frame, side="right")) - 1, 2)
        a = (frame - key_frames[i]) / (key_frames[i + 1] - key_frames[i])
        want = (1 - a) * ref(i / 3) + a * ref((i + 1) / 3)
        got = evaluated_coords(bpy, new, frame)
        np.testing.assert_allclose(got, want, atol=2e-5, err_msg=f"frame {frame}")
    # the check can fail: between keys the blend is not the morph itself (the bend is not linear)
    assert np.abs(evaluated_coords(bpy, new, 3) - ref(0.2)).max() > 1e-3


def test_mesh_cache_goes_first_on_an_object_outside_the_view_layer(bpy):
    """The Mesh Cache modifier is moved to the top of the stack without an operator (which needs a
    context), also for a source in an excluded collection; the source keeps its own stack."""
    src, tgt = bent_pair(bpy)
    src.modifiers.new("Sub", 'SUBSURF')
    hidden = bpy.data.collections.new("Hidden")
    bpy.context.scene.collection.children.link(hidden)
    hidden.objects.link(src)
    bpy.context.scene.collection.objects.unlink(src)
    bpy.context.view_layer.layer_collection.children["Hidden"].exclude = True
    res = bpy.ops.arap_morph.morph_meshes(source=src.name, target=tgt.name, mode='SURFACE',
                                          output='POINT_CACHE', frame_start=1, frame_end=3)
    assert res == {'FINISHED'}
    new = bpy.data.objects["Tube_ARAP_TubeBent"]
    assert [m.type for m in new.modifiers] == ['MESH_CACHE', 'SUBSURF']
    assert [m.type for m in src.modifiers] == ['SUBSURF']


def test_panel_negative_scale_only_matters_in_world_space(bpy, blender):
    """The panel's readiness check agrees with the operator: in Local space transforms are ignored."""
    import sys
    panels = sys.modules[blender.module.__name__ + ".arap_morph_addon.panels"]
    a, b = bent_pair(bpy)
    b.scale = (1, -1, 1)
    bpy.context.view_layer.update()
    with bpy.context.temp_override(active_object=a, selected_objects=[a, b]):
        ok, _, _, msg = panels.selection_status(bpy.context, 'MESH', 'WORLD')
        assert not ok and "negative scale" in msg
        ok, _, _, msg = panels.selection_status(bpy.context, 'MESH', 'LOCAL')
        assert ok, msg
    assert bpy.ops.arap_morph.morph_meshes(source=a.name, target=b.name, mode='SURFACE', space='LOCAL',
                                           frame_start=1, frame_end=3) == {'FINISHED'}
    bpy.context.scene.arap_morph.space = 'LOCAL'
    log = []
    panel = type("P", (), {"layout": _Layout(bpy, log)})()
    with bpy.context.temp_override(active_object=a, selected_objects=[a, b]):
        bpy.types.ARAP_MORPH_PT_main.draw(panel, bpy.context)
    assert any(e[0] == "label" and e[1].startswith("Ready") for e in log)
