"""Scene building and headless Cycles rendering for the demo (bpy is passed in, never imported here).

A filmstrip is a scene of its own: rows of meshes (linear blending above ARAP) at
the sample times, orthographic camera, flat studio lighting, text labels, rendered
with Cycles on the CPU.
"""
import numpy as np

ROW_COLOURS = {"linear": (0.85, 0.33, 0.25, 1.0), "ARAP": (0.20, 0.45, 0.80, 1.0),
               "linear S": (0.55, 0.45, 0.75, 1.0)}


def mesh_from_arrays(bpy, name, verts, faces):
    """A new mesh datablock from numpy arrays (foreach_set, no per-vertex Python loop)."""
    verts = np.asarray(verts, dtype=np.float64)
    if verts.shape[1] == 2:
        verts = np.c_[verts, np.zeros(len(verts))]
    faces = np.asarray(faces, dtype=np.int32)
    me = bpy.data.meshes.new(name)
    me.vertices.add(len(verts))
    me.vertices.foreach_set("co", verts.astype(np.float32).ravel())
    k = faces.shape[1]
    me.loops.add(faces.size)
    me.loops.foreach_set("vertex_index", faces.ravel())
    me.polygons.add(len(faces))
    me.polygons.foreach_set("loop_start", np.arange(0, faces.size, k, dtype=np.int32))
    me.update()
    me.validate()
    return me


def material(bpy, name, rgba, *, flat=False):
    """Principled material; flat=True: pure emission of rgba (unlit colour, exact on screen)."""
    mat = bpy.data.materials.get(name) or bpy.data.materials.new(name)
    mat.diffuse_color = rgba
    nt = mat.node_tree
    if nt is None:
        mat.use_nodes = True
        nt = mat.node_tree
    bsdf = next(n for n in nt.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Roughness"].default_value = 0.5
    if flat:
        bsdf.inputs["Base Color"].default_value = (0.0, 0.0, 0.0, 1.0)
        bsdf.inputs["Specular IOR Level"].default_value = 0.0
        bsdf.inputs["Emission Color"].default_value = rgba
        bsdf.inputs["Emission Strength"].default_value = 1.0
    else:
        bsdf.inputs["Base Color"].default_value = rgba
    return mat


def studio_world(bpy, name, light=0.35):
    """White background seen by the camera; a dimmer uniform light for everything else."""
    world = bpy.data.worlds.new(name)
    if world.node_tree is None:
        world.use_nodes = True
    nt = world.node_tree
    out = next(n for n in nt.nodes if n.type == "OUTPUT_WORLD")
    for n in list(nt.nodes):
        if n.name != out.name:
            nt.nodes.remove(n)
    dim, white = nt.nodes.new("ShaderNodeBackground"), nt.nodes.new("ShaderNodeBackground")
    dim.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    dim.inputs["Strength"].default_value = light
    white.inputs["Color"].default_value = (1.0, 1.0, 1.0, 1.0)
    white.inputs["Strength"].default_value = 1.0
    path, mix = nt.nodes.new("ShaderNodeLightPath"), nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(path.outputs["Is Camera Ray"], mix.inputs["Fac"])
    nt.links.new(dim.outputs["Background"], mix.inputs[1])
    nt.links.new(white.outputs["Background"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return world


def _label(bpy, scene, text, location, size, rgba):
    cu = bpy.data.curves.new(f"label {text}", "FONT")
    cu.body = text
    cu.size = size
    cu.align_x = "RIGHT"
    cu.align_y = "CENTER"
    ob = bpy.data.objects.new(f"label {text}", cu)
    ob.location = location
    ob.data.materials.append(material(bpy, "demo label", rgba, flat=True))
    scene.collection.objects.link(ob)
    return ob


def view_frame(points):
    """An orthonormal frame (right, up, towards camera) that looks at the plane of largest extent."""
    pts = np.concatenate([p.reshape(-1, p.shape[-1]) for p in points])
    if pts.shape[1] == 2:
        return np.eye(3)
    c = pts - pts.mean(0)
    _, _, vt = np.linalg.svd(c[:: max(1, len(c) // 20000)], full_matrices=False)
    right, up = vt[0], vt[1]
    normal = np.cross(right, up)
    # prefer looking from +z/+y/-x-ish, and "up" pointing to +z or +y where possible
    if normal @ np.array([0.2, 0.3, 1.0]) < 0:
        normal, up = -normal, -up
    return np.stack([right, up, normal])


def filmstrip(bpy, name, rows, faces, ts, path, *, width=1600, samples=16, flat=False, col_labels=True):
    """Render rows of shapes to a PNG.

    rows: list of (label, frames) with frames (k, n, d) -- one column per t in ts.
    flat: 2D shapes (flat emission shading plus a wireframe of the triangulation).
    width: picture width in pixels; the height follows from the content.
    Returns the scene (kept in the .blend for inspection).
    """
    scene = bpy.data.scenes.new(name)
    frame = view_frame([f for _, f in rows])
    proj = [np.asarray(f, float) @ (frame[:2].T if f.shape[-1] == 3 else np.eye(2)) for _, f in rows]
    depth = [np.asarray(f, float) @ frame[2] if f.shape[-1] == 3 else np.zeros(f.shape[:2]) for _, f in rows]
    ext = np.max([np.ptp(p[i], axis=0) for p in proj for i in range(len(ts))], axis=0)
    gap = 0.25 * ext.max()
    cell = ext + gap
    nrow, ncol = len(rows), len(ts)
    for r, ((label, _), p, z) in enumerate(zip(rows, proj, depth)):
        rgba = ROW_COLOURS.get(label, (0.5, 0.5, 0.5, 1.0))
        mat = material(bpy, f"demo {label}" + (" flat" if flat else ""), rgba, flat=flat)
        for c in range(ncol):
            centre = p[c].min(0) + 0.5 * np.ptp(p[c], axis=0)
            xy = p[c] - centre + [c * cell[0], -r * cell[1]]
            verts = np.c_[xy, z[c] - z[c].mean()]
            me = mesh_from_arrays(bpy, f"{name} {label} t={ts[c]:g}", verts, faces)
            me.materials.append(mat)
            ob = bpy.data.objects.new(me.name, me)
            scene.collection.objects.link(ob)
            if flat:  # the triangulation, drawn as a thin dark wireframe just above the fill
                wire_me = me.copy()
                wire_me.materials.clear()
                wire_me.materials.append(material(bpy, "demo wire", (0.02, 0.02, 0.02, 1.0), flat=True))
                wire = bpy.data.objects.new(me.name + " wire", wire_me)
                mod = wire.modifiers.new("wire", "WIREFRAME")
                mod.thickness = 0.003 * ext.max()
                mod.use_even_offset = False  # no miter spikes at the sharp corners of thin triangles
                wire.location.z = 0.01 * ext.max()
                scene.collection.objects.link(wire)
        _label(bpy, scene, label, (-0.6 * cell[0], -r * cell[1], 0.0), 0.3 * cell[1], (0.0, 0.0, 0.0, 1))
    if col_labels:
        for c, t in enumerate(ts):
            lab = _label(bpy, scene, f"t = {t:g}", (c * cell[0], 0.62 * cell[1], 0.0), 0.2 * cell[1],
                         (0.0, 0.0, 0.0, 1))
            lab.data.align_x = "CENTER"
    # camera: orthographic, looking down -z at the grid
    left, right = -(0.5 + 1.4) * cell[0], (ncol - 0.5 + 0.1) * cell[0]  # room for the row labels
    top, bottom = 0.85 * cell[1], -(nrow - 0.5 + 0.1) * cell[1]
    span_x, span_y = right - left, top - bottom
    resolution = (int(width), int(round(width * span_y / span_x / 2)) * 2)
    cam = bpy.data.cameras.new(name + " camera")
    cam.type = "ORTHO"
    cam.ortho_scale = span_x
    cam_ob = bpy.data.objects.new(name + " camera", cam)
    cam_ob.location = ((left + right) / 2, (top + bottom) / 2, 10 * ext.max())
    cam.clip_end = 100 * ext.max()
    scene.collection.objects.link(cam_ob)
    scene.camera = cam_ob
    if not flat:
        sun = bpy.data.lights.new(name + " sun", "SUN")
        sun.energy = 4.0
        sun_ob = bpy.data.objects.new(name + " sun", sun)
        sun_ob.rotation_euler = (0.6, -0.5, 0.3)
        scene.collection.objects.link(sun_ob)
    world = studio_world(bpy, name + " world", light=1.0 if flat else 0.3)
    scene.world = world
    r = scene.render
    r.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False
    r.resolution_x, r.resolution_y = resolution
    r.resolution_percentage = 100
    r.image_settings.file_format = "PNG"
    scene.view_settings.view_transform = "Standard"
    r.filepath = str(path)
    with bpy.context.temp_override(scene=scene):
        bpy.ops.render.render(write_still=True)
    return scene
