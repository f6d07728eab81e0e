"""The piece triangulations of a multi-island shape run side by side and give the same mesh."""
import threading
import time

import numpy as np
import pytest
from glyph_data import glyph_outlines

from core.planar import compatible_islands
from core.planar.mesh_measures import triangle_areas
from core.planar.piece_threads import MAX_THREADS, run_jobs, thread_count


def test_results_come_back_in_input_order_whatever_the_running_order():
    seen = []

    def job(x):
        time.sleep(0.01 * (5 - x))      # the first jobs finish last
        seen.append(x)
        return x * x

    assert run_jobs(job, [1, 2, 3, 4], sizes=[1, 2, 3, 4], threads=2) == [1, 4, 9, 16]
    assert sorted(seen) == [1, 2, 3, 4]


def test_jobs_run_in_several_threads_largest_first():
    names, started = set(), []

    def job(x):
        names.add(threading.current_thread().name)
        started.append(x)
        time.sleep(0.02)
        return x

    run_jobs(job, ["small", "big", "mid"], sizes=[1, 30, 10], threads=2)
    assert len(names) == 2 and set(started[:2]) == {"big", "mid"}


def test_the_first_failing_job_in_input_order_raises():
    def job(x):
        if x in (1, 3):
            time.sleep(0.05 if x == 1 else 0.0)      # job 3 fails first in time
            raise ValueError(f"piece {x} failed")
        return x

    with pytest.raises(ValueError, match="piece 1 failed"):
        run_jobs(job, [0, 1, 2, 3], sizes=[1, 1, 1, 1], threads=2)
    with pytest.raises(ValueError, match="piece 1 failed"):
        run_jobs(job, [0, 1, 2, 3], sizes=[1, 1, 1, 1], threads=1)


def test_thread_count():
    assert 1 <= thread_count() <= MAX_THREADS
    assert thread_count(3) == 3
    for bad in (0, -1, 1.5):
        with pytest.raises(ValueError, match="threads must be a whole number >= 1"):
            thread_count(bad)


@pytest.mark.parametrize("a,b", [("B", "8"), ("bad", "pod")])
def test_same_mesh_on_one_thread_and_on_two(a, b):
    one = compatible_islands(glyph_outlines(a, 4), glyph_outlines(b, 4), threads=1)
    two = compatible_islands(glyph_outlines(a, 4), glyph_outlines(b, 4), threads=2)
    assert len(one.islands) == len(two.islands) == (3 if a == "bad" else 1)
    for key in ("source_points", "target_points", "triangles"):
        assert np.array_equal(getattr(one, key), getattr(two, key)), key
    assert [i.vertices for i in one.islands] == [i.vertices for i in two.islands]


@pytest.mark.parametrize("flips, rebuilt, rounds", [
    ([[4, 2, 2], [4, 1, 0]], "other seed 2", 1),              # the second seed helps: no plain build
    ([[4, 2, 2], [4, 2, 2], [4, 1, 0]], "plain", 2),           # neither seed helps, the plain build does
])
def test_islands_that_flip_are_built_from_other_seeds_then_plainly(monkeypatch, flips, rebuilt, rounds):
    """Where every variant of the default morph flips, the flipping islands are built again from
    two other seeds side by side, then the plain way (Delaunay overlay), both without the joint
    refit, until the whole mesh flips none; a rebuild is kept where the mesh then flips fewer."""
    import core.planar.islands as islands

    seen = []
    real = islands.compatible_triangulation

    def spy(a, b, **kw):
        seen.append(kw["options"])
        return real(a, b, **kw)

    rebuilt_flips = iter(flips)
    monkeypatch.setattr(islands, "compatible_triangulation", spy)
    monkeypatch.setattr(islands, "flip_table", lambda meshes: np.array([[5, 3, 2]] * len(meshes)))
    monkeypatch.setattr(islands, "variant_flips", lambda S, G, T: np.array(next(rebuilt_flips)))
    r = compatible_islands(glyph_outlines("B", 4), glyph_outlines("8", 4), threads=2)
    first, seeded, plain = seen[:3], seen[3:9], seen[9:]      # "B" -> "8": one island, three pieces
    assert all(o.few_crossings is not None and o.seed == 0 for o in first)
    assert sorted(o.seed for o in seeded) == [1, 1, 1, 2, 2, 2]
    assert all(o.few_crossings is not None and not o.shape_refit for o in seeded)
    assert len(plain) == 3 * (rounds - 1)
    assert all(o.few_crossings is None and not o.shape_refit for o in plain)
    assert r.islands[0].stats["rebuilt"] == rebuilt
    assert (triangle_areas(r.source_points, r.triangles) > 0).all()
    assert (triangle_areas(r.target_points, r.triangles) > 0).all()


@pytest.mark.parametrize("threads", [1, 2])
def test_on_done_counts_finished_jobs_and_its_exception_drops_the_jobs_not_started(threads):
    ran, counts = [], []

    def job(x):
        time.sleep(0.3)                 # long against the caller's reaction to a finished job
        ran.append(x)
        return x

    assert run_jobs(job, list(range(5)), sizes=[1] * 5, threads=threads, on_done=counts.append) == list(range(5))
    assert sorted(counts) == counts and counts[-1] == 5 and len(counts) <= 5

    class Stop(Exception):
        pass

    def stop(k):
        raise Stop()

    ran.clear()
    with pytest.raises(Stop):
        run_jobs(job, list(range(8)), sizes=[1] * 8, threads=threads, on_done=stop)
    assert 1 <= len(ran) <= 2 * threads < 8       # the first jobs, and those started meanwhile


class Cancelled(Exception):
    pass


@pytest.mark.parametrize("threads", [1, 2])
def test_progress_reports_the_pieces_and_a_cancel_stops_the_triangulation(threads):
    seen = []
    r = compatible_islands(glyph_outlines("B", 4), glyph_outlines("8", 4), threads=threads,
                           progress=lambda f, text: seen.append((f, text)))
    fractions = [f for f, _ in seen]
    assert fractions == sorted(fractions) and fractions[0] == 0.0 and fractions[-1] == 1.0
    assert seen[0][1] == "triangulating 3 pieces" and "triangulated piece 3 of 3" in [t for _, t in seen]
    assert seen[-1][1] == f"{len(r.source_points)} vertices"

    def cancel(f, text):
        if text.startswith("triangulated piece 1"):
            raise Cancelled(text)

    with pytest.raises(Cancelled, match="piece 1 of 3"):
        compatible_islands(glyph_outlines("B", 4), glyph_outlines("8", 4), threads=threads, progress=cancel)
