"""Helpers shared by the Blender tests (bpy is passed in; never imported here)."""
from __future__ import annotations

import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]


# ---------------------------------------------------------------------------------------------
# helpers shared by the Blender tests
# ---------------------------------------------------------------------------------------------

def coords(mesh) -> np.ndarray:
    n = len(mesh.vertices)
    a = np.empty(3 * n, dtype=np.float32)
    mesh.vertices.foreach_get("co", a)
    return a.reshape(n, 3).astype(np.float64)


def world_coords(obj) -> np.ndarray:
    m = np.array(obj.matrix_world)
    return coords(obj.data) @ m[:3, :3].T + m[:3, 3]


def triangles(mesh) -> np.ndarray:
    mesh.calc_loop_triangles()
    t = np.empty(3 * len(mesh.loop_triangles), dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", t)
    return t.reshape(-1, 3)


def evaluated_coords(bpy, obj, frame) -> np.ndarray:
    """Local vertex coordinates of ``obj`` as the depsgraph evaluates them at ``frame``."""
    bpy.context.scene.frame_set(frame)
    dg = bpy.context.evaluated_depsgraph_get()
    ob = obj.evaluated_get(dg)
    me = ob.to_mesh()
    try:
        return coords(me)
    finally:
        ob.to_mesh_clear()


def mesh_object(bpy, name, verts, faces, location=(0, 0, 0)):
    me = bpy.data.meshes.new(name)
    me.from_pydata([tuple(v) for v in np.asarray(verts, float)], [], [tuple(f) for f in faces])
    me.update()
    ob = bpy.data.objects.new(name, me)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def tube(rings=9, segments=12, radius=0.5, length=4.0):
    """A closed cylinder along z: `rings` rings of `segments` vertices, caps as triangle fans."""
    ang = 2 * np.pi * np.arange(segments) / segments
    z = np.linspace(-length / 2, length / 2, rings)
    ring = np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)
    verts = [np.column_stack([ring, np.full(segments, zz)]) for zz in z]
    verts = np.vstack(verts + [[[0, 0, z[0]], [0, 0, z[-1]]]])
    faces = []
    for r in range(rings - 1):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            faces.append((a, b, b + segments, a + segments))
    bottom, top = rings * segments, rings * segments + 1
    for s in range(segments):
        faces.append((bottom, (s + 1) % segments, s))
        last = (rings - 1) * segments
        faces.append((top, last + s, last + (s + 1) % segments))
    return verts, faces


def select(bpy, objs, active):
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    for o in objs:
        o.select_set(True)
    bpy.context.view_layer.objects.active = active


def snapshot(bpy):
    """Everything a failed operator must leave untouched."""
    state = {"objects": sorted(o.name for o in bpy.data.objects),
             "meshes": sorted(m.name for m in bpy.data.meshes),
             "actions": sorted(a.name for a in bpy.data.actions)}
    for o in bpy.data.objects:
        entry = {"matrix": np.array(o.matrix_world).round(9).tolist(),
                 "modifiers": [m.name for m in o.modifiers]}
        if o.type == 'MESH':
            entry["co"] = coords(o.data).round(7).tolist()
            entry["shape_keys"] = o.data.shape_keys is not None
        state[o.name] = entry
    return state


def data_dir(*parts) -> pathlib.Path | None:
    for base in (ROOT / "tests" / "data", ROOT.parent / "shared" / "data"):
        p = base.joinpath(*parts)
        if p.exists():
            return p
    return None
