# SPDX-License-Identifier: GPL-3.0-or-later
"""Clear Precompute Cache (the button in the add-on preferences)."""
import bpy

from . import precompute_cache
from .common import precompute_directory


def usage_text(context) -> tuple[str, str]:
    """Two lines for the preferences: what the memory and the disk cache hold."""
    n_mem, mem = precompute_cache.memory_usage()
    folder = precompute_directory(context)
    n_files, disk = precompute_cache.disk_usage(folder)
    mb = precompute_cache.MB
    return (f"In memory: {mem / mb:.1f} MB ({n_mem} morphs)",
            f"On disk: {disk / mb:.1f} MB ({n_files} files in {folder})")


class ARAP_MORPH_OT_clear_precompute_cache(bpy.types.Operator):
    """Forget the cached tetrahedralisations and factorisations (in memory and the .npz files in the \
cache folder); point caches are not touched"""

    bl_idname = "arap_morph.clear_precompute_cache"
    bl_label = "Clear Precompute Cache"
    bl_options = {'REGISTER'}

    def execute(self, context):
        n_mem, mem = precompute_cache.memory_usage()
        precompute_cache.clear_memory()
        folder = precompute_directory(context)
        _, disk = precompute_cache.disk_usage(folder)
        n_files = precompute_cache.clear_disk(folder)
        mb = precompute_cache.MB
        self.report({'INFO'}, f"Precompute cache cleared: {n_mem} morphs ({mem / mb:.1f} MB) from memory, "
                              f"{n_files} files ({disk / mb:.1f} MB) from {folder}")
        return {'FINISHED'}


classes = (ARAP_MORPH_OT_clear_precompute_cache,)

register, unregister = bpy.utils.register_classes_factory(classes)
