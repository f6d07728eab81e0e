# SPDX-License-Identifier: GPL-3.0-or-later
"""ARAP Morph operators: ``bpy.ops.arap_morph.morph_meshes``, ``.morph_curves``, ``.morph_shape_keys``
(and ``.remove_shape_key_morph``, ``.clear_precompute_cache``), ``.morph_sequence``."""
from . import cache_relink, clear_cache, morph_curves, morph_meshes, morph_sequence, morph_shape_keys, pair_status

_modules = (morph_meshes, morph_curves, morph_shape_keys, morph_sequence, cache_relink, clear_cache, pair_status)


def register():
    for mod in _modules:
        mod.register()


def unregister():
    for mod in reversed(_modules):
        mod.unregister()
