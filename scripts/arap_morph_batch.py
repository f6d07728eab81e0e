#!/usr/bin/env python3
# SPDX-License-Identifier: GPL-3.0-or-later
"""ARAP Morph batch: morph two meshes (OBJ files or objects of a .blend) without a UI and write a
.blend with the baked animation and/or a .pc2 point cache.

Run it with Blender:

    blender -b --python scripts/arap_morph_batch.py -- --obj rest.obj pose.obj --output-blend out.blend

or with the bpy module (pip install bpy==5.0.1):

    python scripts/arap_morph_batch.py --obj rest.obj pose.obj --pc2 out.pc2 --frames 1 48

The installed ARAP Morph extension is used when Blender has it; otherwise the add-on is loaded from
this source tree. Exit code: 0 success, 1 the morph failed (message on stderr), 2 bad arguments.
Outputs are written under temporary names and renamed only when the whole run succeeded: a failed
run leaves every existing file as it was.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import os
import pathlib
import sys
import time

SOURCE_ROOT = pathlib.Path(__file__).resolve().parents[1]
OP_NAME = "ARAP_MORPH_OT_morph_meshes"


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="arap_morph_batch.py",
        description="As-rigid-as-possible morph of two meshes (same topology) or two closed planar "
                    "curves, baked into a .blend (shape keys or Mesh Cache) and/or a .pc2 file.",
        epilog="Blender: blender -b --python scripts/arap_morph_batch.py -- ARGS   "
               "bpy module: python scripts/arap_morph_batch.py ARGS")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--obj", nargs=2, metavar=("SOURCE.obj", "TARGET.obj"),
                     help="two OBJ files with the same vertices and faces (vertex i ↔ vertex i)")
    src.add_argument("--blend", metavar="FILE.blend", help="a .blend file holding the two objects")
    p.add_argument("--objects", nargs=2, metavar=("SOURCE", "TARGET"),
                   help="object names in --blend (required with --blend)")
    p.add_argument("--curves", action="store_true",
                   help="the two --blend objects are closed planar curves (Morph Curves)")
    p.add_argument("--output-blend", metavar="OUT.blend", help="write a .blend with the morph object")
    p.add_argument("--pc2", metavar="OUT.pc2", help="write the animation as a PC2 point cache "
                   "(with --output-blend the .blend plays it through a Mesh Cache modifier)")
    p.add_argument("--frames", nargs=2, type=int, default=(1, 48), metavar=("START", "END"),
                   help="frame range (default 1 48)")
    p.add_argument("--method", choices=("arap", "symmetric", "linear"), default="arap",
                   help="interpolation: ARAP (default), symmetric ARAP, or plain linear blending")
    p.add_argument("--mode", choices=("auto", "volume", "surface"), default="auto",
                   help="meshes: auto (default: volume for closed meshes, surface for open ones), volume "
                        "(tetrahedralised interior) or surface (fast, no tetrahedralisation)")
    p.add_argument("--inbetweens", type=int, default=0,
                   help="shape keys: number of in-between keys spread evenly (default 0 = automatic: placed "
                        "where the path bends, within 0.1%% of the bounding-box diagonal)")
    p.add_argument("--t-range", nargs=2, type=float, default=(0.0, 1.0), metavar=("TMIN", "TMAX"),
                   help="morph parameter at the first and last frame (default 0 1; e.g. -0.5 1.5 "
                        "extrapolates)")
    p.add_argument("--space", choices=("world", "local"), default="world")
    p.add_argument("--base-mesh", action="store_true",
                   help="morph the base meshes (default: the meshes as the viewport shows them, with their "
                        "modifiers, shape keys and armature poses)")
    p.add_argument("--tet-edge-length", type=float, default=0.0,
                   help="volume mode: tet edge length relative to the bounding-box diagonal (0 = auto)")
    p.add_argument("--max-edge", type=float, default=0.0,
                   help="curves: longest triangle edge relative to the shape size (0 = automatic)")
    args = p.parse_args(argv)
    for problem in number_problems(args) + output_problems(args):
        p.error(problem)
    if args.blend and not args.objects:
        p.error("--blend needs --objects SOURCE TARGET")
    if args.obj and (args.objects or args.curves):
        p.error("--objects/--curves go with --blend, not with --obj")
    if not (args.output_blend or args.pc2):
        p.error("nothing to write: give --output-blend and/or --pc2")
    for f in (args.obj or []) + ([args.blend] if args.blend else []):
        if not os.path.isfile(f):
            p.error(f"no such file: {f}")
    if args.inbetweens < 0 or args.inbetweens == 1:
        p.error(f"--inbetweens: need 0 (automatic) or at least 2, got {args.inbetweens}")
    if args.frames[1] <= args.frames[0]:
        p.error(f"--frames: END ({args.frames[1]}) must be after START ({args.frames[0]})")
    return args


def number_problems(args) -> list[str]:
    """Non-finite or out-of-range numbers (argparse's float() accepts "inf" and "nan")."""
    out = []
    if not all(math.isfinite(t) for t in args.t_range):
        out.append(f"--t-range: TMIN and TMAX must be finite numbers, got {args.t_range[0]} {args.t_range[1]}")
    elif args.t_range[0] == args.t_range[1]:
        out.append(f"--t-range: TMIN and TMAX are equal ({args.t_range[0]}): nothing would move")
    el = args.tet_edge_length
    if not (el == 0 or (math.isfinite(el) and 1e-3 <= el <= 1)):
        out.append(f"--tet-edge-length: 0 (automatic) or 0.001 to 1 (relative to the bounding-box "
                   f"diagonal), got {el}")
    if not (args.max_edge == 0 or (math.isfinite(args.max_edge) and 0.002 <= args.max_edge <= 1)):
        out.append(f"--max-edge: 0 (automatic) or 0.002 to 1 (relative to the shape size), got {args.max_edge}")
    return out


#: The output options and the file extension each must have.
OUTPUTS = (("--output-blend", "output_blend", ".blend"), ("--pc2", "pc2", ".pc2"))


def output_problems(args) -> list[str]:
    """Outputs with the wrong extension, that are folders, or that would replace an input."""
    inputs = {os.path.realpath(f): f for f in (args.obj or []) + ([args.blend] if args.blend else [])}
    out = []
    for option, attr, ext in OUTPUTS:
        path = getattr(args, attr)
        if not path:
            continue
        if not path.lower().endswith(ext):
            out.append(f"{option} {path}: the file name must end with {ext}")
        elif os.path.isdir(path):
            out.append(f"{option} {path} is a folder; give a {ext} file name")
        elif os.path.realpath(path) in inputs:
            out.append(f"{option} {path} is an input file; write the result to another file")
        else:
            problem = folder_problem(os.path.dirname(os.path.abspath(path)))
            if problem:
                out.append(f"{option} {path}: {problem}")
    return out


def folder_problem(folder: str) -> str:
    """Why an output cannot be written into ``folder`` (made if missing), or "": the nearest existing
    folder on its path is a file, or is not writable."""
    existing = folder
    while not os.path.lexists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        return f"'{existing}' is a file, not a folder"
    if not os.access(existing, os.W_OK | os.X_OK):
        return f"the folder '{existing}' is not writable"
    return ""


class StagedOutput:
    """An output file written under a temporary name in its folder and renamed over the real name
    only when the whole run succeeded, so a failed run leaves every existing file as it was."""

    def __init__(self, path: str):
        self.path = os.path.abspath(path)
        folder, name = os.path.split(self.path)
        stem, ext = os.path.splitext(name)
        self.temp = os.path.join(folder, f".{stem}.partial-{os.getpid()}{ext}")  # keeps the extension

    def commit(self) -> None:
        os.replace(self.temp, self.path)

    def discard(self) -> None:
        for path in (self.temp, self.temp + "1"):  # and the .blend1 backup of a second save
            if os.path.lexists(path):
                os.remove(path)


def script_argv():
    """Arguments after ``--`` under Blender, else everything after the script name."""
    if "--" in sys.argv:
        return sys.argv[sys.argv.index("--") + 1:]
    return sys.argv[1:]


def ensure_extension(bpy) -> str:
    """Enable the installed extension, or load the add-on from this source tree."""
    if hasattr(bpy.types, OP_NAME):
        return "already enabled"
    import addon_utils
    for repo in bpy.context.preferences.extensions.repos:
        name = f"bl_ext.{repo.module}.arap_morph"
        try:
            addon_utils.enable(name, default_set=True, handle_error=lambda exc: None)
        except Exception:
            pass
        if hasattr(bpy.types, OP_NAME):
            return name
    spec = importlib.util.spec_from_file_location(
        "arap_morph", SOURCE_ROOT / "__init__.py", submodule_search_locations=[str(SOURCE_ROOT)])
    module = importlib.util.module_from_spec(spec)
    sys.modules["arap_morph"] = module
    spec.loader.exec_module(module)
    module.register()
    return f"source tree {SOURCE_ROOT}"


def import_obj(bpy, path: str, name: str):
    before = set(bpy.data.objects)
    bpy.ops.wm.obj_import(filepath=os.path.abspath(path))
    new = [o for o in bpy.data.objects if o not in before and o.type == 'MESH']
    if len(new) != 1:
        raise RuntimeError(f"{path}: expected one mesh object, the OBJ importer made {len(new)}")
    new[0].name = name
    return new[0]


def fail(message: str, code: int = 1):
    print(f"arap_morph_batch: error: {message}", file=sys.stderr)
    sys.stdout.flush()
    sys.exit(code)


def extension_t_limit(bpy) -> float:
    """The add-on's bound on |T Min| and |T Max| (its operators refuse what lies beyond)."""
    module = getattr(bpy.types, OP_NAME).__module__  # <package>.operators.morph_meshes
    return sys.modules[module.rsplit(".", 1)[0] + ".common"].T_LIMIT


def main(argv=None) -> int:
    args = parse_args(script_argv() if argv is None else argv)
    try:
        import bpy
    except ImportError:
        fail("needs Blender (blender -b --python ...) or the bpy module (pip install bpy)", 2)
    try:
        return run(bpy, args)
    except Exception as exc:  # under `blender -b` an uncaught traceback would still exit with 0
        msg = str(exc).strip()
        if msg.startswith("Error: "):
            msg = msg[len("Error: "):]
        msg = msg.splitlines()[0] if msg else ""
        if not isinstance(exc, RuntimeError):  # a bpy error says what it is; others get their type
            msg = f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__
        fail(msg, 1)


def run(bpy, args) -> int:
    t0 = time.perf_counter()
    if args.blend:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
        src_name, tgt_name = args.objects
        for n in (src_name, tgt_name):
            if n not in bpy.data.objects:
                fail(f"{args.blend} has no object named '{n}' "
                     f"(objects: {', '.join(sorted(o.name for o in bpy.data.objects))})", 2)
    else:
        bpy.ops.wm.read_homefile(use_empty=True)
        try:
            a = import_obj(bpy, args.obj[0], pathlib.Path(args.obj[0]).stem)
            b = import_obj(bpy, args.obj[1], pathlib.Path(args.obj[1]).stem + "_target")
        except RuntimeError as exc:
            fail(str(exc), 2)
        src_name, tgt_name = a.name, b.name
    where = ensure_extension(bpy)
    print(f"arap_morph_batch: ARAP Morph from {where}")
    limit = extension_t_limit(bpy)
    if any(abs(t) > limit for t in args.t_range):
        fail(f"--t-range: TMIN and TMAX must be from {-limit:g} to {limit:g} (0 = source, 1 = target), "
             f"got {args.t_range[0]:g} {args.t_range[1]:g}", 2)

    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = args.frames
    blend_out = StagedOutput(args.output_blend) if args.output_blend else None
    pc2_out = StagedOutput(args.pc2) if args.pc2 else None
    staged = [o for o in (blend_out, pc2_out) if o is not None]
    try:
        new = morph_and_save(bpy, args, src_name, tgt_name, blend_out, pc2_out)
        for output in staged:
            output.commit()
    finally:
        for output in staged:
            output.discard()
    out = [f for f in (args.output_blend, args.pc2) if f]
    kind = "point cache" if args.pc2 else f"{len(new.data.shape_keys.key_blocks) - 1} shape keys"
    print(f"arap_morph_batch: '{src_name}' -> '{tgt_name}': object '{new.name}', {len(new.data.vertices)} "
          f"vertices, frames {args.frames[0]}-{args.frames[1]}, {kind}; wrote {', '.join(out)} "
          f"in {time.perf_counter() - t0:.2f} s")
    return 0


def morph_and_save(bpy, args, src_name: str, tgt_name: str, blend_out: StagedOutput | None,
                   pc2_out: StagedOutput | None):
    """Run the operator and write the outputs under their temporary names; returns the new object."""
    for output in (blend_out, pc2_out):
        if output is not None:
            os.makedirs(os.path.dirname(output.path), exist_ok=True)
    if blend_out is not None:
        # saved first (in the output folder) so that the point cache path is stored relative to it
        bpy.ops.wm.save_as_mainfile(filepath=blend_out.temp)
    method = {"arap": 'ARAP', "symmetric": 'ARAP_SYMMETRIC', "linear": 'LINEAR'}[args.method]
    kw = dict(source=src_name, target=tgt_name, frame_start=args.frames[0], frame_end=args.frames[1],
              method=method, t_min=args.t_range[0], t_max=args.t_range[1], space=args.space.upper(),
              inbetweens=args.inbetweens)
    if pc2_out is not None:
        kw.update(output='POINT_CACHE', cache_path=pc2_out.temp)
    else:
        kw.update(output='SHAPE_KEYS')
    if args.curves:
        op = bpy.ops.arap_morph.morph_curves
        kw.update(max_edge=args.max_edge)
    else:
        op = bpy.ops.arap_morph.morph_meshes
        kw.update(mode=args.mode.upper(), use_evaluated=not args.base_mesh, tet_detail=args.tet_edge_length)
    try:
        result = op(**kw)
    except RuntimeError as exc:  # the operator's ERROR report
        msg = str(exc).strip()
        if msg.startswith("Error: "):
            msg = msg[len("Error: "):]
        fail(msg.splitlines()[0] if msg else "the morph failed", 1)
    if result != {'FINISHED'}:
        fail(f"the morph did not finish ({', '.join(result)})", 1)
    new = bpy.context.view_layer.objects.active
    if blend_out is not None:
        for mod in new.modifiers:  # play the cache under its final name
            if mod.type == 'MESH_CACHE' and pc2_out is not None:
                mod.filepath = bpy.path.relpath(pc2_out.path)
        bpy.ops.wm.save_mainfile()
    return new


if __name__ == "__main__":
    code = main()
    sys.stdout.flush()
    sys.exit(code)
