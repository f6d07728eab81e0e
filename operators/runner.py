# SPDX-License-Identifier: GPL-3.0-or-later
"""The common skeleton of the morph operators: shared properties, and a three-step run

1. ``prepare(context) -> Job`` (main thread): resolve and validate the objects, read them into numpy;
2. ``compute(job, progress, is_cancelled)`` (no bpy: may run in a worker thread): the expensive
   precompute, the frames, and for point caches the .pc2 file itself;
3. ``finish(context, job) -> str`` (main thread): the new object and the baked animation.

``execute`` runs the three steps in a row (scripts, ``blender -b``, the redo panel). ``invoke`` from
the UI runs step 2 in a worker thread with a modal timer, so the interface keeps drawing, the status
bar shows progress, and Esc cancels (the result is discarded; the scene is untouched).
"""
from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from types import SimpleNamespace

import bpy
import numpy as np
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty

from . import bake
from .common import (
    METHOD_ITEMS,
    OUTPUT_ITEMS,
    SPACE_ITEMS,
    MorphCancelled,
    MorphError,
    Progress,
    cache_directory,
    cache_times,
    key_times,
    remove_object,
    safe_name,
)

FRAME_BLOCK = 32


class Job(SimpleNamespace):
    """Everything one morph run needs and produces; plain data only (thread-safe)."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.cancelled = False
        self.fraction = 0.0
        self.text = ""
        self.error = None          # MorphError / exception from the worker
        self.messages = []         # (level, text) reported at the end
        self.done = False
        self.info = {}
        self.written_files = []    # files to remove when the result is dropped
        self.lock = threading.Lock()


#: .pc2 files this add-on wrote in this session (normalised absolute paths). Such a file may be
#: written again once no Mesh Cache modifier uses it any more (e.g. after Undo or from the redo
#: panel); any other existing file is never overwritten.
_WRITTEN_CACHES: set[str] = set()


def _norm(path: str) -> str:
    return os.path.normcase(os.path.realpath(os.path.abspath(path)))


def referenced_caches() -> set[str]:
    """Normalised paths of the files that Mesh Cache modifiers in this .blend play."""
    out = set()
    for ob in bpy.data.objects:
        for mod in ob.modifiers:
            if mod.type == 'MESH_CACHE' and mod.filepath:
                out.add(_norm(bpy.path.abspath(mod.filepath, library=ob.library)))
    return out


def cache_file_is_free(path: str, referenced=None) -> bool:
    """True when writing ``path`` destroys nothing: it does not exist, or this session wrote it
    and nothing in the .blend plays it any more."""
    if not os.path.lexists(path):
        return True
    key = _norm(path)
    if key not in _WRITTEN_CACHES:
        return False
    return key not in (referenced_caches() if referenced is None else referenced)


def free_cache_path(folder: str, stem: str) -> str:
    """``folder/stem.pc2``, or ``stem_001.pc2``, ``stem_002.pc2``... when that file is taken."""
    referenced = referenced_caches()
    path = os.path.join(folder, f"{stem}.pc2")
    i = 1
    while not cache_file_is_free(path, referenced):
        path = os.path.join(folder, f"{stem}_{i:03d}.pc2")
        i += 1
    return path


def discard_written_files(job) -> None:
    """Remove the files a run wrote (its result is dropped: failure or cancel)."""
    for path in getattr(job, "written_files", ()):
        try:
            os.remove(path)
        except OSError:
            pass
        _WRITTEN_CACHES.discard(_norm(path))
    job.written_files = []


def unexpected_error_message(exc: BaseException) -> str:
    """The report for an exception that is not a MorphError (the traceback goes to the console)."""
    if isinstance(exc, MemoryError):
        return "ARAP Morph ran out of memory; try Surface mode, a larger Tet Edge Length or fewer frames"
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
    return f"ARAP Morph failed: {type(exc).__name__}{': ' + text if text else ''} (details in the console)"


def unique_object_name(base: str) -> str:
    if base not in bpy.data.objects:
        return base
    i = 1
    while f"{base}.{i:03d}" in bpy.data.objects:
        i += 1
    return f"{base}.{i:03d}"


def evaluate_blocks(morph, ts, progress=None, is_cancelled=None):
    """Yield (b, n, 3) blocks of morph frames for the t values ``ts`` (progress 0 → 1)."""
    k = len(ts)
    for i in range(0, k, FRAME_BLOCK):
        if is_cancelled is not None and is_cancelled():
            raise MorphCancelled()
        block = np.asarray(morph.frames(ts[i:i + FRAME_BLOCK]), dtype=np.float64)
        if not np.all(np.isfinite(block)):
            raise MorphError("The morph produced non-finite coordinates (degenerate input?)")
        if progress is not None:
            progress(min(i + FRAME_BLOCK, k) / k, f"frames {min(i + FRAME_BLOCK, k)}/{k}")
        yield block


def morph_properties_draw(op, layout, *, mesh=True):
    layout.use_property_split = True
    layout.use_property_decorate = False
    col = layout.column()
    col.prop(op, "source")
    col.prop(op, "target")
    col = layout.column()
    col.prop(op, "method")
    if mesh:
        col.prop(op, "mode")
        if op.mode == 'VOLUME':
            col.prop(op, "tet_detail")
        col.prop(op, "use_evaluated")
    col.prop(op, "space")
    col = layout.column(align=True)
    col.prop(op, "output")
    col.prop(op, "frame_start")
    col.prop(op, "frame_end")
    if op.output == 'SHAPE_KEYS':
        col.prop(op, "inbetweens")
    col = layout.column(align=True)
    col.prop(op, "t_min")
    col.prop(op, "t_max")


def cancel_job(job: Job) -> None:
    """Ask the worker to stop; the files of a run that already ended are removed at once."""
    with job.lock:
        job.cancelled = True
        if job.done:
            discard_written_files(job)


def start_worker(job: Job, compute) -> threading.Thread:
    """Run ``compute(job, progress, is_cancelled)`` in a daemon thread.

    Progress goes into ``job.fraction`` / ``job.text`` (read by the modal timer; no bpy here).
    Setting ``job.cancelled`` stops the work at its next progress step with MorphCancelled.
    ``job.done`` is set at the end, ``job.error`` holds what went wrong."""
    def progress(fraction=None, text=None):
        if fraction is not None:
            job.fraction = 0.85 * float(fraction)
        if text:
            job.text = text
        if job.cancelled:
            raise MorphCancelled()

    def worker():
        try:
            if job.cancelled:
                raise MorphCancelled()
            compute(job, progress, lambda: job.cancelled)
        except BaseException as exc:  # reported by the modal handler
            job.error = exc
            if not isinstance(exc, (MorphError, MorphCancelled)):
                job.traceback = traceback.format_exc()
        finally:
            with job.lock:
                job.done = True
                if job.cancelled:  # cancelled while the last step ran: drop what it wrote
                    discard_written_files(job)

    thread = threading.Thread(target=worker, name="arap_morph", daemon=True)
    thread.start()
    return thread


class MorphOperatorBase:
    """Properties (stable names for scripts) and the prepare/compute/finish run."""

    source: StringProperty(
        name="Source",
        description="Source object name (empty = the active object)",
        default="",
    )
    target: StringProperty(
        name="Target",
        description="Target object name (empty = the other selected object)",
        default="",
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
    method: EnumProperty(
        name="Method",
        description="Interpolation method",
        items=METHOD_ITEMS,
        default='ARAP',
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
    cache_path: StringProperty(
        name="Cache File",
        description=("Point cache file to write (empty = a new file next to the .blend, or in the "
                     "cache folder; an existing file is never overwritten)"),
        default="",
        subtype='FILE_PATH',
        options={'SKIP_SAVE'},
    )
    overwrite_cache: BoolProperty(
        name="Overwrite Cache File",
        description="Replace the Cache File when it already exists (off: report an error instead)",
        default=False,
        options={'SKIP_SAVE'},
    )
    use_precompute_cache: BoolProperty(
        name="Reuse Precompute",
        description="Reuse the cached tetrahedralisation/factorisation of this object pair",
        default=True,
        options={'SKIP_SAVE'},
    )

    # -- to implement ------------------------------------------------------------------------
    def prepare(self, context) -> Job:
        raise NotImplementedError

    @staticmethod
    def compute(job: Job, progress, is_cancelled) -> None:
        raise NotImplementedError

    def finish(self, context, job: Job) -> str:
        raise NotImplementedError

    # -- shared pieces for prepare / compute / finish ------------------------------------------
    def prepare_output(self, context, job: Job, fs: int, fe: int, base_name: str) -> None:
        """Frame times, object name and (point cache) file path of the run."""
        job.output = self.output
        job.fs, job.fe = fs, fe
        job.new_name = unique_object_name(base_name)
        if self.output == 'SHAPE_KEYS':
            job.ts, job.frames = key_times(self, fs, fe)
            job.cache_file = None
        else:
            job.ts, job.frames = cache_times(self, fs, fe)
            if self.cache_path:
                job.cache_file = os.path.abspath(bpy.path.abspath(self.cache_path))
                job.cache_note = ""
                if os.path.isdir(job.cache_file):
                    raise MorphError(f"Cache File '{job.cache_file}' is a folder; give a .pc2 file name")
                if not self.overwrite_cache and not cache_file_is_free(job.cache_file):
                    raise MorphError(f"Cache File '{job.cache_file}' already exists; choose another name "
                                     "or enable Overwrite Cache File")
            else:
                folder, next_to_blend = cache_directory(context)
                job.cache_file = free_cache_path(folder, safe_name(job.new_name))
                job.cache_note = "" if next_to_blend else \
                    (" (the .blend is unsaved, so it went to the cache folder;"
                     " save and re-bake to keep it next to the .blend)")

    @staticmethod
    def compute_frames(job: Job, morph, progress, is_cancelled) -> None:
        """Evaluate the morph at the job's t values: into job.coords, or straight into the .pc2."""
        inv = job.to_local

        def local(c):
            return c if inv is None else c @ inv[:3, :3].T + inv[:3, 3]
        if job.output == 'SHAPE_KEYS':
            job.coords = local(np.concatenate(list(evaluate_blocks(morph, job.ts, progress, is_cancelled))))
        else:
            from ..core.io import cache_formats
            try:
                bake.write_point_cache(job.cache_file,
                                       (local(b) for b in evaluate_blocks(morph, job.ts, progress, is_cancelled)),
                                       job.n_vertices, job.fs, cache_formats=cache_formats)
            except OSError as exc:
                reason = exc.strerror or str(exc)
                raise MorphError(f"Cannot write the point cache '{job.cache_file}': {reason}") from exc
            job.written_files = [job.cache_file]
            _WRITTEN_CACHES.add(_norm(job.cache_file))

    @staticmethod
    def bake_into(new_obj, job: Job, progress=None) -> str:
        if job.output == 'SHAPE_KEYS':
            bake.bake_shape_keys(new_obj, job.coords, job.ts, job.frames, progress=progress)
            return f"{len(job.ts)} shape keys over frames {job.fs}–{job.fe}"
        bake.add_mesh_cache_modifier(new_obj, job.cache_file, job.fs)
        return f"point cache of {len(job.ts)} frames written to {job.cache_file}{job.cache_note}"

    # -- running -----------------------------------------------------------------------------
    def _report_done(self, job, what, new_obj):
        for level, text in job.messages:
            self.report({level}, text)
        cached = " (precompute reused from cache)" if job.info.get("cached") else ""
        self.report({'INFO'}, f"'{new_obj.name}': {what}; precompute {job.info.get('precompute', 0.0):.2f} s"
                              f"{cached}, total {time.perf_counter() - job.t0:.2f} s")

    def _finish_safely(self, context, job):
        """finish() with rollback: on failure the new object is removed."""
        job.new_obj = None
        try:
            what = self.finish(context, job)
        except BaseException:
            if getattr(job, "new_obj", None) is not None:
                remove_object(job.new_obj)
            raise
        return what

    def _fail(self, job, exc) -> set:
        """Report a failure or cancel of the run; its files are removed, the scene is untouched."""
        if job is not None:
            discard_written_files(job)
        if isinstance(exc, MorphCancelled):
            self.report({'WARNING'}, "Morph cancelled; nothing was changed")
            return {'CANCELLED'}
        if job is not None:
            for level, text in job.messages:
                if level == 'WARNING':
                    self.report({level}, text)
        if isinstance(exc, MorphError):
            self.report({'ERROR'}, str(exc))
        else:
            tb = getattr(job, "traceback", None) if job is not None and exc is getattr(job, "error", None) \
                else None
            print(tb or "".join(traceback.format_exception(exc)), file=sys.stderr)
            self.report({'ERROR'}, unexpected_error_message(exc))
        return {'CANCELLED'}

    def execute(self, context):
        progress = Progress(context, self.bl_label)
        job = None
        try:
            job = self.prepare(context)
            job.t0 = time.perf_counter()
            self.compute(job, progress.scaled(0.0, 0.85), lambda: False)
            what = self._finish_safely(context, job)
        except Exception as exc:  # never a traceback for the user: a report and CANCELLED
            return self._fail(job, exc)
        finally:
            progress.end()
        self._report_done(job, what, job.new_obj)
        return {'FINISHED'}

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            job = self.prepare(context)
        except Exception as exc:
            return self._fail(None, exc)
        job.t0 = time.perf_counter()
        self._job = job
        self._progress = Progress(context, self.bl_label)

        self._thread = start_worker(job, self.compute)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def _stop(self, context):
        wm = context.window_manager
        if getattr(self, "_timer", None) is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        if getattr(self, "_progress", None) is not None:
            self._progress.end()
            self._progress = None

    def modal(self, context, event):
        job = self._job
        if event.type == 'ESC' and event.value == 'PRESS':
            cancel_job(job)  # the worker stops at its next progress step; its result is dropped
            self._stop(context)
            self.report({'WARNING'}, "Morph cancelled; nothing was changed")
            return {'CANCELLED'}
        if event.type != 'TIMER':
            return {'RUNNING_MODAL'}
        self._progress(job.fraction, job.text)
        if not job.done:
            return {'RUNNING_MODAL'}
        self._stop(context)
        if job.error is not None:
            return self._fail(job, job.error)
        try:
            what = self._finish_safely(context, job)
        except Exception as exc:
            return self._fail(job, exc)
        self._report_done(job, what, job.new_obj)
        return {'FINISHED'}

    def cancel(self, context):
        if getattr(self, "_job", None) is not None:
            cancel_job(self._job)
        self._stop(context)
