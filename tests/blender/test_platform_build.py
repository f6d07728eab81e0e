"""The per-platform build (scripts/build_extension.sh): bundled scipy/pytetwild wheels get installed by
Blender itself. Runs only when the linux-x64 wheels are already in wheels/ (no network in tests)."""
import os
import platform
import subprocess
import sys
import textwrap
import zipfile

import pytest
from bhelpers import ROOT

WHEELS = ROOT / "wheels" / "linux-x64"


@pytest.mark.slow
def test_linux_package_bundles_and_installs_wheels(tmp_path):
    import importlib.util
    if importlib.util.find_spec("bpy") is None:
        pytest.skip("the bpy module is not installed")
    if not (sys.platform.startswith("linux") and platform.machine() == "x86_64"):
        pytest.skip("linux-x64 only")
    if not (list(WHEELS.glob("scipy-*.whl")) and list(WHEELS.glob("pytetwild-*.whl"))):
        pytest.skip("run scripts/build_extension.sh once to fetch the wheels")
    out = tmp_path / "dist"
    env = dict(os.environ, PLATFORMS="linux-x64", OUT=str(out), PYTHON=sys.executable)
    res = subprocess.run(["bash", str(ROOT / "scripts" / "build_extension.sh")], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout + res.stderr
    (pkg,) = out.glob("arap_morph-*-linux_x64.zip")
    names = zipfile.ZipFile(pkg).namelist()
    assert any(n.startswith("wheels/scipy-") for n in names)
    assert any(n.startswith("wheels/pytetwild-") for n in names)
    bundles_numba = bool(list(WHEELS.glob("numba-*.whl")))
    if bundles_numba:  # the compiled per-frame pass
        assert any(n.startswith("wheels/numba-") for n in names)
        assert any(n.startswith("wheels/llvmlite-") for n in names)
    assert not any(n.startswith(("tests/", "bench/", "docs/", "scripts/", ".ci/")) for n in names)
    manifest = zipfile.ZipFile(pkg).read("blender_manifest.toml").decode()
    assert 'platforms = ["linux-x64"]' in manifest
    user = tmp_path / "user"
    code = textwrap.dedent(f"""
        import os, sys
        os.environ["BLENDER_USER_RESOURCES"] = {str(user)!r}
        import bpy
        r = bpy.ops.extensions.package_install_files(filepath={str(pkg)!r}, repo="user_default",
                                                     enable_on_install=True)
        assert r == {{'FINISHED'}}, r
        assert "bl_ext.user_default.arap_morph" in bpy.context.preferences.addons
        site = os.path.join({str(user)!r}, "extensions", ".local", "lib", "python3.11", "site-packages")
        print(sorted(os.listdir(site)))
        if {bundles_numba!r}:  # the bundled numba compiles the engine's pass inside Blender
            from bl_ext.user_default.arap_morph import core
            from bl_ext.user_default.arap_morph.core.engine.primitives import triangle_grid
            p, t = triangle_grid(5, 4)
            m = core.ARAPInterpolator(p, p * [2.0, 1.0], t, kernel="compiled")
            assert m.kernel == "compiled" and abs(m(1.0) - p * [2.0, 1.0]).max() < 1e-9
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "'scipy'" in res.stdout and "'pytetwild'" in res.stdout
    if bundles_numba:
        assert "'numba'" in res.stdout and "'llvmlite'" in res.stdout
