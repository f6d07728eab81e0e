"""Auto mode on the installed extension: the default; Volume for a closed mesh, Surface for an open
sheet, one line saying which and why; Volume mode on an open sheet is a report, never a traceback."""
import numpy as np
import pytest
from bhelpers import evaluated_coords, mesh_object, snapshot, tube, world_coords

core = pytest.importorskip("core")


def sheet(bpy):
    g, f = _grid()
    v = np.column_stack([g, np.zeros(len(g))])
    bent = v + np.outer(v[:, 0] ** 2, [0.0, 0.0, 0.8])
    return mesh_object(bpy, "Sheet", v, f), mesh_object(bpy, "SheetBent", bent, f, location=(2, 0, 0))


def _grid():
    from core.engine.primitives import triangle_grid
    return triangle_grid(8, 8)


def reports(capfd):
    out = capfd.readouterr()
    return out.out + out.err


def test_default_mode_is_auto(bpy, blender):
    prefs = bpy.context.preferences.addons[blender.module.__name__].preferences
    assert prefs.default_mode == 'AUTO'
    assert bpy.context.scene.arap_morph.mode == 'DEFAULT'


def test_auto_morphs_an_open_sheet_in_surface_mode_and_says_why(bpy, capfd):
    src, tgt = sheet(bpy)
    capfd.readouterr()
    res = bpy.ops.arap_morph.morph_meshes(source="Sheet", target="SheetBent", frame_start=1, frame_end=5)
    assert res == {'FINISHED'}
    text = reports(capfd)
    assert ("Auto mode used Surface mode: the surface is open (28 boundary edges; closing it would take 100% "
            "of its area), so it has no interior to tetrahedralise") in text
    assert "tetrahedraliser's" not in text and "Traceback" not in text
    new = bpy.data.objects["Sheet_ARAP_SheetBent"]
    assert new["arap_morph"]["mode"] == 'SURFACE'
    np.testing.assert_allclose(evaluated_coords(bpy, new, 1), world_coords(src), atol=1e-5)
    to_local = np.linalg.inv(np.array(new.matrix_world))
    np.testing.assert_allclose(evaluated_coords(bpy, new, 5),
                               world_coords(tgt) @ to_local[:3, :3].T + to_local[:3, 3], atol=1e-5)


def test_volume_mode_on_an_open_sheet_is_a_report_not_a_traceback(bpy, capfd):
    sheet(bpy)
    before = snapshot(bpy)
    with pytest.raises(RuntimeError) as info:
        bpy.ops.arap_morph.morph_meshes(source="Sheet", target="SheetBent", mode='VOLUME', frame_start=1,
                                        frame_end=3)
    message = str(info.value)
    assert "found no interior" in message and "use Surface or Auto mode" in message
    assert "Traceback" not in message + reports(capfd) and "RuntimeError" not in message
    assert snapshot(bpy) == before


def test_auto_morphs_a_closed_tube_in_volume_mode(bpy, capfd):
    v, f = tube(rings=5, segments=10)
    mesh_object(bpy, "Tube", v, f)
    mesh_object(bpy, "TubeLong", v * [1.0, 1.0, 1.4], f, location=(2, 0, 0))
    capfd.readouterr()
    res = bpy.ops.arap_morph.morph_meshes(source="Tube", target="TubeLong", tet_detail=0.15, frame_start=1,
                                          frame_end=3, use_precompute_cache=False)
    assert res == {'FINISHED'}
    assert "Auto mode used Volume mode: the surface is closed" in reports(capfd)
    assert bpy.data.objects["Tube_ARAP_TubeLong"]["arap_morph"]["mode"] == 'VOLUME'
