# SPDX-License-Identifier: GPL-3.0-or-later
"""Add-on preferences (Edit ▸ Preferences ▸ Add-ons ▸ ARAP Morph): default mode, cache folder, the
precompute cache's limits, its size and a Clear button."""
import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty

from ..operators import precompute_cache
from ..operators.clear_cache import usage_text
from ..operators.common import ADDON_ID, volume_mode_available
from ..operators.settings import MODE_ITEMS


def _apply_limits(prefs, _context):
    precompute_cache.apply_preferences(prefs)


class ARAP_MORPH_AP_preferences(bpy.types.AddonPreferences):
    # the top package of the extension ("bl_ext.<repo>.arap_morph"), as Blender expects
    bl_idname = ADDON_ID

    default_mode: EnumProperty(
        name="Default Mode",
        description="Mode used by Morph Meshes unless an explicit mode is given",
        items=MODE_ITEMS,
        default='AUTO',
    )
    cache_folder: StringProperty(
        name="Cache Folder",
        description=("Folder for point caches of unsaved .blend files and for the precompute cache "
                     "(tetrahedralisation, factorisation). Empty = the system temporary folder"),
        subtype='DIR_PATH',
        default="",
    )

    memory_cache_mb: IntProperty(
        name="Memory Limit (MB)",
        description="Most memory the precompute cache keeps (least recently used morphs go first; "
                    "0 = keep none in memory)",
        default=precompute_cache.DEFAULT_MEMORY_MB,
        min=0,
        soft_max=8192,
        update=_apply_limits,
    )
    disk_cache_mb: IntProperty(
        name="Disk Limit (MB)",
        description="Most disk space the precompute cache's .npz files in the cache folder take (least "
                    "recently used first; point caches are never removed)",
        default=precompute_cache.DEFAULT_DISK_MB,
        min=0,
        soft_max=16384,
        update=_apply_limits,
    )

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "default_mode")
        layout.prop(self, "cache_folder")
        box = layout.box()
        box.label(text="Precompute Cache (tetrahedralisation, factorisation)")
        row = box.row()
        row.prop(self, "memory_cache_mb")
        row.prop(self, "disk_cache_mb")
        for line in usage_text(context):
            box.label(text=line)
        box.operator("arap_morph.clear_precompute_cache", icon='TRASH')
        if not volume_mode_available():
            layout.label(text="pytetwild is not available on this platform: Auto and Volume mode use "
                              "Surface mode", icon='ERROR')


classes = (ARAP_MORPH_AP_preferences,)

register, unregister = bpy.utils.register_classes_factory(classes)
