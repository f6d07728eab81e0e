# SPDX-License-Identifier: GPL-3.0-or-later
"""Add-on preferences (Edit ▸ Preferences ▸ Add-ons ▸ ARAP Morph): default mode, cache folder."""
import bpy
from bpy.props import EnumProperty, StringProperty

from ..operators.common import ADDON_ID, volume_mode_available
from ..operators.settings import MODE_ITEMS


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

    def draw(self, context):
        layout = self.layout
        layout.prop(self, "default_mode")
        layout.prop(self, "cache_folder")
        if not volume_mode_available():
            layout.label(text="pytetwild is not available on this platform: Auto and Volume mode use "
                              "Surface mode", icon='ERROR')


classes = (ARAP_MORPH_AP_preferences,)

register, unregister = bpy.utils.register_classes_factory(classes)
