"""Helpers shared by the Blender tests (bpy is passed in; never imported here)."""
from __future__ import annotations

import contextlib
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


@contextlib.contextmanager
def shown_mesh(bpy, obj):
    """The mesh of ``obj`` as the depsgraph evaluates it now (freed on exit)."""
    ob = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    try:
        yield ob.to_mesh()
    finally:
        ob.to_mesh_clear()


def shown_coords(bpy, obj) -> np.ndarray:
    """Local vertex coordinates of ``obj`` as the viewport shows it now."""
    with shown_mesh(bpy, obj) as me:
        return coords(me)


def evaluated_coords(bpy, obj, frame) -> np.ndarray:
    """Local vertex coordinates of ``obj`` as the depsgraph evaluates them at ``frame``."""
    bpy.context.scene.frame_set(frame)
    return shown_coords(bpy, obj)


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
    bpy.context.view_layer.update()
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


def bezier_outline(bpy, name, points, *, location=(0, 0, 0), handles='AUTO', resolution=6, cyclic=True,
                   z=None, kind='BEZIER'):
    """A curve object with one spline through the 2D ``points`` (closed unless ``cyclic=False``)."""
    cu = bpy.data.curves.new(name, 'CURVE')
    cu.dimensions = '3D'
    cu.resolution_u = resolution
    pts = np.asarray(points, dtype=float)
    zz = np.zeros(len(pts)) if z is None else np.asarray(z, dtype=float)
    if kind == 'BEZIER':
        sp = cu.splines.new('BEZIER')
        sp.bezier_points.add(len(pts) - 1)
        for bp, (x, y), h in zip(sp.bezier_points, pts, zz):
            bp.co = (x, y, h)
            bp.handle_left_type = bp.handle_right_type = handles
    else:
        sp = cu.splines.new('POLY')
        sp.points.add(len(pts) - 1)
        for p, (x, y), h in zip(sp.points, pts, zz):
            p.co = (x, y, h, 1.0)
    sp.use_cyclic_u = cyclic
    sp.resolution_u = resolution
    ob = bpy.data.objects.new(name, cu)
    ob.location = location
    bpy.context.scene.collection.objects.link(ob)
    return ob


def blob(n=8, rx=1.0, ry=0.7):
    a = 2 * np.pi * np.arange(n) / n
    return np.stack([rx * np.cos(a), ry * np.sin(a)], axis=1)


def star(n=5, r_out=1.2, r_in=0.5):
    a = np.pi / 2 + np.pi * np.arange(2 * n) / n
    r = np.where(np.arange(2 * n) % 2 == 0, r_out, r_in)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def signed_areas_xy(co, tris):
    p = co[:, :2]
    a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


def polygon_area(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


BATCH_SCRIPT = ROOT / "scripts" / "arap_morph_batch.py"


def run_batch(blender, *args, cwd):
    """Run the batch script with these arguments in ``cwd``, with the installed extension's user
    folder: the finished process (stdout, stderr, returncode)."""
    import os
    import subprocess
    import sys

    env = dict(os.environ, BLENDER_USER_RESOURCES=str(blender.user_resources))
    return subprocess.run([sys.executable, str(BATCH_SCRIPT), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=300)
