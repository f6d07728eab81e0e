# SPDX-License-Identifier: GPL-3.0-or-later
"""The closed outlines of a curve or text object, sampled into numpy (one array per spline).

A curve object's splines are read from its data (Bézier and Poly control points also give the
anchors of Anchors from Selection); a text object is read as Blender evaluates it, through the
depsgraph (``Object.to_curve``): the glyph outlines as Bézier splines, in the object's frame.
Bézier splines are sampled as Blender draws them (``resolution_u`` points per segment, the first
at the control point), cyclic NURBS splines as rational B-splines with Blender's knot vector
(Endpoint and Bézier options; ``resolution_u`` points per control point), Poly splines at their points.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import MorphError
from .viewport_shapes import TOPOLOGY_MODIFIERS, modifier_label

CURVE_TYPES = {'CURVE', 'FONT'}
SPLINE_TYPES = {'BEZIER', 'POLY', 'NURBS'}


@dataclass
class SplineOutline:
    """One closed spline, sampled: ``points`` (k, 3) in the requested space, ``control`` (k,) the
    control point index of each sample (-1 between control points), ``selected`` the indices of
    the selected control points."""

    points: np.ndarray
    control: np.ndarray
    selected: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))


def object_word(obj) -> str:
    """'Text' or 'Curve', for messages."""
    return "Text" if obj.type == 'FONT' else "Curve"


def check_curve(obj) -> None:
    """MorphError unless a curve object's splines are all closed Bézier, Poly or NURBS splines (a
    text object is checked when it is read: its outlines are made by the depsgraph)."""
    if obj.type == 'FONT':
        if not obj.data.body.strip():
            raise MorphError(f"Text '{obj.name}' is empty; type some text first")
        return
    splines = list(obj.data.splines)
    if not splines:
        raise MorphError(f"Curve '{obj.name}' has no splines")
    for k, spline in enumerate(splines):
        which = f"Curve '{obj.name}'" if len(splines) == 1 else f"Spline {k} of curve '{obj.name}'"
        if not spline.use_cyclic_u:
            raise MorphError(f"{which} is open; close it first (Curve ▸ Toggle Cyclic, Alt+C)")
        if spline.type not in SPLINE_TYPES:
            raise MorphError(f"{which} is a {spline.type} spline; use Bézier, Poly or NURBS "
                             "(Curve ▸ Set Spline Type)")


def filled_shape_deformers(obj) -> list:
    """The viewport modifiers that deform the filled shape Blender shows but not the splines that
    Morph Curves reads: deforming ones after the last applied on the splines (Apply on Spline, Hook,
    Soft Body: Blender applies those and all before them to the control points); on a text, all."""
    mods = [m for m in obj.modifiers if m.show_viewport]
    on_spline = 0
    if obj.type == 'CURVE':
        for i, mod in enumerate(mods):
            if mod.type in TOPOLOGY_MODIFIERS:
                break
            if mod.type in {'HOOK', 'SOFT_BODY'} or mod.use_apply_on_spline:
                on_spline = i + 1
    return [m for m in mods[on_spline:] if m.type not in TOPOLOGY_MODIFIERS]


def filled_shape_warning(obj, role: str) -> str | None:
    """What the morph of ``obj`` leaves out (see :func:`filled_shape_deformers`), or None."""
    mods = filled_shape_deformers(obj)
    if not mods:
        return None
    word = object_word(obj).lower()
    text = (f"The {role} '{obj.name}': its {modifier_label(mods[0])} deforms the filled shape, not the {word}, "
            f"so the morph ends on the {word} without it; ")
    if obj.type == 'FONT':
        return text + "convert the text to a curve (Object ▸ Convert ▸ Curve) and turn on its Apply on Spline"
    return text + "turn on its Apply on Spline (in the modifier's header) to morph the curve as deformed"


def solid_settings(obj) -> list[str]:
    """The curve settings that make Blender show ``obj`` with thickness ("Extrude", "Bevel")."""
    cu = obj.data
    bevel = cu.bevel_depth > 0 or (cu.bevel_mode == 'OBJECT' and cu.bevel_object is not None)
    return [name for name, on in (("Extrude", cu.extrude > 0), ("Bevel", bevel)) if on]


def thickness_plan(src, tgt) -> tuple[float, str]:
    """(Solidify thickness for the result, warning) for shapes shown with Extrude or Bevel: the morph
    is of the flat filled shapes; the result gets the source's extrusion back as a Solidify
    modifier (2 × Extrude, centred like Blender's extrusion); a bevel is not morphed."""
    shown = [(obj, role, solid_settings(obj)) for obj, role in ((src, "source"), (tgt, "target"))]
    shown = [(obj, role, names) for obj, role, names in shown if names]
    if not shown:
        return 0.0, ""
    thickness = 2.0 * src.data.extrude
    said = "; ".join(f"the {role} '{obj.name}' is shown with {' and '.join(names)}" for obj, role, names in shown)
    text = f"{said[0].upper()}{said[1:]}: the morph is of the flat filled shapes"
    if thickness > 0:
        text += f"; the result gets a Solidify modifier {thickness:g} thick (the source's Extrude)"
        if tgt.data.extrude != src.data.extrude:
            text += f", not the target's {2.0 * tgt.data.extrude:g}"
    if any("Bevel" in names for _, _, names in shown):
        text += "; the bevel is not morphed"
    return thickness, text


# --------------------------------------------------------------------------------------------
# sampling
# --------------------------------------------------------------------------------------------

def _get(collection, key: str, width: int, dtype=np.float64) -> np.ndarray:
    buf = np.empty(width * len(collection), dtype=dtype)
    collection.foreach_get(key, buf)
    return buf.reshape(len(collection), width) if width > 1 else buf


def bezier_samples(spline, resolution: int):
    """Closed Bézier spline sampled like Blender draws it: (points (k, 3), control index (k,))."""
    bp = spline.bezier_points
    co, hl, hr = (_get(bp, key, 3) for key in ("co", "handle_left", "handle_right"))
    p0, p1, p2, p3 = co, hr, np.roll(hl, -1, axis=0), np.roll(co, -1, axis=0)
    s = (np.arange(resolution, dtype=np.float64) / resolution)[None, :, None]
    pts = ((1 - s) ** 3 * p0[:, None] + 3 * (1 - s) ** 2 * s * p1[:, None]
           + 3 * (1 - s) * s ** 2 * p2[:, None] + s ** 3 * p3[:, None])
    ctrl = np.full((len(bp), resolution), -1, dtype=np.int64)
    ctrl[:, 0] = np.arange(len(bp))
    return pts.reshape(-1, 3), ctrl.ravel()


def _cardinal_bspline(x: np.ndarray, degree: int) -> np.ndarray:
    """The uniform B-spline of ``degree`` on [0, degree + 1] (Cox-de Boor recursion)."""
    if degree == 0:
        return ((x >= 0) & (x < 1)).astype(np.float64)
    return (x * _cardinal_bspline(x, degree - 1)
            + (degree + 1 - x) * _cardinal_bspline(x - 1, degree - 1)) / degree


def _uniform_basis(n: int, order: int, resolution: int):
    """(rows (n, resolution, order) of control point indices, basis (resolution, order)): the cyclic
    spline with uniform knots, span j over control points j .. j + order - 1."""
    degree = order - 1
    s = np.arange(resolution, dtype=np.float64) / resolution
    basis = np.stack([_cardinal_bspline(s + degree - i, degree) for i in range(order)], axis=1)
    idx = (np.arange(n)[:, None] + np.arange(order)[None, :]) % n
    return idx, basis


def cyclic_knots(n: int, order: int, endpoint: bool, bezier: bool) -> np.ndarray:
    """The knot vector Blender uses for a cyclic NURBS spline of ``n`` points (its Endpoint and Bézier
    options; n + 2 order - 1 knots for the n + order - 1 points of the wrapped control polygon).
    Inner knots repeat once, or order - 1 times with Bézier; the last 2 order - 1 knots repeat the
    spacing of the first ones, which closes the spline smoothly."""
    repeat_inner = order - 1 if bezier else 1
    head = order - 1 if endpoint else (min(2, repeat_inner) if bezier else 1)
    count, tail = n + 2 * order - 1, 2 * order - 1
    knots = np.zeros(count)
    start = 1 if endpoint else 0
    current, left = float(start), head
    for i in range(start, count - tail):
        knots[i] = current
        left -= 1
        if left == 0:
            current, left = current + 1.0, repeat_inner
    knots[count - tail:] = current + (knots[:tail] - knots[0])
    return knots


def bspline_basis(knots: np.ndarray, order: int, u: np.ndarray) -> np.ndarray:
    """(len(u), len(knots) - order) B-spline basis functions of ``order`` at the parameters ``u``
    (Cox-de Boor recursion)."""
    m = len(knots) - 1
    basis = ((knots[None, :-1] <= u[:, None]) & (u[:, None] < knots[None, 1:])).astype(np.float64)
    for k in range(2, order + 1):
        left, right = knots[k - 1:m] - knots[:m - k + 1], knots[k:m + 1] - knots[1:m - k + 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(left > 0, (u[:, None] - knots[None, :m - k + 1]) / left, 0.0)
            b = np.where(right > 0, (knots[None, k:m + 1] - u[:, None]) / right, 0.0)
        basis = a * basis[:, :-1] + b * basis[:, 1:]
    return basis


def nurbs_samples(spline, resolution: int) -> np.ndarray:
    """Closed NURBS spline sampled as Blender draws it: its knot vector (Endpoint, Bézier), weights
    from the 4th coordinate, ``resolution`` points per control point, evenly in the parameter: (k, 3).
    MorphError for Bézier knots that Blender cannot draw (it shows nothing then)."""
    co4 = _get(spline.points, "co", 4)
    n = len(co4)
    order = max(2, min(int(spline.order_u), n))
    if spline.use_bezier_u and order > 2 and n % (order - 1):
        raise MorphError(f"a NURBS spline with Bézier knots and order {order} needs a multiple of {order - 1} "
                         f"points (it has {n}), so Blender draws nothing; add or remove points, change the "
                         "order or turn off Bézier")
    hom = np.concatenate([co4[:, :3] * co4[:, 3:], co4[:, 3:]], axis=1)  # homogeneous points
    if not (spline.use_endpoint_u or spline.use_bezier_u):  # uniform knots: the cardinal B-spline per span
        idx, basis = _uniform_basis(n, order, resolution)
        pts = np.einsum("rk,jkc->jrc", basis, hom[idx]).reshape(-1, 4)
    else:
        knots = cyclic_knots(n, order, spline.use_endpoint_u, spline.use_bezier_u)
        u0, u1 = knots[order - 1], knots[n + order - 1]
        u = u0 + (u1 - u0) * np.arange(n * resolution) / (n * resolution)
        pts = bspline_basis(knots, order, u) @ hom[np.arange(n + order - 1) % n]
    if np.any(pts[:, 3] <= 0):
        raise MorphError("a NURBS spline has non-positive weights")
    return pts[:, :3] / pts[:, 3:]


def sample_spline(spline, default_resolution: int) -> SplineOutline:
    """One closed spline sampled (see the module docstring)."""
    res = max(int(spline.resolution_u or default_resolution or 12), 1)
    if spline.type == 'BEZIER':
        pts, ctrl = bezier_samples(spline, res)
        selected = np.flatnonzero(_get(spline.bezier_points, "select_control_point", 1, bool))
    elif spline.type == 'NURBS':
        pts = nurbs_samples(spline, res)
        ctrl = np.full(len(pts), -1, dtype=np.int64)
        selected = np.zeros(0, dtype=np.int64)
    else:  # 'POLY'
        pts = _get(spline.points, "co", 4)[:, :3]
        ctrl = np.arange(len(pts))
        selected = np.flatnonzero(_get(spline.points, "select", 1, bool))
    return SplineOutline(pts, ctrl, selected)


def _dedup(out: SplineOutline, eps: float) -> SplineOutline:
    """Drop samples equal to the next one (zero-length segments)."""
    keep = np.linalg.norm(out.points - np.roll(out.points, -1, axis=0), axis=1) > eps
    return SplineOutline(out.points[keep], out.control[keep], out.selected)


def read_outlines(obj, depsgraph, space: str) -> list[SplineOutline]:
    """Every closed outline of a curve or text object, in ``space`` ('WORLD' or 'LOCAL').

    MorphError for open or unsupported splines, too few points or non-finite coordinates."""
    check_curve(obj)
    evaluated = obj.evaluated_get(depsgraph)
    # as the viewport shows it: a text's glyph outlines; a curve's splines with its active shape key
    # and deform modifiers applied to the control points (the splines are the data's, one for one)
    curve = evaluated.to_curve(depsgraph, apply_modifiers=obj.type == 'CURVE')
    try:
        splines = [sp for sp in curve.splines if sp.use_cyclic_u]
        outlines = []
        for k, sp in enumerate(splines):
            try:
                outlines.append(sample_spline(sp, curve.resolution_u))
            except MorphError as exc:
                where = f"Spline {k} of curve '{obj.name}'" if len(splines) > 1 else f"Curve '{obj.name}'"
                raise MorphError(f"{where}: {exc}") from exc
    finally:
        evaluated.to_curve_clear()
    if not outlines:
        raise MorphError(f"Text '{obj.name}' has no closed outlines (only spaces?)")
    def which(k):
        return f"{object_word(obj)} '{obj.name}'" + (f" (outline {k})" if len(outlines) > 1 else "")
    for k, out in enumerate(outlines):
        if not np.all(np.isfinite(out.points)):
            raise MorphError(f"{which(k)} has non-finite control point coordinates")
    if space == 'WORLD':
        m = np.array(obj.matrix_world, dtype=np.float64)
        for out in outlines:
            out.points = out.points @ m[:3, :3].T + m[:3, 3]
    allp = np.vstack([o.points for o in outlines])
    eps = 1e-9 * max(float(np.linalg.norm(np.ptp(allp, axis=0))), 1e-12)
    outlines = [_dedup(o, eps) for o in outlines]
    for k, out in enumerate(outlines):
        if len(out.points) < 3:
            raise MorphError(f"{which(k)} has fewer than 3 distinct points; move its control points apart "
                             "(or delete it)")
    return outlines
