# SPDX-License-Identifier: GPL-3.0-or-later
"""ARAP Morph operators: ``bpy.ops.arap_morph.morph_meshes`` and ``bpy.ops.arap_morph.morph_curves``."""
from . import cache_relink, clear_cache, morph_curves, morph_meshes

_modules = (morph_meshes, morph_curves, cache_relink, clear_cache)


def register():
    for mod in _modules:
        mod.register()


def unregister():
    for mod in reversed(_modules):
        mod.unregister()
