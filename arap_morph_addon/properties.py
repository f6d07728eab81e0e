# SPDX-License-Identifier: GPL-3.0-or-later
"""Scene-level settings shown in the sidebar panel (``scene.arap_morph``) and passed to the operators.

Every morph setting is declared once, in the mixins of ``operators/settings.py``; only the sidebar's
frame-range switch is declared here."""
import bpy
from bpy.props import BoolProperty, PointerProperty

from ..operators.settings import CurveSettings, MeshSettings, MorphSettings


class ARAP_MORPH_PG_settings(MorphSettings, MeshSettings, CurveSettings, bpy.types.PropertyGroup):
    use_scene_range: BoolProperty(name="Scene Frame Range", default=True,
                                  description="Bake over the scene's frame range (off: Frame Start/End)")


classes = (ARAP_MORPH_PG_settings,)

_register_classes, _unregister_classes = bpy.utils.register_classes_factory(classes)


def register():
    _register_classes()
    bpy.types.Scene.arap_morph = PointerProperty(type=ARAP_MORPH_PG_settings)


def unregister():
    del bpy.types.Scene.arap_morph
    _unregister_classes()
