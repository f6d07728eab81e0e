# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene-level settings shown in the sidebar panel (``scene.arap_morph``) and passed to the operators."""
import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty

from ..operators.common import METHOD_ITEMS, MODE_ITEMS, OUTPUT_ITEMS, SPACE_ITEMS


class ARAP_MORPH_PG_settings(bpy.types.PropertyGroup):
    method: EnumProperty(name="Method", items=METHOD_ITEMS, default='ARAP',
                         description="Interpolation method")
    mode: EnumProperty(name="Mode", items=(('DEFAULT', "Default", "The Default Mode of the add-on "
                                                              "preferences"),) + MODE_ITEMS,
                       default='DEFAULT',
                       description="Volume: tetrahedralised interior; Surface: fast, no tetrahedralisation")
    output: EnumProperty(name="Output", items=OUTPUT_ITEMS, default='SHAPE_KEYS',
                         description="How the animation is stored on the new object")
    use_scene_range: BoolProperty(name="Scene Frame Range", default=True,
                                  description="Bake over the scene's frame range")
    frame_start: IntProperty(name="Start", default=1, description="First frame (shows the source)")
    frame_end: IntProperty(name="End", default=48, description="Last frame (shows the target)")
    inbetweens: IntProperty(name="In-betweens", default=0, min=0, soft_max=500,
                            description="Number of in-between shape keys (0 = one per frame)")
    t_min: FloatProperty(name="T Min", default=0.0, soft_min=-1.0, soft_max=2.0,
                         description="Morph parameter at the first frame (negative extrapolates)")
    t_max: FloatProperty(name="T Max", default=1.0, soft_min=-1.0, soft_max=2.0,
                         description="Morph parameter at the last frame (above 1 extrapolates)")
    space: EnumProperty(name="Space", items=SPACE_ITEMS, default='WORLD',
                        description="Coordinate space in which the shapes are compared")
    use_evaluated: BoolProperty(name="Evaluated Mesh", default=False,
                                description="Use the meshes with modifiers applied")
    tet_detail: FloatProperty(name="Tet Edge Length", default=0.0, min=0.0, soft_max=0.2, precision=3,
                              description="Tetrahedron edge length relative to the bounding-box "
                                          "diagonal (0 = automatic)")
    use_anchors: BoolProperty(name="Anchors from Selection", default=False,
                              description="Selected control points correspond, in order")
    max_edge: FloatProperty(name="Max Edge", default=0.0, min=0.0, soft_max=0.5, precision=3,
                            description="Longest triangle edge relative to the shape size (0 = automatic)")


classes = (ARAP_MORPH_PG_settings,)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.arap_morph = PointerProperty(type=ARAP_MORPH_PG_settings)


def unregister():
    del bpy.types.Scene.arap_morph
    _unregister_classes()
