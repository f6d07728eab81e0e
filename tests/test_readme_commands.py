"""The README's batch commands work as written (with the bpy module), in order."""
import importlib.util
import pathlib
import shlex
import subprocess
import sys

import pytest
from datapaths import ROOT

pytestmark = pytest.mark.skipif(importlib.util.find_spec("bpy") is None, reason="the bpy module is not installed")
PREFIX = ".venv/bin/python scripts/arap_morph_batch.py "


def readme_batch_commands():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip().startswith(PREFIX)]


def test_readme_shows_batch_commands():
    cmds = readme_batch_commands()
    assert len(cmds) >= 2 and any("--obj" in c for c in cmds) and any("--blend" in c for c in cmds)


def test_readme_batch_commands_run(tmp_path):
    out = tmp_path / "out"
    for cmd in readme_batch_commands():
        args = shlex.split(cmd)[1:]  # drop .venv/bin/python: use this interpreter
        args = [str(out / a[4:]) if a.startswith("out/") else a for a in args]
        res = subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, f"{cmd}\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"
        written = [args[i + 1] for i, a in enumerate(args) if a in ("--output-blend", "--pc2")]
        assert written and all(pathlib.Path(w).is_file() for w in written), (cmd, written)
        assert "leaked" not in res.stderr


BLENDER_PREFIX = "blender -b --python scripts/arap_morph_batch.py -- "
EMULATE = r"""
import runpy, sys
# what Blender's `blender -b --python SCRIPT -- ARGS` hands the script: its own argv, then '--'
sys.argv = ["blender", "-b", "--python", sys.argv[1], "--", *sys.argv[2:]]
runpy.run_path(sys.argv[3], run_name="__main__")
"""


def test_readme_blender_form_parses_arguments_after_the_double_dash(tmp_path):
    """No Blender binary here: run the README's `blender -b` command with Blender's argv emulated."""
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    cmds = [ln.strip() for ln in lines if ln.strip().startswith(BLENDER_PREFIX)]
    assert cmds
    for cmd in cmds:
        args = shlex.split(cmd)[len(shlex.split(BLENDER_PREFIX)):]
        args = [str(tmp_path / a[4:]) if a.startswith("out/") else a for a in args]
        res = subprocess.run([sys.executable, "-c", EMULATE, "scripts/arap_morph_batch.py", *args], cwd=ROOT,
                             capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, f"{cmd}\n{res.stdout[-2000:]}\n{res.stderr[-2000:]}"
        written = [args[i + 1] for i, a in enumerate(args) if a in ("--output-blend", "--pc2")]
        assert written and all(pathlib.Path(w).is_file() for w in written), (cmd, written)
