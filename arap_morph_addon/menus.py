# SPDX-License-Identifier: GPL-3.0-or-later
"""Menu entries in Object ▸ Animation and in the Shape Keys panel's menu (which also makes the
operators findable with F3)."""
import bpy

from ..operators.morph_shape_keys import RECORD


def draw_animation_menu(self, context):
    layout = self.layout
    layout.separator()
    layout.operator("arap_morph.morph_meshes", icon='MOD_SIMPLEDEFORM')
    layout.operator("arap_morph.morph_curves", icon='CURVE_BEZCIRCLE')
    layout.operator("arap_morph.morph_shape_keys", icon='SHAPEKEY_DATA')
    layout.operator("arap_morph.morph_sequence", icon='SEQUENCE')


def draw_shape_key_menu(self, context):
    layout = self.layout
    layout.separator()
    obj = context.object
    op = layout.operator("arap_morph.morph_shape_keys", icon='SHAPEKEY_DATA')
    if obj is not None:
        op.object = obj.name
    if obj is not None and RECORD in obj:
        layout.operator("arap_morph.remove_shape_key_morph", icon='X').object = obj.name


classes = ()

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.VIEW3D_MT_object_animation.append(draw_animation_menu)
    bpy.types.MESH_MT_shape_key_context_menu.append(draw_shape_key_menu)


def unregister():
    bpy.types.MESH_MT_shape_key_context_menu.remove(draw_shape_key_menu)
    bpy.types.VIEW3D_MT_object_animation.remove(draw_animation_menu)
    _unregister_classes()
