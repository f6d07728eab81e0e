# SPDX-License-Identifier: GPL-3.0-or-later
"""bpy ↔ numpy for meshes and curves, with foreach_get/foreach_set (no per-vertex Python loops)."""
from __future__ import annotations

from dataclasses import dataclass

import bpy
import numpy as np

from .errors import MorphError
from .selection import check_counts


@dataclass
class MeshData:
    """A mesh read into numpy: coordinates (in the requested space), triangles and polygons."""

    name: str
    co: np.ndarray            # (n, 3) float64, in the requested space
    triangles: np.ndarray     # (m, 3) int64, Blender's loop triangulation
    poly_sizes: np.ndarray    # (p,) int64
    corner_verts: np.ndarray  # (sum(poly_sizes),) int64
    local_co: np.ndarray | None = None  # (n, 3) the object's local coordinates


def matrix_np(matrix) -> np.ndarray:
    return np.array(matrix, dtype=np.float64).reshape(4, 4)


def transform_points(co: np.ndarray, matrix) -> np.ndarray:
    m = matrix_np(matrix)
    return co @ m[:3, :3].T + m[:3, 3]


def get_coords(mesh) -> np.ndarray:
    n = len(mesh.vertices)
    co = np.empty(n * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", co)
    return co.reshape(n, 3).astype(np.float64)


def set_coords(collection, co: np.ndarray) -> None:
    """foreach_set "co" on mesh vertices or shape-key points."""
    collection.foreach_set("co", np.ascontiguousarray(co, dtype=np.float32).ravel())


def _read_mesh(mesh, name: str) -> MeshData:
    co = get_coords(mesh)
    mesh.calc_loop_triangles()
    nt = len(mesh.loop_triangles)
    tris = np.empty(nt * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    npoly = len(mesh.polygons)
    sizes = np.empty(npoly, dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    nl = len(mesh.loops)
    corners = np.empty(nl, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    return MeshData(name=name, co=co, triangles=tris.reshape(nt, 3).astype(np.int64),
                    poly_sizes=sizes.astype(np.int64), corner_verts=corners.astype(np.int64))


def read_mesh_object(obj, depsgraph, *, evaluated: bool, space: str) -> MeshData:
    """Read ``obj``'s base mesh or its evaluated mesh (modifiers applied), in WORLD or LOCAL space."""
    if evaluated:
        ob_eval = obj.evaluated_get(depsgraph)
        mesh = ob_eval.to_mesh()
        try:
            data = _read_mesh(mesh, obj.name)
        finally:
            ob_eval.to_mesh_clear()
    else:
        data = _read_mesh(obj.data, obj.name)
    data.local_co = data.co
    if space == 'WORLD':
        data.co = transform_points(data.co, obj.matrix_world)
    return data


def check_same_topology(a: MeshData, b: MeshData) -> None:
    """Raise MorphError saying exactly how two meshes' connectivity differs."""
    check_counts((a.name, len(a.co), len(a.poly_sizes)), (b.name, len(b.co), len(b.poly_sizes)))
    if not np.array_equal(a.poly_sizes, b.poly_sizes):
        i = int(np.flatnonzero(a.poly_sizes != b.poly_sizes)[0])
        raise MorphError(f"Topology differs: face {i} has {a.poly_sizes[i]} corners in '{a.name}' "
                         f"but {b.poly_sizes[i]} in '{b.name}'")
    if not np.array_equal(a.corner_verts, b.corner_verts):
        k = int(np.flatnonzero(a.corner_verts != b.corner_verts)[0])
        starts = np.concatenate(([0], np.cumsum(a.poly_sizes)))
        i = int(np.searchsorted(starts, k, side="right") - 1)
        sl = slice(starts[i], starts[i + 1])
        raise MorphError(f"Topology differs: face {i} uses vertices {tuple(int(v) for v in a.corner_verts[sl])} "
                         f"in '{a.name}' but {tuple(int(v) for v in b.corner_verts[sl])} in '{b.name}' "
                         "(vertex order must match)")
    for d in (a, b):
        check_shape(f"Mesh '{d.name}'", d.co, a.triangles)


def check_shape(what: str, co: np.ndarray, triangles: np.ndarray) -> None:
    """MorphError naming ``what`` (a mesh, a shape key) and the first offending vertices when a
    coordinate is NaN or infinite, or when every triangle has zero area (relative to the shape's
    size): a shape squashed to a point or onto a line has no rotation or stretch to interpolate."""
    bad = np.flatnonzero(~np.all(np.isfinite(co), axis=1))
    if len(bad):
        listed = ", ".join(str(int(i)) for i in bad[:5]) + (f", ... ({len(bad)} in all)" if len(bad) > 5 else "")
        which = f"vertices {listed}; move those vertices" if len(bad) > 1 else f"vertex {listed}; move it"
        raise MorphError(f"{what} has NaN or infinite coordinates at {which} to real positions or delete them")
    p = co[triangles]
    double_areas = np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    diagonal = float(np.linalg.norm(np.ptp(co, axis=0)))
    if not np.any(double_areas > 1e-12 * diagonal**2):
        raise MorphError(f"{what} has no area: its vertices coincide or lie on one line (every face is "
                         "degenerate); give it back its extent, e.g. undo a scale of 0")


def new_mesh_object_from(src, *, name: str, base_co: np.ndarray, keep_modifiers: list[str] | None,
                         from_evaluated: bool, depsgraph):
    """A new object, a copy of ``src`` (parent, transform, materials) with its own mesh, whose
    vertices are ``base_co`` (local coordinates); not yet linked.

    The mesh is a copy of the base mesh, or with ``from_evaluated`` of the evaluated mesh (when the
    morph ran on a mesh of another topology). Only the modifiers named in ``keep_modifiers`` stay
    (None: all of them). Shape keys and animation of the source are not copied.
    """
    if from_evaluated:
        mesh = bpy.data.meshes.new_from_object(src.evaluated_get(depsgraph), preserve_all_data_layers=True,
                                               depsgraph=depsgraph)
    else:
        mesh = src.data.copy()
    mesh.name = name
    obj = src.copy()
    obj.data = mesh
    obj.name = name
    if obj.animation_data is not None:
        obj.animation_data_clear()
    if keep_modifiers is not None:
        for mod in [m for m in obj.modifiers if m.name not in keep_modifiers]:
            obj.modifiers.remove(mod)
    if mesh.shape_keys is not None:
        obj.shape_key_clear()
    if len(mesh.vertices) == len(base_co):
        set_coords(mesh.vertices, base_co)
        mesh.update()
    return obj


def new_mesh_object(name: str, co: np.ndarray, triangles: np.ndarray, like=None):
    """A new mesh object with the given vertices (local coords) and triangles, not yet linked;
    placed like the object ``like`` (its parent and transform, so the world matrix is the same
    even where a non-uniformly scaled parent shears it)."""
    mesh = bpy.data.meshes.new(name)
    n, m = len(co), len(triangles)
    mesh.vertices.add(n)
    set_coords(mesh.vertices, co)
    mesh.loops.add(3 * m)
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(triangles, dtype=np.int32).ravel())
    mesh.polygons.add(m)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * m, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    mesh.validate(verbose=False)
    obj = bpy.data.objects.new(name, mesh)
    if like is not None:
        obj.parent, obj.parent_type = like.parent, like.parent_type
        if like.parent_type == 'BONE':
            obj.parent_bone = like.parent_bone
        elif like.parent_type in {'VERTEX', 'VERTEX_3'}:
            obj.parent_vertices = like.parent_vertices[:]
        obj.matrix_parent_inverse = like.matrix_parent_inverse.copy()
        obj.matrix_basis = like.matrix_basis.copy()
    return obj


def add_uv_map(mesh, name: str, vertex_uv: np.ndarray):
    """A UV map whose every corner takes the UV of its vertex."""
    layer = mesh.uv_layers.new(name=name)
    nl = len(mesh.loops)
    corners = np.empty(nl, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    layer.data.foreach_set("uv", np.ascontiguousarray(vertex_uv[corners], dtype=np.float32).ravel())
    return layer


def triangle_faces(obj) -> np.ndarray:
    """(m, 3) int64 vertex indices of the loop triangles of ``obj``'s own mesh (its base mesh, as
    its shape keys use it); MorphError naming the object if it has no faces."""
    mesh = obj.data
    mesh.calc_loop_triangles()
    faces = np.empty(3 * len(mesh.loop_triangles), dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", faces)
    if len(faces) == 0:
        raise MorphError(f"Mesh '{obj.name}' has no faces")
    return faces.reshape(-1, 3).astype(np.int64)
