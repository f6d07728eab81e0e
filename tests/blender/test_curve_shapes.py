"""Morph Curves on shapes of several outlines: text objects read directly (Blender's built-in
font), curves with separate parts and holes (Bézier, Poly and NURBS splines), a tilted plane,
Mirror Target, Pairing, Stretch and the unequal-count messages.

Every morph is checked against what Blender itself shows: the first frame tiles the source as
Blender fills it (same area, every boundary vertex on the shown outline), the last frame the
target; no triangle flips at t = 0.1 ... 0.9; a mid frame equals the core's morph of the two end
frames."""
import numpy as np
import pytest
from bhelpers import bezier_outline, coords, evaluated_coords, snapshot, triangles

core = pytest.importorskip("core")

KW = dict(output='SHAPE_KEYS', frame_start=1, frame_end=11, inbetweens=11)  # frame f = t (f - 1) / 10


def text_object(bpy, name, body, *, location=(0, 0, 0), rotation=(0, 0, 0), resolution=4):
    cu = bpy.data.curves.new(name, 'FONT')
    cu.body = body
    cu.resolution_u = resolution
    ob = bpy.data.objects.new(name, cu)
    ob.location = location
    ob.rotation_euler = rotation
    bpy.context.scene.collection.objects.link(ob)
    return ob


def shown_shape(bpy, ob):
    """What Blender shows of a filled curve or text object, in world space: (boundary segments
    (s, 2, 3), area)."""
    dg = bpy.context.evaluated_depsgraph_get()
    ev = ob.evaluated_get(dg)
    me = ev.to_mesh()
    try:
        m = np.array(ob.matrix_world)
        co = coords(me) @ m[:3, :3].T + m[:3, 3]
        tris = triangles(me)
    finally:
        ev.to_mesh_clear()
    assert len(tris), f"'{ob.name}' shows no filled faces"
    area = 0.5 * np.linalg.norm(np.cross(co[tris[:, 1]] - co[tris[:, 0]], co[tris[:, 2]] - co[tris[:, 0]]), axis=1)
    return co[boundary_edges(tris)], float(area.sum())


def boundary_edges(tris):
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    uniq, count = np.unique(e, axis=0, return_counts=True)
    return uniq[count == 1]


def distance_to_segments(p, seg):
    a, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    u = np.clip(np.einsum("psk,sk->ps", p[:, None] - a[None], d) / np.maximum((d * d).sum(1), 1e-300), 0, 1)
    return np.linalg.norm(p[:, None] - (a[None] + u[..., None] * d[None]), axis=2).min(axis=1)


def world_frames(bpy, ob, frames):
    m = np.array(ob.matrix_world)
    return {f: evaluated_coords(bpy, ob, f) @ m[:3, :3].T + m[:3, 3] for f in frames}


def signed_areas(co, tris, normal):
    return 0.5 * np.cross(co[tris[:, 1]] - co[tris[:, 0]], co[tris[:, 2]] - co[tris[:, 0]]) @ normal


def mirrored(shape, plane):
    """A shown shape flipped left to right in the morph's plane about its bounding-box middle."""
    seg, area = shape
    xy = plane.to_plane(seg.reshape(-1, 3))
    cx = 0.5 * (xy[:, 0].min() + xy[:, 0].max())
    h = plane.height(seg.reshape(-1, 3))
    p = plane.origin + (2 * cx - xy[:, :1]) * plane.u + xy[:, 1:2] * plane.v + h[:, None] * plane.n
    return p.reshape(seg.shape), area


def check_morph(bpy, src, tgt, *, mirror=False, **kw):
    """Run Morph Curves and check the result against the shown shapes; returns (result, frames, tris)."""
    before = snapshot(bpy)
    res = bpy.ops.arap_morph.morph_curves(source=src.name, target=tgt.name, **KW, **kw)
    assert res == {'FINISHED'}
    after = snapshot(bpy)
    assert all(after[k] == v for k, v in before.items() if k in (src.name, tgt.name))
    new = bpy.context.view_layer.objects.active
    assert new.name.startswith(f"{src.name}_ARAP_{tgt.name}")
    tris = triangles(new.data)
    frames = world_frames(bpy, new, range(1, 12))
    plane = core.plane_frame(frames[1])
    normal = plane.n if signed_areas(frames[1], tris, plane.n).sum() > 0 else -plane.n
    size = float(np.linalg.norm(np.ptp(frames[1], axis=0)))
    ends = {1: shown_shape(bpy, src), 11: shown_shape(bpy, tgt)}
    if mirror:
        ends[11] = mirrored(ends[11], core.plane_frame(ends[11][0].reshape(-1, 3)))
    # the boundary correspondence merges outline points closer than 5% of the median edge, so the
    # mesh boundary may cut a finely sampled outline by that much
    for f, (seg, area) in ends.items():
        co = frames[f]
        assert signed_areas(co, tris, normal).sum() == pytest.approx(area, rel=2e-3), f"area at frame {f}"
        on = distance_to_segments(co[np.unique(boundary_edges(tris))], seg)
        tol = 0.05 * np.median(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1))
        assert on.max() < tol, f"frame {f}: a boundary vertex {on.max():.2g} off the shown outline (> {tol:.2g})"
    for f in range(2, 11):
        assert np.all(signed_areas(frames[f], tris, normal) > 0), f"flipped triangles at t = {(f - 1) / 10}"
    record = new["arap_morph"]
    if record["method"] != 'LINEAR':
        xy = {f: plane.to_plane(frames[f]) for f in (1, 6, 11)}
        assert record["stretch"] in ("auto", "linear", "log"), record
        ref = core.ARAPInterpolator(xy[1], xy[11], tris, symmetric=bool(record["symmetric"]), stretch=record["stretch"],
                                    weighting=record["weighting"])
        np.testing.assert_allclose(xy[6], ref(0.5), atol=2e-5 * size)
    return new, frames, tris


@pytest.mark.parametrize("a, b, islands, holes", [
    ("i", "j", 2, 0), ("O", "Q", 1, 1), ("A", "R", 1, 1), ("B", "8", 1, 2), ("mix", "nit", 4, 0)])
def test_text_objects(bpy, a, b, islands, holes):
    src = text_object(bpy, "Src", a)
    tgt = text_object(bpy, "Tgt", b, location=(2.5, 0.3, 0))
    new, _, _ = check_morph(bpy, src, tgt)
    rec = new["arap_morph"]
    assert (rec["islands"], rec["holes"]) == (islands, holes)
    assert len(new.data.shape_keys.key_blocks) == 1 + 11


def test_dissimilar_glyphs_at_the_default_resolution_bake_no_flipped_shape(bpy):
    """"e" -> "o" at text resolution 12 (different designs, one hole each): the default morph
    flips no triangle in any of the shapes Morph Curves bakes and checks, the half steps
    between the in-betweens included (t = 0.45 folded once, when only the tenths were checked)."""
    src = text_object(bpy, "Src", "e", resolution=12)
    tgt = text_object(bpy, "Tgt", "o", location=(2.5, 0.3, 0), resolution=12)
    new, _, _ = check_morph(bpy, src, tgt)
    rec = new["arap_morph"]
    assert rec["flipped_shapes"] == 0 and rec["symmetric"]


@pytest.mark.parametrize("a, b", [("Tea", "Top"), ("bad", "pod")])
def test_word_pairs_at_the_default_resolution_bake_no_flipped_shape(bpy, a, b):
    """Words with holes at text resolution 12: the default morph (whichever variant the flip-free
    check took: symmetric, log stretch, the paper's uniform weights) bakes no flipped shape, and
    the baked in-between is that variant's morph of the baked ends (check_morph rebuilds it from
    the recorded symmetric / stretch / weighting)."""
    src = text_object(bpy, "Src", a, resolution=12)
    tgt = text_object(bpy, "Tgt", b, location=(2.5, 0.3, 0), resolution=12)
    new, _, _ = check_morph(bpy, src, tgt)
    rec = new["arap_morph"]
    assert rec["flipped_shapes"] == 0 and (rec["islands"], rec["holes"]) == (3, 2 if a == "Tea" else 3)
    assert rec["weighting"] in ("area", "uniform") and rec["stretch"] in ("auto", "log")


def test_an_explicit_stretch_is_kept_and_the_uniform_weights_still_spare_the_flips(bpy):
    """Stretch Linear chosen by the user on "bad" -> "pod" at resolution 12: the default keeps it
    (no log stretch), takes the paper's uniform weights where the area-weighted morphs flip, bakes
    no flipped shape, and records what it played (check_morph rebuilds the in-between from it)."""
    src = text_object(bpy, "Src", "bad", resolution=12)
    tgt = text_object(bpy, "Tgt", "pod", location=(2.5, 0.3, 0), resolution=12)
    new, _, _ = check_morph(bpy, src, tgt, stretch='LINEAR')
    rec = new["arap_morph"]
    assert rec["stretch"] == "linear" and rec["weighting"] == "uniform" and rec["flipped_shapes"] == 0


def test_text_in_a_tilted_plane_default_resolution(bpy):
    rot = (0.7, -0.4, 0.3)
    src = text_object(bpy, "Src", "O", rotation=rot, resolution=12)
    tgt = text_object(bpy, "Tgt", "Q", rotation=rot, location=(0.5, 1.0, 0.2), resolution=12)
    _, frames, _ = check_morph(bpy, src, tgt)
    n = np.array(src.matrix_world)[:3, 2]
    for co in frames.values():  # every frame flat, parallel to the text (moving towards the target's plane)
        assert np.ptp(co @ n) < 1e-5


def _multi_spline_curve(bpy, name, parts, *, location=(0, 0, 0)):
    """A filled 2D curve with one spline per (type, points) in ``parts``."""
    cu = bpy.data.curves.new(name, 'CURVE')
    cu.dimensions = '2D'
    cu.fill_mode = 'BOTH'
    cu.resolution_u = 6
    for kind, pts in parts:
        sp = cu.splines.new(kind)
        if kind == 'BEZIER':
            sp.bezier_points.add(len(pts) - 1)
            for bp, (x, y) in zip(sp.bezier_points, pts):
                bp.co = (x, y, 0)
                bp.handle_left_type = bp.handle_right_type = 'AUTO'
        else:
            sp.points.add(len(pts) - 1)
            for p, (x, y) in zip(sp.points, pts):
                p.co = (x, y, 0, 1.0)
            if kind == 'NURBS':
                sp.order_u = 4
        sp.use_cyclic_u = True
    ob = bpy.data.objects.new(name, cu)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def _circle(c, r, n=8):
    a = 2 * np.pi * np.arange(n) / n
    return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])


def test_curve_with_parts_and_holes_of_every_spline_type(bpy):
    """Source: a square (Poly) with a round hole (Bézier) and a NURBS blob beside it; target: a
    rounded quad (Bézier) with a square hole (Poly) and a Poly triangle - same structure."""
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    src = _multi_spline_curve(bpy, "Src", [('POLY', square), ('BEZIER', _circle((1, 1), 0.5)),
                                           ('NURBS', _circle((3.5, 1), 0.6, 6))])
    tgt = _multi_spline_curve(bpy, "Tgt", [('POLY', [[3.6, 0.5], [4.4, 0.6], [4, 1.6]]),
                                           ('BEZIER', [[0, 0], [2.4, 0.2], [2.2, 2.1], [-0.1, 1.8]]),
                                           ('POLY', square * 0.4 + [0.7, 0.7])], location=(0, 3, 0))
    new, _, _ = check_morph(bpy, src, tgt, detail=6.0)
    assert (new["arap_morph"]["islands"], new["arap_morph"]["holes"]) == (2, 1)


def test_detail_follows_the_shape_not_the_point_count(bpy):
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    bezier_outline(bpy, "Square", sq, kind='POLY')
    bezier_outline(bpy, "Quad", [[0, 0], [2.5, 0.2], [2.2, 1.8], [0.2, 2.1]], kind='POLY')
    counts = {}
    for detail in (4.0, 8.0, 16.0):
        assert bpy.ops.arap_morph.morph_curves(source="Square", target="Quad", detail=detail, **KW) == {'FINISHED'}
        counts[detail] = len(bpy.context.view_layer.objects.active.data.vertices)
    assert counts[4.0] < counts[8.0] < counts[16.0] and counts[8.0] <= 300, counts


def _fish(flip=False):
    p = np.array([[0, 0], [2, -1], [3.5, -0.6], [4.5, 0], [3.5, 0.6], [2, 1], [0, 0.1], [-1, 0.8], [-0.6, 0],
                  [-1, -0.8]], float)
    return p * [-1, 1] if flip else p


def test_mirror_target(bpy, capfd):
    """Fish facing opposite ways: the report suggests Mirror Target; with it the morph ends on the
    mirror image of the target and the report is quiet about mirroring."""
    bezier_outline(bpy, "Right", _fish(), kind='POLY')
    bezier_outline(bpy, "Left", _fish(flip=True) * [1.1, 0.9], kind='POLY', location=(6, 0, 0))
    src, tgt = bpy.data.objects["Right"], bpy.data.objects["Left"]
    for ob in (src, tgt):  # filled, so that the shown shape has an area
        ob.data.dimensions, ob.data.fill_mode = '2D', 'BOTH'
    assert bpy.ops.arap_morph.morph_curves(source="Right", target="Left", **KW) == {'FINISHED'}
    out = capfd.readouterr()
    assert "matches the mirror image of the target curve 'Left' much better" in out.out + out.err
    assert "try Mirror Target" in out.out + out.err
    new, _, _ = check_morph(bpy, src, tgt, mirror=True, mirror_target=True)
    out = capfd.readouterr()
    assert "Mirror Target" not in out.out + out.err and new["arap_morph"]["mirror_target"]


def test_pairing_in_order(bpy):
    """Two parts swapped in spline order: By Position keeps each part in place, In Order sends the
    first spline of the source to the first of the target, across the shape."""
    left, right = _circle((0, 0), 0.5), _circle((3, 0), 0.8)
    src = _multi_spline_curve(bpy, "Src", [('POLY', left), ('POLY', right)])
    tgt = _multi_spline_curve(bpy, "Tgt", [('POLY', right * 1.1), ('POLY', left * 0.9)])
    moved = {}
    for pairing in ('AUTO', 'ORDER'):
        new, frames, tris = check_morph(bpy, src, tgt, pairing=pairing)
        first = np.linalg.norm(frames[1][:, :2], axis=1) < 0.6     # the part from source spline 0 (left)
        moved[pairing] = float(np.linalg.norm(frames[11][first].mean(0) - frames[1][first].mean(0)))
        bpy.data.objects.remove(new)
    assert moved['AUTO'] < 0.5 < 2.0 < moved['ORDER'], moved


def test_stretch_modes_reach_the_engine(bpy):
    text_object(bpy, "Src", "i")
    text_object(bpy, "Tgt", "j", location=(1.0, 0, 0))
    out = {}
    for stretch in ('AUTO', 'LINEAR', 'LOG'):
        assert bpy.ops.arap_morph.morph_curves(source="Src", target="Tgt", stretch=stretch, t_min=-0.5, t_max=1.5,
                                               output='SHAPE_KEYS', frame_start=1, frame_end=5,
                                               inbetweens=5) == {'FINISHED'}
        new = bpy.context.view_layer.objects.active
        out[stretch] = world_frames(bpy, new, (1, 3, 5))        # t = -0.5, 0.5, 1.5
    np.testing.assert_allclose(out['AUTO'][3], out['LINEAR'][3], atol=1e-6)   # inside [0, 1]: linear
    np.testing.assert_allclose(out['AUTO'][5], out['LOG'][5], atol=1e-6)      # outside: log
    assert np.abs(out['LINEAR'][5] - out['LOG'][5]).max() > 1e-3


@pytest.mark.parametrize("a, b, match", [
    ("i", "O", r"source text 'Src' has 2 islands, target text 'Tgt' has 1 island"),
    ("O", "C", r"island 0: source text 'Src' has 1 hole, target text 'Tgt' has 0 holes"),
    ("B", "O", r"island 0: source text 'Src' has 2 holes, target text 'Tgt' has 1 hole"),
    (" ", "O", r"Text 'Src' is empty"),
])
def test_unequal_counts_are_refused_by_name(bpy, a, b, match):
    text_object(bpy, "Src", a)
    text_object(bpy, "Tgt", b, location=(2, 0, 0))
    before = snapshot(bpy)
    with pytest.raises(RuntimeError, match=match) as info:
        bpy.ops.arap_morph.morph_curves(source="Src", target="Tgt", **KW)
    assert "Traceback" not in str(info.value)
    assert snapshot(bpy) == before


def test_open_spline_of_several(bpy):
    ob = _multi_spline_curve(bpy, "A", [('POLY', _circle((0, 0), 1)), ('POLY', _circle((3, 0), 1))])
    ob.data.splines[1].use_cyclic_u = False
    text_object(bpy, "B", "i", location=(5, 0, 0))
    with pytest.raises(RuntimeError, match=r"Spline 1 of curve 'A' is open"):
        bpy.ops.arap_morph.morph_curves(source="A", target="B", **KW)


def test_panel_settings_and_status_for_text(bpy, blender):
    """The sidebar: text objects qualify, the curve settings are the scene's with the operator's
    defaults, and the panel's button passes them on."""
    import sys
    panels = sys.modules[blender.module.__name__ + ".arap_morph_addon.panels"]
    settings = sys.modules[blender.module.__name__ + ".operators.settings"]
    src, tgt = text_object(bpy, "Src", "i"), text_object(bpy, "Tgt", "j", location=(2, 0, 0))
    with bpy.context.temp_override(active_object=src, selected_objects=[src, tgt]):
        ok, s, t, msg = panels.selection_status(bpy.context, 'CURVE')
    assert ok and (s, t) == (src, tgt) and msg.startswith("Ready")
    scene = bpy.context.scene.arap_morph
    assert (scene.detail, scene.mirror_target, scene.pairing, scene.stretch) == (8.0, False, 'AUTO', 'AUTO')
    for name in ("detail", "mirror_target", "pairing", "stretch"):
        assert name in settings.CURVE_SETTINGS
    scene.detail, scene.mirror_target, scene.pairing, scene.stretch = 5.0, True, 'ORDER', 'LOG'

    class Props:
        pass
    props = Props()
    settings.copy_settings(scene, props, settings.CURVE_SETTINGS, use_scene_range=True)
    assert (props.detail, props.mirror_target, props.pairing, props.stretch) == (5.0, True, 'ORDER', 'LOG')


def test_converted_text_morphs_like_the_text(bpy):
    """Text converted to a curve (Object ▸ Convert ▸ Curve) is a curve object with the same outlines:
    the morph of the converted copy has the same mesh as the morph of the text itself."""
    text = text_object(bpy, "B", "B")
    text_object(bpy, "Eight", "8", location=(2, 0, 0))
    conv = text.copy()
    conv.data = text.data.copy()
    conv.name = "Bconv"
    bpy.context.scene.collection.objects.link(conv)
    with bpy.context.temp_override(active_object=conv, selected_objects=[conv], selected_editable_objects=[conv]):
        assert bpy.ops.object.convert(target='CURVE') == {'FINISHED'}
    conv = bpy.data.objects["Bconv"]
    assert conv.type == 'CURVE' and len(conv.data.splines) == 3
    shapes = {}
    for name in ("B", "Bconv"):
        assert bpy.ops.arap_morph.morph_curves(source=name, target="Eight", **KW) == {'FINISHED'}
        new = bpy.context.view_layer.objects.active
        shapes[name] = world_frames(bpy, new, (1, 6, 11))
    for f in (1, 6, 11):
        np.testing.assert_allclose(shapes["Bconv"][f], shapes["B"][f], atol=1e-6)


def test_anchors_need_one_outline_each(bpy):
    text_object(bpy, "Src", "i")
    text_object(bpy, "Tgt", "j", location=(2, 0, 0))
    with pytest.raises(RuntimeError, match=r"Anchors from Selection needs one outline on each side \(source 'Src' "
                                           r"has 2, target 'Tgt' has 2\)"):
        bpy.ops.arap_morph.morph_curves(source="Src", target="Tgt", use_anchors=True, **KW)


def test_text_triangulation_reports_its_pieces_and_can_be_cancelled(bpy, blender):
    """Morph Curves' worker reports the pieces of a text morph as they get done ("B" -> "8":
    three pieces each), and Esc during the triangulation stops it with nothing added to the scene."""
    import sys

    runner = sys.modules[blender.module.__name__ + ".operators.runner"]
    mc = sys.modules[blender.module.__name__ + ".operators.morph_curves"]
    text_object(bpy, "B", "B")
    text_object(bpy, "Eight", "8", location=(2, 0, 0))
    src = bpy.data.objects["B"]
    before = snapshot(bpy)
    captured = []
    real = mc.ARAP_MORPH_OT_morph_curves.compute

    def capture(job, progress, is_cancelled):     # the work prepare() made, then a cancel
        captured.append(job)
        raise mc.MorphCancelled()
    mc.ARAP_MORPH_OT_morph_curves.compute = staticmethod(capture)
    try:
        with bpy.context.temp_override(active_object=src, selected_objects=[src, bpy.data.objects["Eight"]]):
            assert bpy.ops.arap_morph.morph_curves(**KW) == {'CANCELLED'}
    finally:
        mc.ARAP_MORPH_OT_morph_curves.compute = staticmethod(real)
    job = captured[0]
    seen = []
    res = real(job, lambda f=None, text=None: seen.append((f, text)), lambda: False)
    texts = [t for _, t in seen]
    assert "compatible triangulation: triangulated piece 3 of 3" in texts
    fractions = [f for f, _ in seen if f is not None]
    assert fractions == sorted(fractions) and res.n_holes == 2
    stop = runner.Job(work=job.work)
    cancel_after = []

    def progress(f=None, text=None):
        cancel_after.append(text)
        if text and "triangulated piece 1 of 3" in text:
            stop.cancelled = True
    runner.start_worker(stop, lambda j, p, c: real(j, lambda f=None, text=None: (progress(f, text), p(f, text)),
                                                   c)).join(120)
    assert type(stop.error).__name__ == "MorphCancelled"
    assert not any("piece 3 of 3" in (t or "") for t in cancel_after)
    assert snapshot(bpy) == before


def test_the_detail_setting_defaults_to_the_cores_detail(bpy):
    """Morph Curves' Detail and the core's default are one density (the core's benchmarks measure
    what the button gives)."""
    rna = bpy.ops.arap_morph.morph_curves.get_rna_type().properties
    assert rna["detail"].default == core.planar.CompatibleOptions().detail == 8.0
