# SPDX-License-Identifier: GPL-3.0-or-later
"""ARAP Morph — Blender extension entry point (as-rigid-as-possible shape interpolation).

Nothing but register()/unregister(): the operators live in ``operators/``, the UI
(properties, panel, menus, preferences) in ``arap_morph_addon/``, the bpy-free geometry in ``core/``.

The subpackages are imported inside register()/unregister() on purpose: pytest
imports this file (the repository root is the extension package) when it
collects tests/, and it must not import bpy there -- the headless-Blender tests
need to set BLENDER_USER_RESOURCES before bpy is first imported.
"""


def register():
    from . import arap_morph_addon, operators

    _cache_compiled_kernels()
    operators.register()
    arap_morph_addon.register()
    _prepare_2d_kernels()


def _cache_compiled_kernels():
    """Compiled per-frame kernels (numba, when bundled) are cached in the extension's user folder, so
    they are compiled once per machine rather than once per session."""
    import bpy

    from .core.engine import jit

    try:
        jit.configure(bpy.utils.extension_path_user(__package__, path="compiled_kernels", create=True))
    except (OSError, ValueError) as exc:  # a read-only user folder: compile per session instead
        print(f"ARAP Morph: compiled kernels are not cached on disk ({exc})")


def _prepare_2d_kernels():
    """In a session with a window, right after installing (the kernel cache lacks the 2D kernels):
    compile them in a background thread (about 35 s of CPU, once), so that the first Morph Curves
    does not wait for them (core.planar.warm_up).  Batch runs (``blender -b``) compile what they
    use when they use it."""
    import threading

    import bpy

    from .core.planar import warm_up

    if bpy.app.background or not warm_up.needed():
        return

    def compile_quietly():
        try:
            warm_up.compile_kernels()
        except Exception as exc:  # the first morph compiles them instead
            print(f"ARAP Morph: the 2D kernels were not compiled ahead ({exc})")
    threading.Thread(target=compile_quietly, name="arap-morph-warm-up", daemon=True).start()


def unregister():
    from . import arap_morph_addon, operators

    arap_morph_addon.unregister()
    operators.unregister()
