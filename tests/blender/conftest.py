"""Headless-bpy fixtures: build the real extension zip, install it into an isolated
BLENDER_USER_RESOURCES, enable it (scripts/extension_env.py), and give tests a clean scene.

bpy can be imported once per process and only after BLENDER_USER_RESOURCES is set, so every test
that needs Blender lives in this folder and gets bpy from the session fixture ``blender``.
Everything skips cleanly when the bpy module is not installed.
"""
from __future__ import annotations

import importlib.util
import pathlib
import sys
import types

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import extension_env  # noqa: E402

MODULE = extension_env.MODULE


def _bpy_spec():
    try:
        return importlib.util.find_spec("bpy")
    except (ImportError, ValueError):
        return None


HAVE_BPY = _bpy_spec() is not None


@pytest.fixture(scope="session")
def blender(tmp_path_factory):
    """bpy with the built ARAP Morph extension installed and enabled (session-wide)."""
    if not HAVE_BPY:
        pytest.skip("the bpy module is not installed")
    if "bpy" in sys.modules:
        pytest.skip("bpy was imported before BLENDER_USER_RESOURCES could be set")
    user_res = tmp_path_factory.mktemp("blender_user_resources")
    installed = extension_env.install_extension(user_res, tmp_path_factory.mktemp("extension_build"))
    bpy = installed.bpy
    cache = user_res / "arap_cache"
    cache.mkdir()
    ns = types.SimpleNamespace(bpy=bpy, module=sys.modules[MODULE], zip=installed.zip, user_resources=user_res,
                               repo_dir=installed.repo_dir, cache_dir=cache)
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


@pytest.fixture
def pair(bpy):
    """Two closed tubes of 34 vertices, 'A' and 'B' (B stretched along z, 2 units to the right)."""
    from bhelpers import mesh_object, tube
    v, f = tube(rings=4, segments=8)
    a = mesh_object(bpy, "A", v, f)
    b = mesh_object(bpy, "B", v * [1.0, 1.0, 1.3], f, location=(2, 0, 0))
    return a, b
