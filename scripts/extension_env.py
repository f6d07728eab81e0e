"""Run the real ARAP Morph extension in the bpy module: build the zip, install it into an
isolated BLENDER_USER_RESOURCES, enable it.

Used by the demo (scripts/demo.py) and the headless-Blender tests (tests/blender/conftest.py).
bpy may be imported only after BLENDER_USER_RESOURCES is set, so call start_blender() before
anything imports bpy.
"""
import importlib.util
import os
import pathlib
import subprocess
import sys
from dataclasses import dataclass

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


@dataclass
class Installed:
    """The running bpy with the extension enabled, and where it came from."""

    bpy: object
    zip: pathlib.Path          # the built extension
    repo_dir: pathlib.Path     # the extensions repository it was installed into
    module: str                # its add-on module name


def install_extension(user_resources, build_dir=None, *, reuse=False) -> Installed:
    """Build the extension, import bpy with BLENDER_USER_RESOURCES = user_resources, install the
    zip into the user extensions repository there and enable it.

    ``reuse``: when an earlier process installed it there already, enable that installation as it
    is (its files and its user folder, e.g. the compiled-kernel cache, stay as a user has them in a
    later session); ``zip`` is then None."""
    if "bpy" in sys.modules:
        raise RuntimeError("bpy was imported before BLENDER_USER_RESOURCES could be set")
    user_resources = pathlib.Path(user_resources)
    user_resources.mkdir(parents=True, exist_ok=True)
    os.environ["BLENDER_USER_RESOURCES"] = str(user_resources)
    installed = reuse and any(user_resources.glob(f"extensions/{REPO}/arap_morph/blender_manifest.toml"))
    zip_path = None if installed else build_extension(build_dir or user_resources / "build")
    import bpy

    repo_dir = pathlib.Path(bpy.utils.user_resource("EXTENSIONS", path=REPO, create=True))
    if not repo_dir.resolve().is_relative_to(user_resources.resolve()):
        raise RuntimeError(f"the extensions repository {repo_dir} is outside {user_resources}")
    if installed:
        if bpy.ops.preferences.addon_enable(module=MODULE) != {"FINISHED"}:
            raise RuntimeError(f"enabling {MODULE} failed")
        return Installed(bpy=bpy, zip=None, repo_dir=repo_dir, module=MODULE)
    res = subprocess.run(
        [sys.executable, str(extension_cli()), "install-files", "--local-dir", str(repo_dir), str(zip_path)],
        capture_output=True, text=True,
    )
    if res.returncode != 0:
        raise RuntimeError(f"installing the extension failed:\n{res.stdout}\n{res.stderr}")
    if bpy.ops.preferences.addon_enable(module=MODULE) != {"FINISHED"}:
        raise RuntimeError(f"enabling {MODULE} failed")
    return Installed(bpy=bpy, zip=zip_path, repo_dir=repo_dir, module=MODULE)


def start_blender(user_resources):
    """Import bpy with the built extension installed in user_resources and enabled; returns bpy."""
    return install_extension(user_resources).bpy
