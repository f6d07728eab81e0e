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
    ('ARAP', "As-Rigid-As-Possible", "Closed-form ARAP vertex paths (paper §2.2); Morph Curves uses the "
                                     "symmetric variant instead when these flip triangles in between"),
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
    ('SHAPE_KEYS', "Shape Keys", "A few in-between shape keys, blended by the Morph control t"),
    ('POINT_CACHE', "Point Cache", "One exact frame per frame of the range in a .pc2 file next to the "
                                   ".blend, played by a Mesh Cache modifier driven by t"),
)
SPACE_ITEMS = (
    ('WORLD', "World", "Morph the objects where they are in the scene (object transforms applied)"),
    ('LOCAL', "Local", "Morph the objects' local coordinates (transforms ignored)"),
)

#: Settings that the sidebar passes only when Scene Frame Range is off (unset = the scene range).
FRAME_RANGE = ("frame_start", "frame_end")


class PathSettings:
    """The morph path and how it is played back: settings of every morph operator."""

    method: EnumProperty(
        name="Method",
        description="Interpolation method",
        items=METHOD_ITEMS,
        default='ARAP',
    )
    frame_start: IntProperty(
        name="Frame Start",
        description="Frame where the Morph control t is keyed T Min (the source); default: scene start",
        default=1,
        options={'SKIP_SAVE'},
    )
    frame_end: IntProperty(
        name="Frame End",
        description="Frame where the Morph control t is keyed T Max (the target); default: scene end",
        default=250,
        options={'SKIP_SAVE'},
    )
    inbetweens: IntProperty(
        name="In-betweens",
        description=("Number of in-between shape keys spread evenly over the t range, ends included "
                     "(0 = automatic: as few as keep the blend within Max Deviation of the exact path, "
                     "placed where it bends most)"),
        default=0,
        min=0,
        soft_max=500,
    )
    max_deviation: FloatProperty(
        name="Max Deviation",
        description=("Automatic in-betweens: how far the played-back blend may stray from the exact "
                     "ARAP path, in percent of the bounding-box diagonal"),
        default=0.1,
        min=0.001,
        soft_max=5.0,
        precision=3,
        subtype='PERCENTAGE',
    )
    t_min: FloatProperty(
        name="T Min",
        description="Start of the baked t range, keyed at Frame Start (0 = source; negative extrapolates, e.g. -0.5)",
        default=0.0,
        soft_min=-1.0,
        soft_max=2.0,
    )
    t_max: FloatProperty(
        name="T Max",
        description="End of the baked t range, keyed at Frame End (1 = target; above 1 extrapolates, e.g. 1.5)",
        default=1.0,
        soft_min=-1.0,
        soft_max=2.0,
    )


class MorphSettings(PathSettings):
    """Settings of the operators that make a new object (Morph Meshes, Morph Curves)."""

    output: EnumProperty(
        name="Output",
        description="How the animation is stored on the new object",
        items=OUTPUT_ITEMS,
        default='SHAPE_KEYS',
    )
    space: EnumProperty(
        name="Space",
        description="Coordinate space in which the two shapes are compared",
        items=SPACE_ITEMS,
        default='WORLD',
    )


class VolumeSettings:
    """How two same-topology meshes are morphed (Morph Meshes, Morph Shape Keys)."""

    mode: EnumProperty(
        name="Mode",
        description="Auto: Volume where the mesh has an interior, else Surface; Volume: morph the "
                    "tetrahedralised interior; Surface: fast, no tetrahedralisation; Default: the add-on "
                    "preference",
        items=(DEFAULT_MODE_ITEM,) + MODE_ITEMS,
        default='DEFAULT',
        options={'SKIP_SAVE'},  # Default (the preference) again on the next run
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


class MeshSettings(VolumeSettings):
    """Settings of Morph Meshes."""

    use_evaluated: BoolProperty(
        name="Viewport Shapes",
        description="Morph what the viewport shows: shape keys, deforming modifiers and armature poses "
                    "included (the result does not apply them again; a Subdivision Surface on both is kept "
                    "and the morph runs on the cages). Off: the base meshes, the source's modifiers kept "
                    "on the result",
        default=True,
    )


class CurveSettings:
    """Settings of Morph Curves."""

    use_anchors: BoolProperty(
        name="Anchors from Selection",
        description=("Make the selected control points correspond, in order (the k-th selected point "
                     "of the source ↔ the k-th of the target); between them the matching is automatic"),
        default=False,
    )
    detail: FloatProperty(
        name="Detail",
        description="Triangle density: edges per square root of the area of the largest part of the "
                    "source (the mesh follows the shape, not its point count; higher = finer, slower)",
        default=8.0,
        min=1.0,
        soft_max=40.0,
        precision=1,
    )
    max_edge: FloatProperty(
        name="Max Edge",
        description="Longest triangle edge relative to the shape's bounding-box diagonal "
                    "(0 = from Detail); overrides Detail",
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
    mirror_target: BoolProperty(
        name="Mirror Target",
        description="Morph into the mirror image of the target (flipped left to right in place): for "
                    "shapes that face opposite ways, whose outlines otherwise match heads to tails",
        default=False,
    )
    pairing: EnumProperty(
        name="Pairing",
        description="How the separate parts and holes of the two shapes are paired",
        items=(('AUTO', "By Position", "Parts and holes at the same place and of similar size (after fitting "
                                       "the two shapes' bounding boxes onto each other)"),
               ('ORDER', "In Order", "The k-th part (and hole) of the source with the k-th of the target, in "
                                     "spline order (text: letter order)")),
        default='AUTO',
    )
    stretch: EnumProperty(
        name="Stretch",
        description="How the stretch part of every triangle is interpolated (matters for extrapolation, "
                    "T Min below 0 or T Max above 1)",
        items=(('AUTO', "Auto", "Linear between source and target, logarithmic outside (never folds)"),
               ('LINEAR', "Linear", "(1 - t) I + t S, the paper's eq. 5, also outside [0, 1]"),
               ('LOG', "Log", "exp(t log S): positive for every t")),
        default='AUTO',
    )


def draw_curve_settings(props, col) -> None:
    """The Morph Curves settings of ``props`` (the scene's or an operator's) in ``col``."""
    for name in ("detail", "max_edge", "smooth", "mirror_target", "pairing", "stretch", "use_anchors"):
        col.prop(props, name)


SPLINE_ITEMS = (
    ('CUBIC', "Smooth", "Natural cubic spline through the keys: no velocity jump at a key"),
    ('CATMULL_ROM', "Catmull-Rom", "Catmull-Rom spline: a key moves only its two neighbouring segments"),
    ('LINEAR', "Piecewise", "Each pair of neighbouring keys morphed on its own (velocity jumps at the keys)"),
)


class SequenceSettings:
    """Settings of Morph Sequence (with MorphSettings and MeshSettings)."""

    key_spline: EnumProperty(
        name="Between Keys",
        description="How rotations and stretches move from key to key",
        items=SPLINE_ITEMS,
        default='CUBIC',
    )


def setting_names(*mixins) -> tuple[str, ...]:
    """The names of the settings the mixins declare (with their bases), in declaration order."""
    names = []
    for mixin in mixins:
        for cls in reversed(mixin.__mro__):
            names += [n for n in cls.__dict__.get("__annotations__", {}) if n not in names]
    return tuple(names)


MESH_SETTINGS = setting_names(MorphSettings, MeshSettings)
SHAPE_KEY_SETTINGS = setting_names(PathSettings, VolumeSettings)
CURVE_SETTINGS = setting_names(MorphSettings, CurveSettings)
SEQUENCE_LIST_SETTINGS = setting_names(SequenceSettings)  # on the sidebar's sequence list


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

