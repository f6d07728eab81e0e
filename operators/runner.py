# SPDX-License-Identifier: GPL-3.0-or-later
"""The common skeleton of the morph operators: a three-step run with typed hand-overs

1. ``prepare(context) -> work`` (main thread): resolve and check the objects, read them into numpy.
   The work (:class:`MeshWork`, :class:`CurveWork`) is plain data: no bpy object in it.
2. ``compute(job, progress, is_cancelled) -> result`` (no bpy: may run in a worker thread): the
   expensive precompute, the frames, and for point caches the .pc2 file itself (:class:`BakeResult`).
3. ``finish(context, job) -> str`` (main thread): the new object and the baked animation.

``execute`` runs the three steps in a row (scripts, ``blender -b``, the redo panel). ``invoke`` from
the UI runs step 2 in a worker thread with a modal timer, so the interface keeps drawing, the status
bar shows progress, and Esc cancels (the result is discarded; the scene is untouched). A
:class:`Job` is what the two threads share: the work, the progress, and the outcome.
"""
from __future__ import annotations

import os
import sys
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable

import bpy
import numpy as np
from bpy.props import BoolProperty, StringProperty

from . import bake, cache_ownership, visibility
from .common import (
    Progress,
    ProgressCallback,
    cache_directory,
    check_inbetweens,
    check_t_range,
    import_core,
    remove_object,
    safe_name,
    scaled,
)
from .errors import MorphCancelled, MorphError
from .frame_blocks import BlockedFrames, frame_block
from .heap import release_free_memory
from .settings import MorphSettings

#: Share of the progress bar for compute(); finish() (writing keys into Blender) takes the rest.
COMPUTE_SHARE = 0.85


@dataclass
class OutputPlan:
    """What to bake and where, decided in prepare()."""

    output: str                          # 'SHAPE_KEYS' or 'POINT_CACHE'
    frame_start: int                     # the Morph control t is keyed t_min here ...
    frame_end: int                       # ... and t_max here
    t_min: float
    t_max: float
    new_name: str                        # name of the new object
    to_local: np.ndarray | None = None   # (4, 4) world -> the new object's local frame, or None
    inbetweens: int = 0                  # shape keys: 0 = automatic placement, else that many, evenly
    tolerance: float = 1e-3              # automatic placement: max deviation / bounding-box diagonal
    cache_file: str | None = None        # point cache: the .pc2 to write, one sample per frame
    cache_note: str = ""                 # said after the path in the report
    cache_id: str = ""                   # the run's id, in the file name and on the object (cache_ownership)

    @property
    def cache_ts(self) -> np.ndarray:
        """The point cache's samples: t evenly over the range, one per frame."""
        return np.linspace(self.t_min, self.t_max, self.frame_end - self.frame_start + 1)


@dataclass
class Work:
    """What prepare() hands to compute(): names and numbers only."""

    source_name: str
    target_name: str
    method: str
    space: str
    plan: OutputPlan
    messages: list[tuple[str, str]] = field(default_factory=list)  # (level, text) from prepare()


@dataclass
class PrecomputeInfo:
    seconds: float = 0.0
    cached: bool = False        # reused from the memory or the file cache
    cache_file: str | None = None


@dataclass
class BakeResult:
    """What compute() returns."""

    n_vertices: int
    ts: np.ndarray                       # (k,) t of the baked shapes (in-betweens or cache samples)
    coords: np.ndarray | None            # (k, n, 3) local coordinates (shape keys), None for a point cache
    deviation: float                     # measured max distance of the played-back blend from the exact
    measured: int                        # path / diagonal, and at how many t values it was measured
    precompute: PrecomputeInfo
    messages: list[tuple[str, str]] = field(default_factory=list)


@dataclass
class Job:
    """One run, shared by the main thread and the worker.

    The worker reads ``work`` and ``cancelled`` and writes ``fraction``/``text``, ``result``,
    ``error`` and ``written_files`` (each file as soon as it exists, so that a failed or cancelled
    run can remove it); ``done`` is set last."""

    work: Work | None = None
    fraction: float = 0.0
    text: str = ""
    cancelled: bool = False
    done: bool = False
    result: BakeResult | None = None
    error: BaseException | None = None
    traceback: str = ""
    written_files: list[str] = field(default_factory=list)
    t0: float = field(default_factory=time.perf_counter)
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    @property
    def messages(self) -> list[tuple[str, str]]:
        """(level, text) to report: from prepare(), then from compute()."""
        out = list(self.work.messages) if self.work is not None else []
        return out + (self.result.messages if self.result is not None else [])


Compute = Callable[[Job, ProgressCallback, Callable[[], bool]], BakeResult]


def discard_written_files(job: Job) -> None:
    """Remove the files a run wrote (its result is dropped: failure or cancel)."""
    for path in job.written_files:
        try:
            os.remove(path)
        except OSError:
            pass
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


def evaluate_blocks(morph, ts, progress: ProgressCallback, is_cancelled: Callable[[], bool]):
    """Yield (b, n, 3) blocks of morph frames for the t values ``ts`` (progress 0 → 1); the first
    block is one frame, the others as many as fit the memory budget (:mod:`.frame_blocks`)."""
    k, done, step = len(ts), 0, 1
    while done < k:
        if is_cancelled():
            raise MorphCancelled()
        block = np.asarray(morph.frames(ts[done:done + step]), dtype=np.float64)
        if not np.all(np.isfinite(block)):
            raise MorphError("The morph produced non-finite coordinates (degenerate input?)")
        done += len(block)
        step = frame_block(block.shape[1])
        progress(done / k, f"frames {done}/{k}")
        yield block


#: Automatic in-betweens: the path's bend estimated from this many evenly spaced t values (each an
#: evaluated frame), and at most this many shapes (each is a full copy of the mesh in the .blend).
AUTO_SAMPLES = 9
MAX_AUTO_INBETWEENS = 48


@dataclass
class Playback:
    """The baked shapes and how closely their playback follows the exact path."""

    ts: np.ndarray
    coords: np.ndarray | None
    deviation: float
    measured: int


#: Point cache: the deviation of its linear playback is measured at this many midpoints between samples.
MEASURED_CACHE_INTERVALS = 8


class KeptFrames:
    """The frames at given indices of a stream of (b, n, d) blocks, kept as they pass by (``keep``),
    then read as ``kept[indices]``."""

    def __init__(self, indices):
        self.wanted, self.frames, self.seen = set(int(i) for i in indices), {}, 0

    def keep(self, block: np.ndarray) -> np.ndarray:
        for j in range(len(block)):
            if self.seen + j in self.wanted:
                self.frames[self.seen + j] = block[j].copy()
        self.seen += len(block)
        return block

    def __getitem__(self, indices) -> np.ndarray:
        return np.stack([self.frames[int(i)] for i in np.atleast_1d(indices)])


def compute_output(job: Job, morph, n_vertices: int, diagonal: float, progress: ProgressCallback,
                   is_cancelled: Callable[[], bool]) -> Playback:
    """Evaluate the morph for the plan, in the new object's local frame.

    Shape keys: in-betweens placed automatically within the plan's tolerance (or evenly spaced),
    returned as a (k, n, 3) array. Point cache: one sample per frame streamed into the plan's .pc2.
    Either way the deviation of the played-back (piecewise-linear) blend from the exact path is
    measured."""
    core = import_core()
    plan = job.work.plan
    inv = plan.to_local
    release_free_memory()  # the precompute's temporaries: the frames need the room
    blocked = BlockedFrames(morph, n_vertices)  # the in-betweens and the check ask for many frames at once

    def local(c):
        return c if inv is None else c @ inv[:3, :3].T + inv[:3, 3]
    if plan.output == 'SHAPE_KEYS':
        try:
            if plan.inbetweens == 0:
                ib = core.place_inbetweens(blocked, plan.t_min, plan.t_max, tolerance=plan.tolerance,
                                           diagonal=diagonal, samples=AUTO_SAMPLES,
                                           max_keys=MAX_AUTO_INBETWEENS, progress=progress)
            else:
                ib = core.even_inbetweens(blocked, np.linspace(plan.t_min, plan.t_max, plan.inbetweens),
                                          diagonal=diagonal, progress=progress)
        except ValueError as exc:
            raise MorphError(f"The morph produced unusable coordinates ({exc}; degenerate input?)") from exc
        release_free_memory()  # the evaluated samples: writing the keys needs the room
        return Playback(ib.ts, local(np.asarray(ib.shapes, dtype=np.float64)), ib.deviation, ib.measured)
    ts = plan.cache_ts
    bake.check_room(plan.cache_file, len(ts), n_vertices)
    # the frames at the ends of the measured intervals are kept as they stream by (not evaluated again)
    pick = core.measured_intervals(len(ts), MEASURED_CACHE_INTERVALS)
    ends = KeptFrames(np.union1d(pick, pick + 1))
    blocks = (local(ends.keep(b)) for b in evaluate_blocks(morph, ts, scaled(progress, 0.0, 0.9), is_cancelled))
    try:
        bake.write_point_cache(plan.cache_file, blocks, n_vertices, plan.frame_start,
                               cache_formats=core.io.cache_formats)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise MorphError(f"Cannot write the point cache '{plan.cache_file}': {reason}") from exc
    job.written_files.append(plan.cache_file)
    release_free_memory()
    deviation, measured = core.measure_midpoints(blocked, ts, diagonal=diagonal, max_measured=MEASURED_CACHE_INTERVALS,
                                                 shapes=ends)
    progress(1.0, "measured the deviation")
    return Playback(ts, None, deviation, measured)


def playback_message(plan: OutputPlan, playback: Playback) -> tuple[str, str]:
    """The report line on how closely the bake follows the exact path."""
    what = (f"{len(playback.ts)} in-betweens" if plan.output == 'SHAPE_KEYS'
            else f"{len(playback.ts)} cached frames")
    text = (f"Played back from {what}, the morph stays within {100 * playback.deviation:.3g}% of the "
            f"bounding-box diagonal of the exact path (measured at {playback.measured} t values between them)")
    if plan.output == 'SHAPE_KEYS' and plan.inbetweens == 0 and playback.deviation > plan.tolerance:
        return ('WARNING', text + f"; that is above Max Deviation ({100 * plan.tolerance:g}%) with the most "
                                  f"in-betweens allowed ({MAX_AUTO_INBETWEENS}): use Point Cache or set In-betweens")
    return ('INFO', text)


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
        if op.mode in {'AUTO', 'VOLUME'}:
            col.prop(op, "tet_detail")
        col.prop(op, "use_evaluated")
    col.prop(op, "space")
    col = layout.column(align=True)
    col.prop(op, "output")
    col.prop(op, "frame_start")
    col.prop(op, "frame_end")
    if op.output == 'SHAPE_KEYS':
        col.prop(op, "inbetweens")
        if op.inbetweens == 0:
            col.prop(op, "max_deviation")
    col = layout.column(align=True)
    col.prop(op, "t_min")
    col.prop(op, "t_max")


def cancel_job(job: Job) -> None:
    """Ask the worker to stop; the files of a run that already ended are removed at once."""
    with job.lock:
        job.cancelled = True
        if job.done:
            discard_written_files(job)


def start_worker(job: Job, compute: Compute) -> threading.Thread:
    """Run ``job.result = compute(job, progress, is_cancelled)`` in a daemon thread.

    Progress goes into ``job.fraction`` / ``job.text`` (read by the modal timer; no bpy here).
    Setting ``job.cancelled`` stops the work at its next progress step with MorphCancelled.
    ``job.done`` is set at the end, ``job.error`` holds what went wrong."""
    def progress(fraction: float, message: str) -> None:
        job.fraction = COMPUTE_SHARE * float(fraction)
        if message:
            job.text = message
        if job.cancelled:
            raise MorphCancelled()

    def worker():
        try:
            if job.cancelled:
                raise MorphCancelled()
            job.result = compute(job, progress, lambda: job.cancelled)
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


class MorphRunner:
    """The prepare/compute/finish run of an operator, synchronous (execute) or with the compute step
    in a worker thread (invoke + modal timer)."""

    use_precompute_cache: BoolProperty(
        name="Reuse Precompute",
        description="Reuse the cached tetrahedralisation/factorisation of this pair of shapes",
        default=True,
        options={'SKIP_SAVE'},
    )

    # -- to implement ------------------------------------------------------------------------
    def prepare(self, context) -> Work:
        raise NotImplementedError

    @staticmethod
    def compute(job: Job, progress: ProgressCallback, is_cancelled: Callable[[], bool]) -> BakeResult:
        raise NotImplementedError

    def finish(self, context, job: Job) -> str:
        """Write the result into Blender; register how to undo each step with :meth:`on_rollback`.
        Returns the summary for the report."""
        raise NotImplementedError

    def result_name(self) -> str:
        """What the report names (the new or changed object)."""
        raise NotImplementedError

    def on_rollback(self, undo: Callable[[], None]) -> None:
        """``undo`` runs (last registered first) when finish() fails after this point."""
        self._rollback.append(undo)

    # -- running -----------------------------------------------------------------------------
    def _report_done(self, job: Job, what: str) -> None:
        for level, text in job.messages:
            self.report({level}, text)
        pre = job.result.precompute
        cached = " (precompute reused from cache)" if pre.cached else ""
        self.report({'INFO'}, f"'{self.result_name()}': {what}; precompute {pre.seconds:.2f} s"
                              f"{cached}, total {time.perf_counter() - job.t0:.2f} s")

    def _finish_safely(self, context, job: Job) -> str:
        """finish() with rollback: on failure what it did so far is undone."""
        self._rollback = []
        try:
            what = self.finish(context, job)
        except BaseException:
            for undo in reversed(self._rollback):
                undo()
            raise
        finally:
            self._rollback = []
        self.warn_if_hidden(context)
        return what

    def warn_if_hidden(self, context) -> None:
        """Report a result the user cannot see (the operators that make a new object check it)."""

    def _fail(self, job: Job | None, exc: BaseException) -> set:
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
            from_worker = job is not None and exc is job.error and job.traceback
            print(job.traceback if from_worker else "".join(traceback.format_exception(exc)), file=sys.stderr)
            self.report({'ERROR'}, unexpected_error_message(exc))
        return {'CANCELLED'}

    def execute(self, context):
        progress = Progress(context, self.bl_label)
        job = None
        try:
            job = Job(work=self.prepare(context))
            job.result = self.compute(job, scaled(progress, 0.0, COMPUTE_SHARE), lambda: False)
            what = self._finish_safely(context, job)
        except Exception as exc:  # never a traceback for the user: a report and CANCELLED
            return self._fail(job, exc)
        finally:
            progress.end()
        self._report_done(job, what)
        return {'FINISHED'}

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        try:
            job = Job(work=self.prepare(context))
        except Exception as exc:
            return self._fail(None, exc)
        self._job = job
        self._progress = Progress(context, self.bl_label)
        self._thread = start_worker(job, self.compute)
        wm = context.window_manager
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)
        return {'RUNNING_MODAL'}

    def _stop(self, context):
        wm = context.window_manager
        if getattr(self, "_timer", None) is not None:  # set by invoke() only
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
        self._report_done(job, what)
        return {'FINISHED'}

    def cancel(self, context):
        if getattr(self, "_job", None) is not None:  # set by invoke() only
            cancel_job(self._job)
        self._stop(context)


class MorphOperatorBase(MorphRunner, MorphSettings):
    """The operators that morph two objects into a new one: their properties (stable names for
    scripts) and the shared pieces of prepare and finish."""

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
    cache_id: StringProperty(
        name="Cache Id",
        description="Id of this bake in its point cache's file name (set by the run; kept for the redo panel)",
        default="",
        options={'HIDDEN', 'SKIP_SAVE'},
    )

    # -- shared pieces for prepare / finish ----------------------------------------------------
    def output_plan(self, context, fs: int, fe: int, base_name: str, to_local) -> OutputPlan:
        """Frames, t range, object name and (point cache) file path of the run."""
        check_t_range(self.t_min, self.t_max)
        new_name = unique_object_name(base_name)
        plan = OutputPlan(self.output, fs, fe, self.t_min, self.t_max, new_name, to_local)
        if self.output == 'SHAPE_KEYS':
            check_inbetweens(self.inbetweens)
            plan.inbetweens = self.inbetweens
            plan.tolerance = self.max_deviation / 100.0
            return plan
        if self.cache_path:
            plan.cache_file = os.path.abspath(bpy.path.abspath(self.cache_path))
            if os.path.isdir(plan.cache_file):
                raise MorphError(f"Cache File '{plan.cache_file}' is a folder; give a .pc2 file name")
            plan.cache_id = self.cache_id or cache_ownership.new_cache_id()
            if not self.overwrite_cache and not cache_ownership.may_write(plan.cache_file, plan.cache_id):
                raise MorphError(f"Cache File '{plan.cache_file}' already exists; choose another name "
                                 "or enable Overwrite Cache File")
        else:
            folder, next_to_blend = cache_directory(context)
            plan.cache_file, plan.cache_id = cache_ownership.owned_cache_path(folder, safe_name(new_name),
                                                                              self.cache_id)
            plan.cache_note = "" if next_to_blend else \
                (" (the .blend is unsaved, so it is in the cache folder for now;"
                 " saving the .blend moves it next to the .blend)")
        self.cache_id = plan.cache_id  # the redo panel repeats the run with its own file
        return plan

    @staticmethod
    def bake_into(new_obj, job: Job) -> str:
        """The baked shapes, and the Morph control t that plays them, on the new object."""
        plan, result = job.work.plan, job.result
        bake.add_morph_control(new_obj, plan.t_min, plan.t_max, plan.frame_start, plan.frame_end)
        t_range = f"t = {plan.t_min:g} to {plan.t_max:g} keyed over frames {plan.frame_start}–{plan.frame_end}"
        if plan.output == 'SHAPE_KEYS':
            bake.bake_shape_keys(new_obj, result.coords, result.ts)
            return f"{len(result.ts)} shape keys driven by t; {t_range}"
        bake.add_mesh_cache_modifier(new_obj, plan.cache_file, len(result.ts), plan.t_min, plan.t_max)
        cache_ownership.claim(new_obj, plan.cache_file, plan.cache_id)
        return (f"point cache of {len(result.ts)} frames written to {plan.cache_file}{plan.cache_note}, "
                f"played by t; {t_range}")

    def adopt(self, new_obj) -> None:
        """The object finish() creates: removed again when finish() fails."""
        self._new_obj = new_obj
        self.on_rollback(lambda: remove_object(new_obj))

    def result_name(self) -> str:
        return self._new_obj.name

    def warn_if_hidden(self, context) -> None:
        hidden = visibility.hidden_reason(context, self._new_obj)
        if hidden:
            self.report({'WARNING'}, hidden)
