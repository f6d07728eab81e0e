# SPDX-License-Identifier: GPL-3.0-or-later
"""The morph settings, declared once.

Each mixin below is inherited by the scene settings (``scene.arap_morph``, shown in the sidebar) and
by the operators, so a setting has one name, one default and one description everywhere.
:func:`copy_settings` passes the sidebar's values to an operator button, generically.

(No ``from __future__ import annotations`` here: Blender reads the properties from the class
annotations, and :func:`setting_names` reads their names.)
"""
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty

METHOD_ITEMS = (
    ('ARAP', "As-Rigid-As-Possible", "Closed-form ARAP vertex paths (paper §2.2)"),
    ('ARAP_SYMMETRIC', "ARAP Symmetric", "Symmetric variant (paper §2.3): P→Q at t equals Q→P at 1−t"),
    ('LINEAR', "Linear", "Plain linear vertex blending, for comparison"),
)
#: The modes a morph runs in; the Mode setting also offers 'DEFAULT' (the add-on preference).
MODE_ITEMS = (
    ('AUTO', "Auto", "Volume for closed surfaces; Surface for open ones and where the tetrahedralisation "
                     "misses parts of the mesh (the report says which was used and why)"),
    ('VOLUME', "Volume", "Morph the tetrahedralised interior (paper §3.2); needs pytetwild"),
    ('SURFACE', "Surface", "Fast surface-only mode: one tetrahedron per triangle, no tetrahedralisation"),
)
DEFAULT_MODE_ITEM = ('DEFAULT', "Default", "The Default Mode of the add-on preferences")
OUTPUT_ITEMS = (
    ('SHAPE_KEYS', "Shape Keys", "In-between shape keys with keyframed values over the frame range"),
    ('POINT_CACHE', "Point Cache", "A .pc2 file next to the .blend, played by a Mesh Cache modifier "
                                   "(long animations, big meshes)"),
)
SPACE_ITEMS = (
    ('WORLD', "World", "Morph the objects where they are in the scene (object transforms applied)"),
    ('LOCAL', "Local", "Morph the objects' local coordinates (transforms ignored)"),
)

#: Settings that the sidebar passes only when Scene Frame Range is off (unset = the scene range).
FRAME_RANGE = ("frame_start", "frame_end")


class MorphSettings:
    """Settings of every morph operator."""

    method: EnumProperty(
        name="Method",
        description="Interpolation method",
        items=METHOD_ITEMS,
        default='ARAP',
    )
    output: EnumProperty(
        name="Output",
        description="How the animation is stored on the new object",
        items=OUTPUT_ITEMS,
        default='SHAPE_KEYS',
    )
    frame_start: IntProperty(
        name="Frame Start",
        description="Frame where the new object shows the source (t = T Min); default: scene start",
        default=1,
        options={'SKIP_SAVE'},
    )
    frame_end: IntProperty(
        name="Frame End",
        description="Frame where the new object shows the target (t = T Max); default: scene end",
        default=250,
        options={'SKIP_SAVE'},
    )
    inbetweens: IntProperty(
        name="In-betweens",
        description=("Number of in-between shape keys spread evenly over the frame range, "
                     "endpoints included (0 = one exact key per frame)"),
        default=0,
        min=0,
        soft_max=500,
    )
    t_min: FloatProperty(
        name="T Min",
        description="Morph parameter at Frame Start (0 = source; negative extrapolates, e.g. -0.5)",
        default=0.0,
        soft_min=-1.0,
        soft_max=2.0,
    )
    t_max: FloatProperty(
        name="T Max",
        description="Morph parameter at Frame End (1 = target; above 1 extrapolates, e.g. 1.5)",
        default=1.0,
        soft_min=-1.0,
        soft_max=2.0,
    )
    space: EnumProperty(
        name="Space",
        description="Coordinate space in which the two shapes are compared",
        items=SPACE_ITEMS,
        default='WORLD',
    )


class MeshSettings:
    """Settings of Morph Meshes."""

    mode: EnumProperty(
        name="Mode",
        description="Auto: Volume where the mesh has an interior, else Surface; Volume: morph the "
                    "tetrahedralised interior; Surface: fast, no tetrahedralisation; Default: the add-on "
                    "preference",
        items=(DEFAULT_MODE_ITEM,) + MODE_ITEMS,
        default='DEFAULT',
        options={'SKIP_SAVE'},  # Default (the preference) again on the next run
    )
    use_evaluated: BoolProperty(
        name="Evaluated Mesh",
        description="Use the meshes with modifiers applied (off: the base meshes, modifiers kept on "
                    "the result)",
        default=False,
    )
    tet_detail: FloatProperty(
        name="Tet Edge Length",
        description="Target tetrahedron edge length relative to the bounding-box diagonal (smaller "
                    "= more detail, slower; 0 = automatic)",
        default=0.0,
        min=0.0,
        soft_max=0.2,
        precision=3,
    )


class CurveSettings:
    """Settings of Morph Curves."""

    use_anchors: BoolProperty(
        name="Anchors from Selection",
        description=("Make the selected control points correspond, in order (the k-th selected point "
                     "of the source ↔ the k-th of the target); between them the matching is automatic"),
        default=False,
    )
    max_edge: FloatProperty(
        name="Max Edge",
        description="Longest triangle edge relative to the shape's bounding-box diagonal "
                    "(0 = automatic)",
        default=0.0,
        min=0.0,
        soft_max=0.5,
        precision=3,
    )
    smooth: BoolProperty(
        name="Smooth",
        description="Compatible mesh smoothing (better triangle shapes, slower)",
        default=True,
    )


def setting_names(*mixins) -> tuple[str, ...]:
    """The names of the settings the mixins declare, in declaration order."""
    return tuple(name for mixin in mixins for name in mixin.__annotations__)


MESH_SETTINGS = setting_names(MorphSettings, MeshSettings)
CURVE_SETTINGS = setting_names(MorphSettings, CurveSettings)


def copy_settings(settings, props, names, *, use_scene_range: bool) -> None:
    """Copy the settings ``names`` from ``settings`` (the scene's) to ``props`` (an operator's).

    A setting the operator does not remember between runs (SKIP_SAVE) and that is at its default
    is left unset, so the operator resolves it itself (Mode 'DEFAULT' -> the preference); the
    frame range is passed only when Scene Frame Range is off (unset = the scene range)."""
    rna = settings.bl_rna.properties
    for name in names:
        value = getattr(settings, name)
        if name in FRAME_RANGE:
            if not use_scene_range:
                setattr(props, name, value)
        elif not (rna[name].is_skip_save and value == rna[name].default):
            setattr(props, name, value)

