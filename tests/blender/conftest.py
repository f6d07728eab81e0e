"""Headless-bpy fixtures: build the real extension zip, install it into an isolated
BLENDER_USER_RESOURCES, enable it, and give tests a clean scene.

bpy can be imported once per process and only after BLENDER_USER_RESOURCES is set, so every test
that needs Blender lives in this folder and gets bpy from the session fixture ``blender``.
Everything skips cleanly when the bpy module is not installed.
"""
from __future__ import annotations

import importlib.util
import os
import pathlib
import subprocess
import sys
import types

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
REPO = "user_default"
MODULE = f"bl_ext.{REPO}.arap_morph"


def _bpy_spec():
    try:
        return importlib.util.find_spec("bpy")
    except (ImportError, ValueError):
        return None


HAVE_BPY = _bpy_spec() is not None


def blender_ext_cli() -> pathlib.Path:
    """The extension CLI shipped inside the bpy wheel."""
    spec = _bpy_spec()
    base = pathlib.Path(spec.origin).parent
    found = sorted(base.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        pytest.skip("blender_ext.py not found in the bpy package")
    return found[-1]


def build_extension(out_dir: pathlib.Path) -> pathlib.Path:
    cli = blender_ext_cli()
    res = subprocess.run([sys.executable, str(cli), "build", "--source-dir", str(ROOT),
                          "--output-dir", str(out_dir)], capture_output=True, text=True)
    assert res.returncode == 0, f"build failed:\n{res.stdout}\n{res.stderr}"
    zips = sorted(out_dir.glob("arap_morph-*.zip"))
    assert len(zips) == 1, zips
    return zips[0]


@pytest.fixture(scope="session")
def blender(tmp_path_factory):
    """bpy with the built ARAP Morph extension installed and enabled (session-wide)."""
    if not HAVE_BPY:
        pytest.skip("the bpy module is not installed")
    if "bpy" in sys.modules:
        pytest.skip("bpy was imported before BLENDER_USER_RESOURCES could be set")
    user_res = tmp_path_factory.mktemp("blender_user_resources")
    os.environ["BLENDER_USER_RESOURCES"] = str(user_res)
    zip_path = build_extension(tmp_path_factory.mktemp("extension_build"))
    import bpy  # noqa: E402  (after BLENDER_USER_RESOURCES)

    repo_dir = bpy.utils.user_resource('EXTENSIONS', path=REPO, create=True)
    assert pathlib.Path(repo_dir).resolve().is_relative_to(user_res.resolve()), repo_dir
    res = subprocess.run([sys.executable, str(blender_ext_cli()), "install-files", "--local-dir",
                          repo_dir, str(zip_path)], capture_output=True, text=True)
    assert res.returncode == 0, f"install-files failed:\n{res.stdout}\n{res.stderr}"
    assert bpy.ops.preferences.addon_enable(module=MODULE) == {'FINISHED'}
    module = sys.modules[MODULE]
    cache = user_res / "arap_cache"
    cache.mkdir()
    ns = types.SimpleNamespace(bpy=bpy, module=module, zip=zip_path, user_resources=user_res,
                               repo_dir=pathlib.Path(repo_dir), cache_dir=cache)
    yield ns
    bpy.ops.preferences.addon_disable(module=MODULE)


@pytest.fixture
def bpy(blender):
    """bpy with an empty scene (all objects and their data removed)."""
    b = blender.bpy
    b.ops.wm.read_homefile(use_empty=True)
    for coll in (b.data.objects, b.data.meshes, b.data.curves, b.data.actions, b.data.materials):
        for item in list(coll):
            coll.remove(item)
    b.context.preferences.addons[MODULE].preferences.cache_folder = str(blender.cache_dir)
    scene = b.context.scene
    scene.frame_start, scene.frame_end = 1, 250
    scene.frame_set(1)
    return b
