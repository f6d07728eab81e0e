# SPDX-License-Identifier: GPL-3.0-or-later
"""Morph Meshes: ARAP interpolation between two meshes of identical topology (paper §3.2)."""
from __future__ import annotations

import os
import time
from dataclasses import dataclass

import bpy
import numpy as np

from . import precompute_cache
from .common import (
    check_tet_detail,
    frame_range,
    get_prefs,
    import_core,
    link_like,
    make_active,
    pair_key,
    precompute_directory,
    safe_name,
    scaled,
    volume_mode_available,
)
from .errors import MorphError
from .heap import release_free_memory
from .mesh_io import check_same_topology, matrix_np, new_mesh_object_from, read_mesh_object
from .mode_report import mode_messages, report_warnings
from .role_names import name_roles
from .runner import (
    BakeResult,
    Job,
    MorphOperatorBase,
    PrecomputeInfo,
    Work,
    compute_output,
    morph_properties_draw,
    playback_message,
)
from .selection import check_pair
from .settings import MeshSettings
from .viewport_shapes import cages_shown, modifier_label, plan_shown_pair, shown_depsgraph


@dataclass
class MeshWork(Work):
    """Two same-topology meshes read into numpy, and how to morph them."""

    mode: str = 'SURFACE'                # 'AUTO', 'VOLUME' or 'SURFACE'; compute() resolves 'AUTO'
    evaluated: bool = False
    use_cache: bool = True
    source_co: np.ndarray | None = None  # (n, 3) in the chosen space
    target_co: np.ndarray | None = None
    faces: np.ndarray | None = None      # (m, 3) triangles
    edge_length: float | None = None     # tet edge length relative to the diagonal (None = automatic)
    cache_path: str = ""                 # precompute .npz path template with "{key}"
    base_co: np.ndarray | None = None    # (n, 3) the morphed source mesh in its local frame (the result's basis)
    keep_modifiers: list[str] | None = None  # source modifiers the result keeps (None: all)
    result_from_evaluated: bool = False  # the result's mesh is the evaluated source (other topology)


def clear_caches():
    precompute_cache.clear_memory()


def precompute_cache_path(context, src_name, tgt_name, key) -> str:
    return os.path.join(precompute_directory(context),
                        f"{safe_name(src_name)}__{safe_name(tgt_name)}__{key}.npz")


def build_mesh_morph(src, tgt, faces, *, method, mode, edge_length, names, cache_path, progress,
                     use_cache=True, labels=None):
    """The morph (``.frames(ts)``) of two same-topology meshes; cached per object pair, in memory and
    as a VolumeMorph .npz at ``cache_path`` (a template with ``{key}``). No bpy: thread-safe.

    The cache key covers the names, both meshes, the options and ``core.__version__``, so a cache
    written by another version of the numerics is never reused. Returns (morph, PrecomputeInfo).
    ``labels``: how messages name the two shapes after the role word (default: the quoted ``names``;
    see :func:`.role_names.name_roles`).
    """
    core = import_core()
    info = PrecomputeInfo()
    if method == 'LINEAR':
        return core.LinearBlend(src, tgt), info
    symmetric = method == 'ARAP_SYMMETRIC'
    key = pair_key(names, src, tgt, faces, mode, symmetric, edge_length, core.__version__)
    path = cache_path.replace("{key}", key)
    info.cache_file = path
    if use_cache:
        morph = precompute_cache.memory_get(key)
        if morph is not None:
            info.cached = True
            return morph, info
        precompute_cache.make_room(len(src), len(faces))
        if os.path.isfile(path):
            try:
                morph = core.VolumeMorph.load(path)
            except Exception as exc:  # stale or foreign file: recompute
                print(f"ARAP Morph: ignoring unreadable cache {path}: {exc}")
            else:
                info.cached = True
                precompute_cache.touch(path)
                precompute_cache.memory_put(key, morph)
                return morph, info
    def progress_and_trim(fraction, message):  # between the precompute's steps: free their temporaries
        release_free_memory()
        progress(fraction, message)
    try:
        morph = core.VolumeMorph(src, tgt, faces, mode=mode.lower(), symmetric=symmetric,
                                 progress=progress_and_trim, edge_length=edge_length)
    except ValueError as exc:
        labels = labels or (f"'{names[0]}'", f"'{names[1]}'")
        raise MorphError(f"Cannot morph {labels[0]} into {labels[1]}: {name_roles(str(exc), *labels)}") from exc
    if use_cache:
        try:
            morph.save(path)
            precompute_cache.prune_disk(os.path.dirname(path), keep=path)
        except Exception as exc:  # a read-only cache folder must not break the bake
            print(f"ARAP Morph: could not save the precompute cache {path}: {exc}")
            info.cache_file = None
        precompute_cache.memory_put(key, morph)
    else:
        info.cache_file = None
    return morph, info


class ARAP_MORPH_OT_morph_meshes(MorphOperatorBase, MeshSettings, bpy.types.Operator):
    """Morph the active mesh into the other selected mesh (same topology) as rigidly as possible, \
baking the animation on a new object"""

    bl_idname = "arap_morph.morph_meshes"
    bl_label = "Morph Meshes (ARAP)"
    bl_options = {'REGISTER', 'UNDO'}

    @classmethod
    def poll(cls, context):
        return context.mode == 'OBJECT'

    def draw(self, context):
        morph_properties_draw(self, self.layout, mesh=True)

    def resolved_mode(self, context) -> str:
        """The Mode setting, 'DEFAULT' replaced by the preference (shown so in the redo panel)."""
        if self.mode == 'DEFAULT':
            prefs = get_prefs(context)
            self.mode = prefs.default_mode if prefs is not None else 'AUTO'
        return self.mode

    def prepare(self, context) -> MeshWork:
        mode = self.resolved_mode(context)
        check_tet_detail(self.tet_detail)
        precompute_cache.apply_preferences(get_prefs(context))
        src_obj, tgt_obj = check_pair(context, 'MESH', space=self.space, source_name=self.source,
                                      target_name=self.target, evaluated=self.use_evaluated).require()
        fs, fe = frame_range(self, context)
        messages = []
        if self.method != 'LINEAR' and mode == 'VOLUME' and not volume_mode_available():
            messages.append(('WARNING', "pytetwild (fTetWild) is not available on this platform: "
                                        "using Surface mode"))
            mode = 'SURFACE'
        if self.use_evaluated:
            shown = plan_shown_pair(src_obj, tgt_obj, context.evaluated_depsgraph_get(), self.space)
            with cages_shown(shown, src_obj, tgt_obj):
                depsgraph = shown_depsgraph(context)
                a = read_mesh_object(src_obj, depsgraph, evaluated=True, space=self.space)
                b = read_mesh_object(tgt_obj, depsgraph, evaluated=True, space=self.space)
            if shown.on_cage:
                shown_depsgraph(context)  # the tails are back on: show them again
                labels = ", ".join(modifier_label(src_obj.modifiers[n]) for n in shown.keep_modifiers)
                messages.append(('INFO', f"The morph ran on the cages; the result keeps the source's {labels}"))
            keep, from_evaluated = shown.keep_modifiers, not shown.result_is_base_topology
        else:
            depsgraph = context.evaluated_depsgraph_get()
            a = read_mesh_object(src_obj, depsgraph, evaluated=False, space=self.space)
            b = read_mesh_object(tgt_obj, depsgraph, evaluated=False, space=self.space)
            keep, from_evaluated = None, False
        check_same_topology(a, b)
        to_local = np.linalg.inv(matrix_np(src_obj.matrix_world)) if self.space == 'WORLD' else None
        plan = self.output_plan(context, fs, fe, f"{src_obj.name}_ARAP_{tgt_obj.name}", to_local)
        import_core()  # fail early, in the main thread, when the numerics cannot load
        return MeshWork(
            source_name=src_obj.name, target_name=tgt_obj.name, method=self.method, space=self.space,
            plan=plan, messages=messages, mode=mode, evaluated=self.use_evaluated,
            use_cache=self.use_precompute_cache, source_co=a.co, target_co=b.co, faces=a.triangles,
            # VolumeMorph takes the edge length relative to the bounding-box diagonal, like the UI
            edge_length=self.tet_detail if (mode in {'AUTO', 'VOLUME'} and self.tet_detail > 0) else None,
            cache_path=precompute_cache_path(context, src_obj.name, tgt_obj.name, "{key}"),
            base_co=a.local_co, keep_modifiers=keep, result_from_evaluated=from_evaluated)

    @staticmethod
    def compute(job: Job, progress, is_cancelled) -> BakeResult:
        work: MeshWork = job.work
        t0 = time.perf_counter()
        progress(0.02, "precomputing (tetrahedralisation, factorisation)")
        morph, info = build_mesh_morph(
            work.source_co, work.target_co, work.faces, method=work.method, mode=work.mode,
            edge_length=work.edge_length, names=(work.source_name, work.target_name), cache_path=work.cache_path,
            use_cache=work.use_cache, progress=scaled(progress, 0.02, 0.4))
        info.seconds = time.perf_counter() - t0
        messages = mode_messages(work, morph)
        messages += report_warnings(morph.report, f"'{work.source_name}'", f"'{work.target_name}'", work.mode)
        n = len(work.source_co)
        diagonal = float(np.linalg.norm(np.ptp(work.source_co, axis=0)))
        playback = compute_output(job, morph, n, diagonal, scaled(progress, 0.42, 0.58), is_cancelled)
        messages.append(playback_message(work.plan, playback))
        return BakeResult(n_vertices=n, ts=playback.ts, coords=playback.coords, deviation=playback.deviation,
                          measured=playback.measured, precompute=info, messages=messages)

    def finish(self, context, job: Job) -> str:
        work: MeshWork = job.work
        src_obj = bpy.data.objects.get(work.source_name)
        if src_obj is None:
            raise MorphError(f"The source '{work.source_name}' was removed during the morph")
        depsgraph = context.evaluated_depsgraph_get()
        new_obj = new_mesh_object_from(src_obj, name=work.plan.new_name, base_co=work.base_co,
                                       keep_modifiers=work.keep_modifiers, from_evaluated=work.result_from_evaluated,
                                       depsgraph=depsgraph)
        self.adopt(new_obj)
        if len(new_obj.data.vertices) != job.result.n_vertices:
            raise MorphError("The source mesh changed during the morph (vertex count differs)")
        link_like(new_obj, src_obj, context)
        plan, pre = work.plan, job.result.precompute
        new_obj["arap_morph"] = {
            "source": work.source_name, "target": work.target_name, "method": work.method, "mode": work.mode,
            "t_min": self.t_min, "t_max": self.t_max, "frame_start": plan.frame_start,
            "frame_end": plan.frame_end, "space": work.space, "evaluated": work.evaluated,
            "cached": pre.cached, "cache_file": pre.cache_file or "",
            "inbetweens": len(job.result.ts), "max_deviation": job.result.deviation,
        }
        what = self.bake_into(new_obj, job)
        make_active(context, new_obj)
        return what + f"; {work.mode.lower()} mode"


classes = (ARAP_MORPH_OT_morph_meshes,)

register, _unregister_classes = bpy.utils.register_classes_factory(classes)


def unregister():
    _unregister_classes()
    clear_caches()
