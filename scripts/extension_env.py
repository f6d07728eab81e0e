"""Run the real ARAP Morph extension in the bpy module: build the zip, install it into an
isolated BLENDER_USER_RESOURCES, enable it.

Used by the demo (scripts/demo.py). bpy may be imported only after
BLENDER_USER_RESOURCES is set, so call start_blender() before anything imports bpy.
"""
import importlib.util
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
REPO = "user_default"
MODULE = f"bl_ext.{REPO}.arap_morph"


def extension_cli():
    """Path of blender_ext.py, the extension CLI shipped inside the bpy wheel."""
    spec = importlib.util.find_spec("bpy")
    if spec is None:
        raise RuntimeError("the bpy module is not installed: run bash scripts/setup_venv.sh first")
    found = sorted(pathlib.Path(spec.origin).parent.glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise RuntimeError("blender_ext.py was not found inside the bpy package")
    return found[-1]


def build_extension(out_dir):
    """Build the extension zip from the repository into out_dir; returns its path."""
    out_dir = pathlib.Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    res = subprocess.run(
        [sys.executable, str(extension_cli()), "build", "--source-dir", str(ROOT), "--output-dir", str(out_dir)],
        capture_output=True, text=True,
    )
    if res.returncode != 0:
        raise RuntimeError(f"building the extension failed:\n{res.stdout}\n{res.stderr}")
    zips = sorted(out_dir.glob("arap_morph-*.zip"))
    if len(zips) != 1:
        raise RuntimeError(f"expected one extension zip in {out_dir}, found {zips}")
    return zips[0]


def start_blender(user_resources):
    """Import bpy with the built extension installed in user_resources and enabled; returns bpy."""
    if "bpy" in sys.modules:
        raise RuntimeError("bpy was imported before BLENDER_USER_RESOURCES could be set")
    user_resources = pathlib.Path(user_resources)
    user_resources.mkdir(parents=True, exist_ok=True)
    os.environ["BLENDER_USER_RESOURCES"] = str(user_resources)
    zip_path = build_extension(user_resources / "build")
    import bpy

    repo_dir = bpy.utils.user_resource("EXTENSIONS", path=REPO, create=True)
    res = subprocess.run(
        [sys.executable, str(extension_cli()), "install-files", "--local-dir", repo_dir, str(zip_path)],
        capture_output=True, text=True,
    )
    if res.returncode != 0:
        raise RuntimeError(f"installing the extension failed:\n{res.stdout}\n{res.stderr}")
    if bpy.ops.preferences.addon_enable(module=MODULE) != {"FINISHED"}:
        raise RuntimeError(f"enabling {MODULE} failed")
    return bpy
