# SPDX-License-Identifier: GPL-3.0-or-later
"""Sidebar panel: 3D View ▸ N ▸ ARAP Morph."""
import bpy
import numpy as np

from ..operators.common import ADDON_ID, volume_mode_available


def _pair(context):
    active = context.active_object
    selected = list(context.selected_objects) if hasattr(context, "selected_objects") else []
    others = [o for o in selected if o != active]
    return active, selected, others


def selection_status(context, kind, space='WORLD'):
    """Cheap check (no mesh reading) of whether the selection qualifies for one operator.

    ``space``: the Space setting; a negative scale only matters in World space (as in the operators).
    Returns (ok, source, target, message)."""
    active, selected, others = _pair(context)
    what = "meshes" if kind == 'MESH' else "curves"
    if active is None or active not in selected:
        return False, None, None, f"Select two {what}; the active one is the source"
    if len(others) != 1:
        return False, active, None, f"Select exactly two {what} ({len(selected)} selected)"
    src, tgt = active, others[0]
    for ob, role in ((src, "Source"), (tgt, "Target")):
        if ob.type != kind:
            return False, src, tgt, f"{role} '{ob.name}' is not a {what[:-1]}"
        if space == 'WORLD' and np.linalg.det(np.array(ob.matrix_world)[:3, :3]) < 0:
            return False, src, tgt, f"{role} '{ob.name}' has a negative scale"
    if kind == 'MESH':
        a, b = src.data, tgt.data
        if len(a.vertices) == 0 or len(a.polygons) == 0:
            return False, src, tgt, f"Source '{src.name}' has no faces"
        if len(a.vertices) != len(b.vertices):
            return False, src, tgt, f"Vertex counts differ: {len(a.vertices)} vs {len(b.vertices)}"
        if len(a.polygons) != len(b.polygons):
            return False, src, tgt, f"Face counts differ: {len(a.polygons)} vs {len(b.polygons)}"
        return True, src, tgt, f"Ready: {len(a.vertices)} vertices, {len(a.polygons)} faces each"
    for ob, role in ((src, "Source"), (tgt, "Target")):
        splines = ob.data.splines
        if len(splines) != 1:
            return False, src, tgt, f"{role} '{ob.name}' needs exactly one spline ({len(splines)})"
        if not splines[0].use_cyclic_u:
            return False, src, tgt, f"{role} '{ob.name}' is open (Alt+C closes it)"
        if splines[0].type not in {'BEZIER', 'POLY'}:
            return False, src, tgt, f"{role} '{ob.name}' is {splines[0].type}; use Bézier or Poly"
    return True, src, tgt, "Ready: two closed outlines"


def _fill(op, s, scene, *, mesh):
    op.method = s.method
    op.output = s.output
    op.t_min = s.t_min
    op.t_max = s.t_max
    op.space = s.space
    op.inbetweens = s.inbetweens
    if s.use_scene_range:
        op.frame_start, op.frame_end = scene.frame_start, scene.frame_end
    else:
        op.frame_start, op.frame_end = s.frame_start, s.frame_end
    if mesh:
        if s.mode != 'DEFAULT':  # otherwise the operator takes the preferences' default mode
            op.mode = s.mode
        op.use_evaluated = s.use_evaluated
        op.tet_detail = s.tet_detail
    else:
        op.use_anchors = s.use_anchors
        op.max_edge = s.max_edge


class ARAP_MORPH_PT_main(bpy.types.Panel):
    bl_label = "ARAP Morph"
    bl_idname = "ARAP_MORPH_PT_main"
    bl_space_type = 'VIEW_3D'
    bl_region_type = 'UI'
    bl_category = "ARAP Morph"

    def draw(self, context):
        layout = self.layout
        s = context.scene.arap_morph
        active, selected, others = _pair(context)
        kind = 'CURVE' if active is not None and active.type == 'CURVE' else 'MESH'

        box = layout.box()
        box.label(text=f"Source: {active.name}" if active else "Source: (none active)",
                  icon='OBJECT_DATA' if active else 'QUESTION')
        box.label(text=f"Target: {others[0].name}" if len(others) == 1 else
                  f"Target: ({len(others)} other selected)", icon='OBJECT_DATA' if len(others) == 1 else 'QUESTION')
        ok, _, _, msg = selection_status(context, kind, s.space)
        box.label(text=msg, icon='CHECKMARK' if ok else 'ERROR')

        col = layout.column()
        col.use_property_split = True
        col.use_property_decorate = False
        col.prop(s, "method")
        if kind == 'MESH':
            col.prop(s, "mode")
            prefs = context.preferences.addons.get(ADDON_ID)
            mode = s.mode if s.mode != 'DEFAULT' or prefs is None else prefs.preferences.default_mode
            if mode == 'VOLUME' and not volume_mode_available():
                col.label(text="No pytetwild here: Surface mode will be used", icon='INFO')
            if mode == 'VOLUME':
                col.prop(s, "tet_detail")
            col.prop(s, "use_evaluated")
        else:
            col.prop(s, "use_anchors")
            col.prop(s, "max_edge")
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
        sub = col.column(align=True)
        sub.prop(s, "t_min")
        sub.prop(s, "t_max")

        row = layout.row()
        row.scale_y = 1.4
        row.enabled = ok and kind == 'MESH'
        _fill(row.operator("arap_morph.morph_meshes", icon='MOD_SIMPLEDEFORM'), s, context.scene, mesh=True)
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = ok and kind == 'CURVE'
        _fill(row.operator("arap_morph.morph_curves", icon='CURVE_BEZCIRCLE'), s, context.scene, mesh=False)


classes = (ARAP_MORPH_PT_main,)

register, unregister = bpy.utils.register_classes_factory(classes)
