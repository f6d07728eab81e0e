"""The README's main job: the demo runs (quick mode) and writes a real .blend, point cache and pictures.

The demo and the inspection of its output run in subprocesses, each with its own bpy.
"""
import importlib.util
import json
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(importlib.util.find_spec("bpy") is None, reason="the bpy module is not installed")

QUICK_WIDTH = 480
PICTURES = {
    "filmstrip_2d.png": QUICK_WIDTH,
    "extrapolation_2d.png": QUICK_WIDTH * 4 // 5,
    "filmstrip_cigar.png": QUICK_WIDTH,
    "filmstrip_cylinder.png": QUICK_WIDTH,
    "filmstrip_text.png": QUICK_WIDTH,
}

INSPECT = r"""
import json, sys
import bpy
import numpy as np
out = {}
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
sc = bpy.data.scenes["Scene"]
out["frame_range"] = [sc.frame_start, sc.frame_end]
out["camera"] = sc.camera.name if sc.camera else None
out["lights"] = [o.name for o in sc.objects if o.type == "LIGHT"]
objs = {}
for o in sc.objects:
    if "arap_morph" not in o:
        continue
    e = {"vertices": len(o.data.vertices), "hidden": o.hide_render}
    sk = o.data.shape_keys
    if sk is not None:
        e["keys"] = len(sk.key_blocks)
        e["animated"] = bool(sk.animation_data and len(sk.animation_data.drivers))
        e["t_keyed"] = bool(o.animation_data and o.animation_data.action)
    e["mesh_cache"] = [m.filepath for m in o.modifiers if m.type == "MESH_CACHE"]
    # the evaluated mesh moves between the first and the last frame
    co = []
    for f in (sc.frame_start, sc.frame_end):
        sc.frame_set(f)
        ev = o.evaluated_get(bpy.context.evaluated_depsgraph_get()).to_mesh()
        a = np.empty(3 * len(ev.vertices)); ev.vertices.foreach_get("co", a); co.append(a)
    e["moves"] = float(np.abs(co[1] - co[0]).max())
    objs[o.name] = e
out["morphs"] = objs
images = {}
for path in sys.argv[2:]:
    im = bpy.data.images.load(path)
    px = np.array(im.pixels[:]).reshape(-1, 4)
    images[path] = {"size": list(im.size), "std": float(px[:, :3].std()),
                    "ink": float((px[:, :3].mean(1) < 0.9).mean())}
out["images"] = images
print("RESULT " + json.dumps(out))
"""


@pytest.fixture(scope="module")
def demo_output(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "demo.py"), "--quick", "--out", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return out, res.stdout


def test_demo_prints_a_table_per_pair_and_progress(demo_output):
    _, stdout = demo_output
    assert "[ 1/" in stdout and "done" in stdout
    for pair in ("2D elephant-16->elephant-19", "3D cigar", "3D cylinder, 3-pose sequence", "text 'ARAP'->'ROAD'"):
        line = next(ln for ln in stdout.splitlines() if ln.startswith(pair))
        cols = line.split("|")
        flips_arap = int(cols[1].split()[0])
        assert flips_arap == 0, line  # ARAP never flips a simplex in the demo pairs
        rig_arap, rig_lin = (float(x) for x in cols[2].split()[:2])
        assert rig_arap <= rig_lin * 1.05, line  # ARAP is at least as rigid as linear blending


def test_demo_writes_blend_point_cache_and_pictures(demo_output):
    out, _ = demo_output
    blend = out / "arap_morph_demo.blend"
    assert blend.is_file()
    caches = list(out.glob("*.pc2"))
    assert len(caches) == 1 and caches[0].stat().st_size > 32
    assert caches[0].read_bytes()[:12] == b"POINTCACHE2\0"
    for name in PICTURES:
        assert (out / name).is_file(), name


def test_blend_opens_with_the_baked_morphs_and_pictures_are_real(demo_output):
    out, _ = demo_output
    pics = [str(out / n) for n in PICTURES]
    res = subprocess.run([sys.executable, "-c", INSPECT, str(out / "arap_morph_demo.blend"), *pics],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    info = json.loads(next(ln for ln in res.stdout.splitlines() if ln.startswith("RESULT "))[7:])
    assert info["camera"] and info["lights"]
    assert info["frame_range"] == [1, 24]
    morphs = info["morphs"]
    assert len(morphs) == 4, morphs
    keyed = [m for m in morphs.values() if m.get("animated")]
    cached = [m for m in morphs.values() if m["mesh_cache"]]
    # basis + a few in-betweens driven by the Morph control t, which is keyed over the frame range
    assert len(keyed) == 3 and all(3 <= m["keys"] <= 1 + 48 and m["t_keyed"] for m in keyed)
    assert len(cached) == 1 and cached[0]["mesh_cache"][0].startswith("//")
    assert all(m["moves"] > 0.1 and not m["hidden"] for m in morphs.values())
    for path, im in info["images"].items():
        name = pathlib.Path(path).name
        w, h = im["size"]
        assert w == PICTURES[name] and 0.1 < h / w < 0.8, (name, im)
        assert im["std"] > 0.05, (name, im)  # not blank
        assert 0.03 < im["ink"] < 0.8, (name, im)  # shapes drawn on a white background


def test_default_stretch_extrapolates_with_fewer_flips(demo_output):
    """The extrapolation picture's rows: the default (log stretch outside [0, 1], rotations
    refitted) folds less than the paper's linear stretch at t = -0.5 and 1.5, and no more than the
    closed form with the log stretch."""
    _, stdout = demo_output
    flips = {}
    for name in ("ARAP, linear stretch", "ARAP, log stretch, closed form", "ARAP, default (auto)"):
        line = next(ln for ln in stdout.splitlines() if ln.strip().startswith(name))
        lo, hi = line[len(line.split("  ")[0]) + 2:].replace("/", " ").split()[-2:]
        flips[name] = (int(lo), int(hi))
    default, paper = flips["ARAP, default (auto)"], flips["ARAP, linear stretch"]
    closed = flips["ARAP, log stretch, closed form"]
    assert default[0] < paper[0] and default[1] < paper[1], flips
    assert default[0] <= closed[0] and default[1] <= closed[1], flips
