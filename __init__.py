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

    operators.register()
    arap_morph_addon.register()


def unregister():
    from . import arap_morph_addon, operators

    arap_morph_addon.unregister()
    operators.unregister()
