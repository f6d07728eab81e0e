# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Sequence in the sidebar: an ordered list of keys with a frame each (``scene.arap_morph_sequence``),
filled from the selection (or from the shape keys of the active mesh), reordered with up/down, and
the button that runs Morph Sequence on it."""
import bpy
from bpy.props import CollectionProperty, EnumProperty, IntProperty, PointerProperty, StringProperty

from ..operators.errors import MorphError
from ..operators.morph_sequence import KEY_SOURCE_ITEMS, ARAP_MORPH_PG_sequence_key
from ..operators.sequence_keys import default_keys, sequence_status, spread_frames
from ..operators.settings import MESH_SETTINGS, SEQUENCE_LIST_SETTINGS, SequenceSettings, copy_settings


class ARAP_MORPH_PG_sequence(SequenceSettings, bpy.types.PropertyGroup):
    key_source: EnumProperty(name="Keys From", items=KEY_SOURCE_ITEMS, default='OBJECTS',
                             description="Mesh objects, or shape keys of one mesh")
    object: StringProperty(name="Object", default="", description="Shape Keys: the mesh whose keys are listed")
    keys: CollectionProperty(type=ARAP_MORPH_PG_sequence_key)
    active: IntProperty(name="Active Key", default=0)


class ARAP_MORPH_UL_sequence_keys(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_propname, index):
        row = layout.row(align=True)
        kind = 'SHAPEKEY_DATA' if data.key_source == 'SHAPE_KEYS' else 'MESH_DATA'
        row.label(text=item.name, icon=kind)
        row.prop(item, "frame", text="")


class _SequenceListOperator:
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.scene is not None


class ARAP_MORPH_OT_sequence_fill(_SequenceListOperator, bpy.types.Operator):
    """Fill the Morph Sequence list: the selected meshes in name order (Keys From: Shape Keys: the active \
mesh's shape keys), their frames spread evenly over the frame range"""

    bl_idname = "arap_morph.sequence_fill"
    bl_label = "Keys from Selection"

    def execute(self, context):
        seq, s = context.scene.arap_morph_sequence, context.scene.arap_morph
        try:
            if seq.key_source == 'SHAPE_KEYS':
                active = context.active_object
                seq.object = active.name if active is not None else ""
            names = default_keys(context, seq.key_source, seq.object)
            if len(names) < 2:
                raise MorphError(f"Select two or more meshes for a sequence ({len(names)} selected)")
            fs, fe = (context.scene.frame_start, context.scene.frame_end) if s.use_scene_range else \
                (s.frame_start, s.frame_end)
            frames = spread_frames(len(names), fs, fe)
        except MorphError as exc:
            self.report({'ERROR'}, str(exc))
            return {'CANCELLED'}
        seq.keys.clear()
        for name, frame in zip(names, frames):
            item = seq.keys.add()
            item.name, item.frame = name, frame
        seq.active = 0
        return {'FINISHED'}


class ARAP_MORPH_OT_sequence_move(_SequenceListOperator, bpy.types.Operator):
    """Move the active key up (earlier) or down (later); the frames stay where they are"""

    bl_idname = "arap_morph.sequence_move"
    bl_label = "Move Key"

    direction: EnumProperty(items=(('UP', "Up", "Earlier"), ('DOWN', "Down", "Later")), default='UP')

    def execute(self, context):
        seq = context.scene.arap_morph_sequence
        i = seq.active
        j = i - 1 if self.direction == 'UP' else i + 1
        if not (0 <= i < len(seq.keys) and 0 <= j < len(seq.keys)):
            return {'CANCELLED'}
        seq.keys[i].name, seq.keys[j].name = seq.keys[j].name, seq.keys[i].name
        seq.active = j
        return {'FINISHED'}


class ARAP_MORPH_OT_sequence_remove(_SequenceListOperator, bpy.types.Operator):
    """Remove the active key from the Morph Sequence list"""

    bl_idname = "arap_morph.sequence_remove"
    bl_label = "Remove Key"

    def execute(self, context):
        seq = context.scene.arap_morph_sequence
        if not 0 <= seq.active < len(seq.keys):
            return {'CANCELLED'}
        seq.keys.remove(seq.active)
        seq.active = min(seq.active, len(seq.keys) - 1)
        return {'FINISHED'}


class ARAP_MORPH_PT_sequence(bpy.types.Panel):
    bl_label = "Morph Sequence"
    bl_idname = "ARAP_MORPH_PT_sequence"
    bl_parent_id = "ARAP_MORPH_PT_main"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "ARAP Morph"
    bl_options = {'DEFAULT_CLOSED'}

    def draw(self, context):
        layout = self.layout
        seq, s = context.scene.arap_morph_sequence, context.scene.arap_morph
        layout.prop(seq, "key_source", expand=True)
        if seq.key_source == 'SHAPE_KEYS' and seq.object:
            layout.label(text=f"Shape keys of '{seq.object}'", icon='OBJECT_DATA')
        row = layout.row()
        row.template_list("ARAP_MORPH_UL_sequence_keys", "", seq, "keys", seq, "active", rows=4)
        col = row.column(align=True)
        col.operator("arap_morph.sequence_fill", text="", icon='ADD')
        col.operator("arap_morph.sequence_remove", text="", icon='REMOVE')
        col.separator()
        col.operator("arap_morph.sequence_move", text="", icon='TRIA_UP').direction = 'UP'
        col.operator("arap_morph.sequence_move", text="", icon='TRIA_DOWN').direction = 'DOWN'
        ok, message = sequence_status(context, seq, s.space, s.use_evaluated and seq.key_source == 'OBJECTS')
        layout.label(text=message, icon='CHECKMARK' if ok else 'ERROR')
        layout.prop(seq, "key_spline")
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = ok
        op = row.operator("arap_morph.morph_sequence", icon='SEQUENCE')
        copy_settings(s, op, MESH_SETTINGS, use_scene_range=s.use_scene_range)
        copy_settings(seq, op, SEQUENCE_LIST_SETTINGS, use_scene_range=s.use_scene_range)
        op.from_list = True


classes = (ARAP_MORPH_PG_sequence, ARAP_MORPH_UL_sequence_keys, ARAP_MORPH_OT_sequence_fill,
           ARAP_MORPH_OT_sequence_move, ARAP_MORPH_OT_sequence_remove, ARAP_MORPH_PT_sequence)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.arap_morph_sequence = PointerProperty(type=ARAP_MORPH_PG_sequence)


def unregister():
    del bpy.types.Scene.arap_morph_sequence
    _unregister_classes()
