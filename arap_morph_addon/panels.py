# SPDX-License-Identifier: GPL-3.0-or-later
"""Sidebar panel: 3D View ▸ N ▸ ARAP Morph."""
import bpy

from ..operators.bake import T_PATH, T_PROPERTY, control_path
from ..operators.common import get_prefs, volume_mode_available
from ..operators.curve_outlines import CURVE_TYPES
from ..operators.morph_shape_keys import RECORD
from ..operators.pair_status import panel_status
from ..operators.selection import selected_and_active
from ..operators.settings import CURVE_SETTINGS, MESH_SETTINGS, SHAPE_KEY_SETTINGS, copy_settings, draw_curve_settings


def selection_status(context, kind, space='WORLD', evaluated=False):
    """Whether the button of the operator of ``kind`` ('MESH' or 'CURVE') would start the morph of
    the selection with the sidebar's settings, by the operators' own checks (geometry included,
    cached; see operators/pair_status.py). Returns (ok, source, target, message)."""
    check = panel_status(context, kind, context.scene.arap_morph, space=space, evaluated=evaluated)
    return check.ok, check.source, check.target, check.message


def draw_morph_control(layout, obj) -> None:
    """The Morph control t of a result object, to scrub the morph live (it is keyed over the frame
    range: edit its F-curve to ease, hold or retime)."""
    if obj is None:
        return
    controls = ([("t", T_PATH)] if T_PROPERTY in obj else []) + \
        [(name, control_path(name)) for name in obj.get(RECORD, {}).keys()]
    if not controls:
        return
    box = layout.box()
    box.label(text=f"Morph: {obj.name}", icon='SHAPEKEY_DATA')
    for text, path in controls:
        box.prop(obj, path, text=text, slider=True)


class ARAP_MORPH_PT_main(bpy.types.Panel):
    bl_label = "ARAP Morph"
    bl_idname = "ARAP_MORPH_PT_main"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "ARAP Morph"

    def draw(self, context):
        layout = self.layout
        s = context.scene.arap_morph
        draw_morph_control(layout, context.active_object)
        selected, active = selected_and_active(context)
        others = [o for o in selected if o != active]
        kind = 'CURVE' if active is not None and active.type in CURVE_TYPES else 'MESH'

        box = layout.box()
        box.label(text=f"Source: {active.name}" if active else "Source: (none active)",
                  icon='OBJECT_DATA' if active else 'QUESTION')
        box.label(text=f"Target: {others[0].name}" if len(others) == 1 else
                  f"Target: ({len(others)} other selected)", icon='OBJECT_DATA' if len(others) == 1 else 'QUESTION')
        ok, _, _, msg = selection_status(context, kind, s.space, evaluated=s.use_evaluated)
        box.label(text=msg, icon='CHECKMARK' if ok else 'ERROR')

        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        col.prop(s, "method")
        if kind == 'MESH':
            col.prop(s, "mode")
            prefs = get_prefs(context)
            mode = s.mode if s.mode != 'DEFAULT' or prefs is None else prefs.default_mode
            if mode in {'AUTO', 'VOLUME'} and not volume_mode_available():
                col.label(text="No pytetwild here: Surface mode will be used", icon='INFO')
            if mode in {'AUTO', 'VOLUME'}:
                col.prop(s, "tet_detail")
            col.prop(s, "use_evaluated")
        else:
            draw_curve_settings(s, col)
        col.prop(s, "space")
        col.separator()
        col.prop(s, "output")
        col.prop(s, "use_scene_range")
        sub = col.column(align=True)
        sub.active = not s.use_scene_range
        sub.prop(s, "frame_start")
        sub.prop(s, "frame_end")
        if s.output == 'SHAPE_KEYS':
            col.prop(s, "inbetweens")
            if s.inbetweens == 0:
                col.prop(s, "max_deviation")
        sub = col.column(align=True)
        sub.prop(s, "t_min")
        sub.prop(s, "t_max")

        for idname, icon, names, enabled in (
                ("arap_morph.morph_meshes", 'MOD_SIMPLEDEFORM', MESH_SETTINGS, ok and kind == 'MESH'),
                ("arap_morph.morph_curves", 'CURVE_BEZCIRCLE', CURVE_SETTINGS, ok and kind == 'CURVE')):
            row = layout.row()
            row.scale_y = 1.4
            row.enabled = enabled
            copy_settings(s, row.operator(idname, icon=icon), names, use_scene_range=s.use_scene_range)
        keys = active.data.shape_keys if active is not None and active.type == 'MESH' else None
        if keys is not None and len(keys.key_blocks) >= 2 and active.active_shape_key is not None:
            row = layout.row()
            row.scale_y = 1.4
            op = row.operator("arap_morph.morph_shape_keys", icon='SHAPEKEY_DATA')
            copy_settings(s, op, SHAPE_KEY_SETTINGS, use_scene_range=s.use_scene_range)
            op.object = active.name
            layout.label(text=f"Shape keys of '{active.name}': the active key "
                              f"'{active.active_shape_key.name}' from its reference key", icon='INFO')


classes = (ARAP_MORPH_PT_main,)

register, unregister = bpy.utils.register_classes_factory(classes)
