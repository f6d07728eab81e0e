# SPDX-License-Identifier: GPL-3.0-or-later
"""Menu entries in Object ▸ Animation (which also makes the operators findable with F3)."""
import bpy


def draw_animation_menu(self, context):
    layout = self.layout
    layout.separator()
    layout.operator("arap_morph.morph_meshes", icon='MOD_SIMPLEDEFORM')
    layout.operator("arap_morph.morph_curves", icon='CURVE_BEZCIRCLE')


classes = ()

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.VIEW3D_MT_object_animation.append(draw_animation_menu)


def unregister():
    bpy.types.VIEW3D_MT_object_animation.remove(draw_animation_menu)
    _unregister_classes()
