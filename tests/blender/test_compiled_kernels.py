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


def test_a_window_session_compiles_the_2d_kernels_in_the_background_once(bpy, blender, monkeypatch):
    """Enabled in a session with a window while the kernel cache lacks the 2D kernels, the add-on
    compiles them in a background thread; not in batch runs, not once they are cached."""
    import threading
    import types

    warm_up = sys.modules[f"{blender.module.__name__}.core.planar.warm_up"]
    calls = []
    monkeypatch.setattr(warm_up, "compile_kernels", lambda: calls.append(threading.current_thread().name))
    for background, needed, expected in ((True, True, 0), (False, False, 0), (False, True, 1)):
        monkeypatch.setattr(warm_up, "needed", lambda needed=needed: needed)
        monkeypatch.setattr(bpy, "app", types.SimpleNamespace(background=background))
        calls.clear()
        blender.module._prepare_2d_kernels()
        for t in threading.enumerate():
            if t.name == "arap-morph-warm-up":
                t.join(10)
        assert len(calls) == expected and all(name == "arap-morph-warm-up" for name in calls)
