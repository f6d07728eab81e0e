"""The installed extension caches its compiled per-frame kernels in its own user folder."""
import importlib.util
import pathlib
import sys

import pytest


def test_kernel_cache_is_in_the_extension_user_folder(bpy, blender, pair):
    jit = sys.modules[f"{blender.module.__name__}.core.engine.jit"]
    assert jit.cache_enabled()
    folder = pathlib.Path(jit._effective_cache_dir()).resolve()
    assert folder.is_relative_to(blender.user_resources.resolve()), folder
    assert folder.name == "compiled_kernels"
    if importlib.util.find_spec("numba") is None:
        pytest.skip("numba is not installed: the engine runs its numpy path")
    assert bpy.ops.arap_morph.morph_meshes(source="A", target="B", mode="SURFACE", output="SHAPE_KEYS",
                                           frame_start=1, frame_end=3) == {"FINISHED"}
    # with a disk cache every mesh size uses the compiled pass, and its machine code lands there
    assert any(folder.rglob("*.nbi")), sorted(folder.rglob("*"))
