"""ARAP Morph demo: morph built-in sample shapes in Blender and compare ARAP with linear blending.

Runs the real extension in the bpy module (built, installed into a temporary
BLENDER_USER_RESOURCES, enabled) on three sample pairs:

* 2D: two outlines from the 2D Shape Structure dataset (MIT), elephant trunk down ->
  trunk up, the target also rearing up on its hind legs, as curve objects, morphed
  with Object > Animation > Morph Curves (ARAP);
* 3D: the paper's bent "cigar" (Fig. 14), a Blender UV sphere stretched along x and
  bent with a Simple Deform modifier, morphed through its tetrahedralised interior;
* 3D: the cragl cylinder (MIT) through three poses (straight, bent, bent the other way), one smooth
  path with Morph Sequence, baked to a point cache;
* text: the word "ARAP" typed into "ROAD" (two text objects of Blender's built-in font: four letters
  with one hole each), morphed with Morph Curves.

Writes into the output folder (default out/demo): arap_morph_demo.blend with the
baked morphs ready to play (camera, light, frame range), the .pc2 point cache, and
PNG filmstrips rendered with Cycles on the CPU (linear blending above ARAP at
t = 0, 0.25, 0.5, 0.75, 1; the 2D pair extrapolated to t = -0.5 and 1.5 as in
Fig. 13). Prints a table per pair.
"""
import argparse
import pathlib
import sys
import tempfile
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

from core import (  # noqa: E402
    ARAPInterpolator,
    VolumeMorph,
    VolumeSequence,
    compatible_triangulation_from_contours,
    flip_free_interpolator,
    read_obj,
)
from core.engine.sequence_playback import PiecewiseLinearPath  # noqa: E402

TS = (0.0, 0.25, 0.5, 0.75, 1.0)
TS_EXTRA = (-0.5, 0.0, 1.0, 1.5)
WORDS = ("ARAP", "ROAD")
POLYGONS = ROOT / "tests" / "data" / "2d" / "shape_structure_2d"
CYLINDER = ROOT / "tests" / "data" / "3d" / "cragl_cylinder"
PAIR_2D = ("elephant-16", "elephant-19")  # trunk hanging -> trunk raised and curled
REAR_2D = -75.0  # degrees: the target elephant also rears up on its hind legs (a circus trick)


class Progress:
    """One line per step with the elapsed time, so a long run shows where it is."""

    def __init__(self, total):
        self.total, self.k, self.t0 = total, 0, time.perf_counter()

    def __call__(self, msg):
        self.k += 1
        print(f"[{self.k:>2}/{self.total}] {time.perf_counter() - self.t0:6.1f} s  {msg}", flush=True)


def load_polygon(name):
    path = POLYGONS / f"{name}_points.txt"
    if not path.exists():
        raise SystemExit(f"sample polygon {path} is missing from the repository")
    return np.loadtxt(path)


def stats(name, morph, linear, simplices, frame_fn, tet_counts=None):
    """Table row: sizes, precompute/per-frame times, flips and rigidity of ARAP vs linear."""
    inner = np.linspace(0.1, 0.9, 9)
    t0 = time.perf_counter()
    for t in inner:
        frame_fn(t)
    per_frame = (time.perf_counter() - t0) / len(inner)
    fa = [morph.flipped(t) for t in inner]
    fl = [linear.flipped(t) for t in inner]
    ra = [morph.rigidity(t) for t in inner]
    rl = [morph.rigidity(linear(t)) for t in inner]
    return {
        "pair": name, "vertices": morph(0.0).shape[0], "simplices": len(simplices),
        "frame_ms": per_frame * 1e3, "flip_arap": max(fa), "flip_lin": max(fl),
        "rig_arap": float(np.mean(ra)), "rig_lin": float(np.mean(rl)),
    }


def arap2_flips(morph):
    """Flipped triangles at the extrapolated t = -0.5 and 1.5."""
    return tuple(int(morph.flipped(t)) for t in (-0.5, 1.5))


def print_table(rows):
    print()
    print("Per pair: simplices are triangles (2D) or tetrahedra (3D); flipped = most flipped simplices at any")
    print("t in 0.1..0.9; rigidity = mean over those t of the weighted mean ||B - nearest rotation||^2.")
    hdr = (f"{'pair':<26} {'vertices':>8} {'simplices':>9} {'precompute s':>12} {'ms/frame':>9} | "
           f"{'flipped ARAP':>12} {'linear':>7} | {'rigidity ARAP':>13} {'linear':>8} {'ratio':>6}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        ratio = r["rig_lin"] / r["rig_arap"] if r["rig_arap"] > 0 else float("inf")
        print(f"{r['pair']:<26} {r['vertices']:>8} {r['simplices']:>9} {r['precompute_s']:>12.2f} "
              f"{r['frame_ms']:>9.2f} | {r['flip_arap']:>12} {r['flip_lin']:>7} | "
              f"{r['rig_arap']:>13.4f} {r['rig_lin']:>8.4f} {ratio:>6.1f}")


# ------------------------------------------------------------------------------ Blender side
def select_only(bpy, objs, active):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = active


def run_operator(bpy, op, **kw):
    with bpy.context.temp_override(scene=bpy.context.scene, view_layer=bpy.context.view_layer):
        res = op(**kw)
    if res != {"FINISHED"}:
        raise SystemExit(f"{op.idname()} did not finish: {res}")
    return bpy.context.view_layer.objects.active


def hide(objs):
    for o in objs:
        o.hide_set(True)
        o.hide_render = True


def curve_object(bpy, name, pts, location):
    cu = bpy.data.curves.new(name, "CURVE")
    cu.dimensions = "2D"
    sp = cu.splines.new("POLY")
    sp.points.add(len(pts) - 1)
    co = np.c_[pts, np.zeros(len(pts)), np.ones(len(pts))].astype(np.float32)
    sp.points.foreach_set("co", co.ravel())
    sp.use_cyclic_u = True
    ob = bpy.data.objects.new(name, cu)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def cigar_objects(bpy, location, quick):
    """Fig. 14's cigar: a UV sphere stretched along x; the target bent 270 degrees by a Simple Deform
    modifier, left unapplied: the morph ends at the target as the viewport shows it."""
    segs, rings = (16, 12) if quick else (24, 32)
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segs, ring_count=rings, radius=1.0, location=(0, 0, 0),
                                         rotation=(0.0, np.pi / 2, 0.0))
    src = bpy.context.active_object
    src.name = "Cigar source"
    src.scale = (0.55, 0.55, 3.0)  # local z (the poles) becomes world x
    with bpy.context.temp_override(active_object=src, selected_editable_objects=[src], object=src):
        bpy.ops.object.transform_apply(location=False, rotation=True, scale=True)
    tgt = src.copy()
    tgt.data = src.data.copy()
    tgt.name = tgt.data.name = "Cigar target"
    bpy.context.scene.collection.objects.link(tgt)
    mod = tgt.modifiers.new("bend", "SIMPLE_DEFORM")
    mod.deform_method = "BEND"
    mod.deform_axis = "Z"
    mod.angle = np.deg2rad(270.0)
    for o in (src, tgt):
        o.location = location
    return src, tgt


def obj_objects(bpy, name, paths, location):
    """One mesh object per OBJ file, named '<name> key <i>'."""
    import demo_scene

    objs = []
    for i, path in enumerate(paths):
        v, f = read_obj(path)
        me = demo_scene.mesh_from_arrays(bpy, f"{name} key {i}", v, f)
        ob = bpy.data.objects.new(me.name, me)
        ob.location = location
        bpy.context.scene.collection.objects.link(ob)
        objs.append(ob)
    return objs


def world_vertices(bpy, obj):
    """World positions of the object as the viewport shows it (modifiers, shape keys applied)."""
    ev = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    me = ev.to_mesh()
    co = np.empty(3 * len(me.vertices), np.float32)
    me.vertices.foreach_get("co", co)
    ev.to_mesh_clear()
    m = np.array(obj.matrix_world)
    return co.reshape(-1, 3).astype(np.float64) @ m[:3, :3].T + m[:3, 3]


def shown_at(bpy, obj, ts, frame_end):
    """World positions of a baked result as Blender plays it at the morph parameters ``ts`` (the
    Morph control t is keyed 0 at frame 1 and 1 at ``frame_end``)."""
    scene, out = bpy.context.scene, []
    for t in ts:
        f = 1.0 + t * (frame_end - 1)
        scene.frame_set(int(np.floor(f)), subframe=float(f - np.floor(f)))
        out.append(world_vertices(bpy, obj))
    scene.frame_set(1)
    return np.array(out)


def triangles_of(obj):
    me = obj.data
    me.calc_loop_triangles()
    t = np.empty(3 * len(me.loop_triangles), np.int32)
    me.loop_triangles.foreach_get("vertices", t)
    return t.reshape(-1, 3)


def morph_3d_pair(bpy, step, key, label, src, tgt, mode, output, frame_end, out, width, samples):
    """Core figures, the operator's bake and the filmstrip for one pair of mesh objects; returns the table row."""
    import demo_scene

    p, q, f = world_vertices(bpy, src), world_vertices(bpy, tgt), triangles_of(src)
    t0 = time.perf_counter()
    vm = VolumeMorph(p, q, f, mode=mode)
    pre = time.perf_counter() - t0
    lin = ARAPInterpolator(vm.tet_source, vm.tet_target, vm.tets, rotation="linear", allow_flipped=True)
    row = stats(label, vm.tet_morph, lin, vm.tets, vm)
    row["precompute_s"] = pre
    what = "shape keys" if output == "SHAPE_KEYS" else "a point cache (.pc2 + Mesh Cache modifier)"
    step(f"3D {key}: baking {what} with Morph Meshes")
    select_only(bpy, [src, tgt], src)
    run_operator(bpy, bpy.ops.arap_morph.morph_meshes, source=src.name, target=tgt.name, output=output,
                 frame_start=1, frame_end=frame_end, mode=mode.upper())
    hide([src, tgt])
    step(f"3D {key}: rendering the filmstrip")
    lin_surface = np.array([(1 - t) * p + t * q for t in TS])
    demo_scene.filmstrip(bpy, f"Filmstrip {key}", [("linear", lin_surface), ("ARAP", vm.frames(TS))], f, TS,
                         out / f"filmstrip_{key}.png", width=width, samples=samples)
    return row


class PiecewiseLinear(PiecewiseLinearPath):
    """Linear vertex blending between neighbouring keys, measured like the sequence (flips from K_0)."""

    def __init__(self, sequence, keys, times):
        super().__init__(keys, times)
        self.sequence = sequence

    def flipped(self, t):
        return self.sequence.flipped(self(t))


def sequence_exhibit(bpy, step, keys, mode, frame_end, out, width, samples):
    """Morph Sequence through the key objects (point cache); table row and filmstrip against the
    piecewise-linear blend through the same keys."""
    import demo_scene

    P = np.array([world_vertices(bpy, k) for k in keys])
    f = triangles_of(keys[0])
    times = np.linspace(0.0, 1.0, len(keys))
    t0 = time.perf_counter()
    seq = VolumeSequence(list(P), f, times, mode=mode)
    pre = time.perf_counter() - t0
    lin = PiecewiseLinear(seq.tet_sequence, seq.tet_keys, times)
    row = stats("3D cylinder, 3-pose sequence", seq.tet_sequence, lin, seq.tets, seq)
    row["precompute_s"] = pre
    step("3D cylinder: baking a point cache with Morph Sequence")
    select_only(bpy, keys, keys[0])
    run_operator(bpy, bpy.ops.arap_morph.morph_sequence, mode=mode.upper(), output="POINT_CACHE",
                 frame_start=1, frame_end=frame_end)
    result = bpy.context.view_layer.objects.active
    hide(keys)
    step("3D cylinder: rendering the filmstrip")
    piecewise = np.array([np.interp(t, times, np.arange(len(times))) for t in TS])
    lo = np.minimum(np.floor(piecewise).astype(int), len(keys) - 2)
    lin_surface = np.array([(1 - (u - i)) * P[i] + (u - i) * P[i + 1] for u, i in zip(piecewise, lo)])
    demo_scene.filmstrip(bpy, "Filmstrip cylinder", [("linear", lin_surface), ("ARAP", shown_at(bpy, result, TS,
                                                                                                 frame_end))],
                         f, TS, out / "filmstrip_cylinder.png", width=width, samples=samples)
    return row


def text_exhibit(bpy, step, location, frame_end, out, width, samples):
    """Two text objects morphed with Morph Curves (letters paired by position, holes cut); table row
    and filmstrip against linear blending of the same compatible mesh."""
    import demo_scene

    texts = []
    for i, word in enumerate(WORDS):
        cu = bpy.data.curves.new(f"Word {word}", "FONT")
        cu.body = word
        cu.align_x, cu.align_y = "CENTER", "CENTER"
        ob = bpy.data.objects.new(f"Word {word}", cu)
        ob.location = location
        ob.scale = (2.5, 2.5, 2.5)
        bpy.context.scene.collection.objects.link(ob)
        texts.append(ob)
    select_only(bpy, texts, texts[0])
    t0 = time.perf_counter()
    run_operator(bpy, bpy.ops.arap_morph.morph_curves, source=texts[0].name, target=texts[1].name,
                 output="SHAPE_KEYS", frame_start=1, frame_end=frame_end)
    pre = time.perf_counter() - t0
    result = bpy.context.view_layer.objects.active
    hide(texts)
    shown = shown_at(bpy, result, (0.0, 1.0), frame_end)
    f = triangles_of(result)
    m = np.array(result.matrix_world)
    plane = np.linalg.inv(m[:3, :3])  # the words lie in the result's local xy plane
    src2, tgt2 = (((x - m[:3, 3]) @ plane.T)[:, :2] for x in shown)
    record = result["arap_morph"]  # the variant the bake played
    morph = ARAPInterpolator(src2, tgt2, f, symmetric=bool(record["symmetric"]), stretch=record["stretch"],
                             weighting=record["weighting"])
    lin = ARAPInterpolator(src2, tgt2, f, rotation="linear", allow_flipped=True)
    row = stats(f"text '{WORDS[0]}'->'{WORDS[1]}'", morph, lin, f, morph)
    row["precompute_s"] = pre
    step("text: rendering the filmstrip")
    demo_scene.filmstrip(bpy, "Filmstrip text", [("linear", lin.frames(TS)), ("ARAP", morph.frames(TS))], f, TS,
                         out / "filmstrip_text.png", width=width, samples=samples, flat=True)
    return row


def setup_main_scene(bpy, frame_end, centres):
    """Frame range, camera, sun, a studio world and a colour for the baked morph objects."""
    import demo_scene
    import mathutils

    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, frame_end
    scene.render.fps = 24
    scene.render.resolution_x, scene.render.resolution_y = 1920, 1080
    xs = [c[0] for c in centres]
    mid = np.array([(min(xs) + max(xs)) / 2, 0.0, 0.0])
    cam = bpy.data.cameras.new("Demo camera")
    cam.lens = 30
    cam_ob = bpy.data.objects.new("Demo camera", cam)
    span = max(xs) - min(xs) + 9.0
    cam_ob.location = mid + [0.0, -0.9 * span, 0.55 * span]
    direction = mid - np.array(cam_ob.location)  # aim at the middle of the row
    cam_ob.rotation_euler = mathutils.Vector(direction.tolist()).to_track_quat("-Z", "Y").to_euler()
    scene.collection.objects.link(cam_ob)
    scene.camera = cam_ob
    sun = bpy.data.lights.new("Demo sun", "SUN")
    sun.energy = 4.0
    sun_ob = bpy.data.objects.new("Demo sun", sun)
    sun_ob.rotation_euler = (0.7, 0.2, 0.4)
    scene.collection.objects.link(sun_ob)
    scene.world = demo_scene.studio_world(bpy, "Demo world", light=0.4)
    mat = demo_scene.material(bpy, "ARAP morph", demo_scene.ROW_COLOURS["ARAP"])
    for ob in scene.objects:
        if "arap_morph" in ob and not ob.data.materials:
            ob.data.materials.append(mat)
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 32
    scene.view_settings.view_transform = "Standard"


# ------------------------------------------------------------------------------ main
def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "demo"), help="output folder (default: out/demo)")
    ap.add_argument("--quick", action="store_true", help="small sizes and fast renders (for the tests)")
    ap.add_argument("--samples", type=int, default=None, help="Cycles samples per pixel")
    ap.add_argument("--width", type=int, default=None, help="picture width in pixels (default 1600; quick 480)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    # a re-run replaces what the demo wrote before (the extension never overwrites a .pc2 itself)
    for old in [*out.glob("*.pc2"), *out.glob("*.png"), out / "arap_morph_demo.blend"]:
        old.unlink(missing_ok=True)
    quick = args.quick
    samples = args.samples or (4 if quick else 24)
    width = args.width or (480 if quick else 1600)
    frame_end = 24 if quick else 72
    step = Progress(16)
    print(f"ARAP Morph demo -> {out}{' (quick mode)' if quick else ''}")

    from extension_env import start_blender

    tmp = tempfile.TemporaryDirectory(prefix="arap_morph_demo_")
    step("building and enabling the ARAP Morph extension")
    bpy = start_blender(pathlib.Path(tmp.name) / "user_resources")
    import demo_scene

    bpy.ops.wm.read_homefile(use_empty=True)  # keeps the preferences (the enabled extension)
    bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backups in the output
    blend = out / "arap_morph_demo.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))  # so that // paths (point cache) land in out/
    rows = []
    centres = [(-13.5, 0.0, 0.0), (-4.5, 0.0, 0.0), (4.5, 0.0, 0.0), (13.5, 0.0, 0.0)]

    # ---- 2D pair ------------------------------------------------------------------
    step(f"2D: {PAIR_2D[0]} -> {PAIR_2D[1]}: correspondence and compatible triangulation")
    a, b = (load_polygon(n) * 6.0 for n in PAIR_2D)
    g = np.deg2rad(REAR_2D)
    b = (b - b.mean(0)) @ np.array([[np.cos(g), np.sin(g)], [-np.sin(g), np.cos(g)]]) + b.mean(0)
    t0 = time.perf_counter()
    ct = compatible_triangulation_from_contours(a, b)
    choice = flip_free_interpolator(ct.source_points, ct.target_points, ct.triangles)  # the operator's default
    arap2, arap2_extra = choice.interpolator, choice.morph  # in between; any t (rotations refitted outside)
    arap2_lin_stretch = ct.interpolator(stretch="linear")  # the paper's (1-t)I + tS also outside [0, 1]
    arap2_log_closed = ct.interpolator(stretch="log")  # log stretch, closed form (no rotation refit)
    pre = time.perf_counter() - t0
    lin2 = ARAPInterpolator(ct.source_points, ct.target_points, ct.triangles, rotation="linear")
    row = stats(f"2D {PAIR_2D[0]}->{PAIR_2D[1]} rearing", arap2, lin2, ct.triangles, arap2)
    row["precompute_s"] = pre
    rows.append(row)
    extrapolated = {"ARAP, linear stretch": arap2_flips(arap2_lin_stretch),
                    "ARAP, log stretch, closed form": arap2_flips(arap2_log_closed),
                    "ARAP, default (auto)": arap2_flips(arap2_extra),
                    "linear blending": arap2_flips(lin2)}
    step("2D: baking shape keys with Morph Curves")
    ca = curve_object(bpy, "Elephant source", a - a.mean(0), centres[0])
    cb = curve_object(bpy, "Elephant target", b - b.mean(0), centres[0])
    select_only(bpy, [ca, cb], ca)
    run_operator(bpy, bpy.ops.arap_morph.morph_curves, source=ca.name, target=cb.name, output="SHAPE_KEYS",
                 frame_start=1, frame_end=frame_end)
    hide([ca, cb])
    step("2D: rendering the filmstrip and the extrapolation")
    demo_scene.filmstrip(bpy, "Filmstrip 2D", [("linear", lin2.frames(TS)), ("ARAP", arap2.frames(TS))],
                         ct.triangles, TS, out / "filmstrip_2d.png", width=width, samples=samples, flat=True)
    demo_scene.filmstrip(bpy, "Extrapolation 2D", [("linear", lin2.frames(TS_EXTRA)),
                                                   ("linear S", arap2_lin_stretch.frames(TS_EXTRA)),
                                                   ("ARAP", arap2_extra.frames(TS_EXTRA))],
                         ct.triangles, TS_EXTRA, out / "extrapolation_2d.png", width=width * 4 // 5,
                         samples=samples, flat=True)

    # ---- 3D pairs ------------------------------------------------------------------
    mode = "surface" if quick else "volume"
    step(f"3D: bent cigar (Fig. 14), {mode} mode")
    src, tgt = cigar_objects(bpy, centres[1], quick)
    rows.append(morph_3d_pair(bpy, step, "cigar", "3D cigar bent 270 deg", src, tgt, mode, "SHAPE_KEYS",
                              frame_end, out, width, samples))
    step(f"3D: cragl cylinder through three poses (Morph Sequence), {mode} mode")
    poses = [CYLINDER / "cylinder.obj", *(CYLINDER / "poses-2" / f"cylinder-{i}.obj" for i in (2, 4))]
    keys = obj_objects(bpy, "Cylinder", poses, centres[2])
    rows.append(sequence_exhibit(bpy, step, keys, mode, frame_end, out, width, samples))

    # ---- text ------------------------------------------------------------------------
    step(f"text: '{WORDS[0]}' -> '{WORDS[1]}' with Morph Curves")
    rows.append(text_exhibit(bpy, step, centres[3], frame_end, out, width, samples))

    # ---- the .blend -----------------------------------------------------------------
    step("saving the .blend (camera, light, frame range set)")
    setup_main_scene(bpy, frame_end, centres)
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    step("done")
    print_table(rows)
    print("\n2D extrapolation: flipped triangles at t = -0.5 / 1.5")
    for name, (lo, hi) in extrapolated.items():
        print(f"  {name:<32} {lo:>5} / {hi}")
    print(f"\nWrote {blend.name}, {', '.join(sorted(p.name for p in out.glob('*.png')))}, "
          f"{', '.join(sorted(p.name for p in out.glob('*.pc2')))} in {out}")
    print("Open the .blend in Blender and press Play; or render: blender -b out/demo/arap_morph_demo.blend -a")
    tmp.cleanup()


if __name__ == "__main__":
    main()
