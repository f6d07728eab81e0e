# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Meshes: ARAP interpolation between two meshes of identical topology (paper §3.2)."""
from __future__ import annotations

import os
import time
from collections import OrderedDict

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty

from .common import (
    MODE_ITEMS,
    MorphError,
    check_scale,
    frame_range,
    get_prefs,
    import_core,
    link_like,
    make_active,
    pair_key,
    precompute_directory,
    resolve_pair,
    safe_name,
    volume_mode_available,
)
from .mesh_io import check_same_topology, matrix_np, new_mesh_object_from, read_mesh_object
from .runner import Job, MorphOperatorBase, evaluate_blocks, morph_properties_draw  # noqa: F401

#: In-memory cache of precomputed morphs (key -> morph); the .npz files survive restarts.
_MEMORY_CACHE: "OrderedDict[str, object]" = OrderedDict()
_MEMORY_CACHE_SIZE = 4


class LinearMorph:
    """Plain linear vertex blending (for comparison)."""

    def __init__(self, source, target):
        self.source, self.target = source, target
        self.report = None

    def __call__(self, t):
        return (1.0 - t) * self.source + t * self.target

    def frames(self, ts):
        ts = np.asarray(ts, dtype=np.float64).reshape(-1, 1, 1)
        return (1.0 - ts) * self.source[None] + ts * self.target[None]


def _memory_get(key):
    morph = _MEMORY_CACHE.get(key)
    if morph is not None:
        _MEMORY_CACHE.move_to_end(key)
    return morph


def _memory_put(key, morph):
    _MEMORY_CACHE[key] = morph
    _MEMORY_CACHE.move_to_end(key)
    while len(_MEMORY_CACHE) > _MEMORY_CACHE_SIZE:
        _MEMORY_CACHE.popitem(last=False)


def clear_caches():
    _MEMORY_CACHE.clear()


def precompute_cache_path(context, src_name, tgt_name, key) -> str:
    return os.path.join(precompute_directory(context),
                        f"{safe_name(src_name)}__{safe_name(tgt_name)}__{key}.npz")


def build_mesh_morph(src, tgt, faces, *, method, mode, edge_length, names, cache_path, progress=None,
                     use_cache=True):
    """The morph (``.frames(ts)``) of two same-topology meshes; cached per object pair, in memory and
    as a VolumeMorph .npz at ``cache_path`` (a template with ``{key}``). No bpy: thread-safe.

    Returns (morph, info) where info tells whether it came from the cache and where it is stored.
    """
    info = {"cached": False, "cache_file": None, "mode": mode}
    if method == 'LINEAR':
        return LinearMorph(src, tgt), info
    core = import_core()
    volume_cls = getattr(core, "VolumeMorph", None)
    if volume_cls is None:
        raise MorphError("The 3D pipeline (core.VolumeMorph) is not available in this build")
    symmetric = method == 'ARAP_SYMMETRIC'
    key = pair_key(names, src, tgt, faces, mode, symmetric, edge_length, getattr(core, "__version__", ""))
    info["key"] = key
    path = cache_path.replace("{key}", key)
    info["cache_file"] = path
    if use_cache:
        morph = _memory_get(key)
        if morph is not None:
            info["cached"] = True
            return morph, info
        if os.path.isfile(path):
            try:
                morph = volume_cls.load(path)
            except Exception as exc:  # stale or foreign file: recompute
                print(f"ARAP Morph: ignoring unreadable cache {path}: {exc}")
            else:
                info["cached"] = True
                _memory_put(key, morph)
                return morph, info
    kwargs = dict(mode=mode.lower(), symmetric=symmetric, progress=progress)
    if edge_length:
        kwargs["edge_length"] = edge_length
    try:
        morph = volume_cls(src, tgt, faces, **kwargs)
    except ValueError as exc:
        raise MorphError(f"Cannot morph these meshes: {exc}") from exc
    if use_cache:
        try:
            morph.save(path)
        except Exception as exc:  # a read-only cache folder must not break the bake
            print(f"ARAP Morph: could not save the precompute cache {path}: {exc}")
            info["cache_file"] = None
        _memory_put(key, morph)
    return morph, info


class ARAP_MORPH_OT_morph_meshes(MorphOperatorBase, bpy.types.Operator):
    """Morph the active mesh into the other selected mesh (same topology) as rigidly as possible, \
baking the animation on a new object"""

    bl_idname = "arap_morph.morph_meshes"
    bl_label = "Morph Meshes (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    mode: EnumProperty(
        name="Mode",
        description="Volume: morph the tetrahedralised interior; Surface: fast, no tetrahedralisation "
                    "(default: the add-on preference)",
        items=MODE_ITEMS,
        default='VOLUME',
        options={'SKIP_SAVE'},  # unset = the preference, also on the next run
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

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        morph_properties_draw(self, self.layout, mesh=True)

    def prepare(self, context) -> Job:
        if not self.properties.is_property_set("mode"):
            prefs = get_prefs(context)
            if prefs is not None:
                self.mode = prefs.default_mode
        src_obj, tgt_obj = resolve_pair(context, self.source, self.target, ('MESH',), "mesh")
        if self.space == 'WORLD':
            check_scale(src_obj, "source")
            check_scale(tgt_obj, "target")
        fs, fe = frame_range(self, context)
        job = Job(kind="mesh", src_name=src_obj.name, tgt_name=tgt_obj.name, method=self.method,
                  use_cache=self.use_precompute_cache, evaluated=self.use_evaluated, space=self.space)
        job.mode = self.mode
        if self.method != 'LINEAR' and job.mode == 'VOLUME' and not volume_mode_available():
            job.messages.append(('WARNING', "pytetwild (fTetWild) is not available on this platform: "
                                            "using Surface mode"))
            job.mode = 'SURFACE'
        depsgraph = context.evaluated_depsgraph_get()
        a = read_mesh_object(src_obj, depsgraph, evaluated=self.use_evaluated, space=self.space)
        b = read_mesh_object(tgt_obj, depsgraph, evaluated=self.use_evaluated, space=self.space)
        check_same_topology(a, b)
        job.source_co, job.target_co, job.faces = a.co, b.co, a.triangles
        job.n_vertices = len(a.co)
        # VolumeMorph takes the edge length relative to the bounding-box diagonal, like the UI
        job.edge_length = self.tet_detail if (job.mode == 'VOLUME' and self.tet_detail > 0) else None
        job.cache_path = precompute_cache_path(context, src_obj.name, tgt_obj.name, "{key}")
        job.to_local = np.linalg.inv(matrix_np(src_obj.matrix_world)) if self.space == 'WORLD' else None
        self.prepare_output(context, job, fs, fe, f"{src_obj.name}_ARAP_{tgt_obj.name}")
        import_core()  # fail early, in the main thread, when the numerics cannot load
        return job

    @staticmethod
    def compute(job, progress, is_cancelled):
        t0 = time.perf_counter()
        progress(0.02, "precomputing (tetrahedralisation, factorisation)")
        morph, info = build_mesh_morph(
            job.source_co, job.target_co, job.faces, method=job.method, mode=job.mode,
            edge_length=job.edge_length, names=(job.src_name, job.tgt_name), cache_path=job.cache_path,
            use_cache=job.use_cache, progress=lambda f=None, s=None, *a: progress(
                0.02 + 0.4 * f if isinstance(f, (int, float)) else None, s if isinstance(s, str) else None))
        info["precompute"] = time.perf_counter() - t0
        job.info = info
        report = getattr(morph, "report", None)
        for w in list(getattr(report, "warnings", None) or [])[:3]:
            job.messages.append(('WARNING', str(w)))
        if getattr(report, "inverted_target_tets", 0):
            hint = "; try a larger Tet Edge Length" if job.mode == 'VOLUME' else ""
            job.messages.append(('WARNING', f"{report.inverted_target_tets} target tetrahedra are "
                                            f"inverted{hint}"))
        MorphOperatorBase.compute_frames(job, morph, lambda f, s=None: progress(0.42 + 0.58 * f, s),
                                         is_cancelled)

    def finish(self, context, job) -> str:
        src_obj = bpy.data.objects.get(job.src_name)
        if src_obj is None:
            raise MorphError(f"The source '{job.src_name}' was removed during the morph")
        depsgraph = context.evaluated_depsgraph_get()
        new_obj = new_mesh_object_from(context, src_obj, evaluated=job.evaluated, depsgraph=depsgraph,
                                       name=job.new_name)
        job.new_obj = new_obj
        if len(new_obj.data.vertices) != job.n_vertices:
            raise MorphError("The source mesh changed during the morph (vertex count differs)")
        link_like(new_obj, src_obj, context)
        new_obj["arap_morph"] = {
            "source": job.src_name, "target": job.tgt_name, "method": job.method, "mode": job.mode,
            "t_min": self.t_min, "t_max": self.t_max, "frame_start": job.fs, "frame_end": job.fe,
            "space": job.space, "evaluated": job.evaluated,
            "cached": bool(job.info.get("cached")), "cache_file": job.info.get("cache_file") or "",
        }
        what = self.bake_into(new_obj, job)
        make_active(context, new_obj)
        return what + f"; {job.mode.lower()} mode"


classes = (ARAP_MORPH_OT_morph_meshes,)

register, unregister = bpy.utils.register_classes_factory(classes)
