"""The supernodal Cholesky factor: same solutions as SuperLU, a fill-reducing ordering, clear
errors, and a solve that two threads can run at once."""
import threading

import numpy as np
import pytest
import scipy.sparse as sp

from core import ARAPInterpolator
from core.engine import jit
from core.engine.linear_solve import SPDFactor
from core.engine.primitives import bend, tetra_box, triangle_grid, twist
from core.engine.reference_system import ReferenceEnergy, ReferenceSystem
from core.volume.surface_tets import surface_tet_mesh

pytestmark = pytest.mark.skipif(not jit.available(), reason="numba is not installed")


def _system(p, t):
    """The free block of H (eq. 9) of a mesh and the free vertices' positions."""
    energy = ReferenceEnergy.from_shape(p, t)
    system = ReferenceSystem(energy, factor=False)
    return system.free_block(energy.h).tocsc(), p[system.free]


def _factor(h, coords=None):
    from core.engine.supernodal import SupernodalCholesky

    return SupernodalCholesky(h, coords)


def _cases():
    p2, t2 = triangle_grid(30, 12, 3.0, 1.2)
    p3, t3 = tetra_box(9, 4, 4, (3.0, 1.0, 1.0))
    rng = np.random.default_rng(4)
    a = sp.random(150, 150, density=0.03, random_state=5)
    blocks = sp.block_diag([a @ a.T + sp.eye(150) * 2.0, sp.eye(7) * 3.0]).tocsc()  # two parts and loose unknowns
    return {
        "triangles": _system(p2, t2),
        "tets": _system(p3, t3),
        "random, unconnected": (blocks, rng.normal(size=(157, 2))),
    }


@pytest.mark.parametrize("case", list(_cases()))
@pytest.mark.parametrize("use_coords", [True, False])
def test_solutions_equal_superlu_for_any_number_of_columns(case, use_coords):
    h, coords = _cases()[case]
    f = _factor(h, coords if use_coords else None)
    ref = SPDFactor(h, backend="superlu")
    rng = np.random.default_rng(0)
    for k in (1, 2, 3, 4, 6, 7):  # 4 and 6: two groups in one pass; 7: blocks of 3
        b = rng.normal(size=(h.shape[0], k))
        x = f.solve(b)
        np.testing.assert_allclose(x, ref.solve(b), rtol=0, atol=1e-10 * np.abs(x).max())
        assert np.abs(h @ x - b).max() < 1e-9 * np.abs(b).max()
    b = rng.normal(size=h.shape[0])
    assert f.solve(b).shape == b.shape and np.allclose(h @ f.solve(b), b)


def test_the_ordering_is_a_permutation_and_cuts_fill():
    """Nested dissection on a 2D grid stores far fewer entries than the natural (banded) order,
    and never fewer than the exact factor's non-zeros (relaxed supernodes only add zeros)."""
    h, coords = _system(*triangle_grid(80, 80))
    f = _factor(h, coords)
    n = h.shape[0]
    np.testing.assert_array_equal(np.sort(f.perm), np.arange(n))
    kernels = jit.kernels("engine.supernodal_kernels")

    def exact_entries(perm):
        a = sp.csc_matrix(h)
        a.eliminate_zeros()  # as the factor does (a grid's right triangles give zero weights)
        ptr, idx, _ = kernels.permute_symmetric(a.indptr.astype(np.int64), a.indices.astype(np.int64), a.data, perm)
        _, counts = kernels.elimination_tree(n, ptr, idx, True)
        return n + counts.sum()

    nested = exact_entries(f.perm)
    assert nested <= f.entries
    assert nested < 0.5 * exact_entries(np.arange(n))


def test_a_matrix_that_is_not_positive_definite_is_a_clear_error():
    from core.engine.supernodal import NotPositiveDefinite

    lap = sp.diags([np.full(49, -1.0), np.full(50, 2.0), np.full(49, -1.0)], [-1, 0, 1]).tolil()
    lap[0, 0] = lap[49, 49] = 1.0  # a path graph's Laplacian: singular
    with pytest.raises(NotPositiveDefinite, match="not positive definite"):
        _factor(lap.tocsc())
    with pytest.raises(NotPositiveDefinite):
        _factor(sp.diags([1.0, -2.0, 3.0]).tocsc())


def test_an_ill_conditioned_but_positive_definite_matrix_factors():
    """Condition number 4e8 (a path graph's Laplacian plus 1e-8 I): the pivot check is relative
    to each column's diagonal and leaves it alone; the solve is accurate."""
    lap = sp.diags([np.full(49, -1.0), np.full(50, 2.0), np.full(49, -1.0)], [-1, 0, 1]).tolil()
    lap[0, 0] = lap[49, 49] = 1.0
    h = (lap + 1e-8 * sp.identity(50)).tocsc()
    b = np.random.default_rng(3).normal(size=(50, 2))
    x = _factor(h).solve(b)
    assert np.abs(h @ x - b).max() < 1e-6 * np.abs(b).max()


@pytest.mark.parametrize("n", [1, 2, 40])
def test_small_and_dense_matrices(n):
    rng = np.random.default_rng(n)
    a = rng.normal(size=(n, n))
    h = a @ a.T + n * np.eye(n)
    b = rng.normal(size=(n, 3))
    np.testing.assert_allclose(h @ _factor(sp.csc_matrix(h)).solve(b), b, atol=1e-9)


def test_two_threads_solving_at_once_get_the_same_answers():
    h, coords = _cases()["tets"]
    f = _factor(h, coords)
    rng = np.random.default_rng(2)
    bs = [rng.normal(size=(h.shape[0], 3)) for _ in range(8)]
    alone = [f.solve(b) for b in bs]
    together = [None] * len(bs)

    def work(i):
        for j in range(i, len(bs), 2):
            together[j] = f.solve(bs[j])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for a, b in zip(alone, together):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("d", [2, 3])
def test_a_morph_on_the_supernodal_factor_equals_cholespy_and_keeps_its_endpoints(d):
    if d == 2:
        p, t = triangle_grid(40, 8, 4.0, 0.8)
        q = bend(p, 2.5)
    else:
        p, t = tetra_box(10, 3, 3, (4.0, 1.0, 1.0))
        q = bend(twist(p, 1.0), 1.5)
    fast = ARAPInterpolator(p, q, t, solver="supernodal", kernel="compiled")
    ref = ARAPInterpolator(p, q, t, solver="superlu", kernel="compiled")
    assert fast._system.factor.backend == "supernodal" and fast._system.factor.releases_gil
    ts = np.linspace(-0.25, 1.25, 11)
    diag = np.linalg.norm(np.ptp(np.vstack([p, q]), axis=0))
    np.testing.assert_allclose(fast.frames(ts), ref.frames(ts), rtol=0, atol=1e-10 * diag)
    np.testing.assert_allclose(fast(0.0), p, rtol=0, atol=1e-10 * diag)
    np.testing.assert_allclose(fast(1.0), q, rtol=0, atol=1e-10 * diag)


def test_frames_of_a_morph_equal_a_loop_every_way_also_with_cut_rows():
    from core.engine.frame_blocks import WAYS, FrameSchedule

    p, t = tetra_box(10, 3, 3, (4.0, 1.0, 1.0))
    q = bend(twist(p, 1.0), 1.5)
    m = ARAPInterpolator(p, q, t, solver="supernodal", kernel="compiled")
    ts = np.linspace(0.0, 1.0, 12)
    loop = np.array([m(x) for x in ts])
    for way in WAYS:  # as frames() may choose: e.g. whole frames or pairs two at a time
        m._schedule = FrameSchedule(True, choice=way)
        np.testing.assert_allclose(m.frames(ts), loop, rtol=0, atol=1e-13)
        np.testing.assert_allclose(m.frames(ts, rows=17), loop[:, :17], rtol=0, atol=1e-13)


def test_solves_loaded_from_a_disk_cache_keep_their_column_counts(tmp_path):
    """The 1-, 2- and 3-column substitutions are one closure compiled three times: a second
    process that loads them from the disk cache must get each one back, not another's machine
    code, and compile nothing (the cache gains no file)."""
    import subprocess
    import sys

    from datapaths import ROOT

    code = (
        "import numpy as np, scipy.sparse as sp\n"
        "from core.engine import jit\n"
        f"jit.configure({str(tmp_path)!r})\n"
        "from core.engine.supernodal import SupernodalCholesky\n"
        "a = sp.random(60, 60, density=0.1, random_state=1); a = (a @ a.T + sp.eye(60) * 3).tocsc()\n"
        "f = SupernodalCholesky(a)\n"
        "rng = np.random.default_rng(0)\n"
        "for k in (3, 1, 2):\n"
        "    b = rng.normal(size=(60, k))\n"
        "    print(np.abs(a @ f.solve(b) - b).max())\n"
    )
    files = []
    for _ in range(2):  # compiled into the cache, then loaded from it
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
        assert [float(v) < 1e-12 for v in res.stdout.split()] == [True] * 3, res.stdout
        files.append(sorted(p.name for p in tmp_path.rglob("*.nb[ci]")))
    assert any("forward" in name for name in files[0]) and any("back" in name for name in files[0])
    assert files[1] == files[0]


def test_the_factor_on_two_threads_equals_the_factor_on_one(monkeypatch):
    """Two independent subtrees factored at once, then their ancestors: the same L bit for bit,
    and the split really has two parts whose subtrees do not meet."""
    from core.engine import supernodal

    h, coords = _system(*tetra_box(14, 5, 5, (3.0, 1.0, 1.0)))
    monkeypatch.setattr(supernodal, "TWO_THREADS_WORK", float("inf"))
    one = _factor(h, coords)
    monkeypatch.setattr(supernodal, "TWO_THREADS_WORK", 0.0)
    two = _factor(h, coords)
    np.testing.assert_array_equal(one.lx, two.lx)
    kernels = jit.kernels("engine.supernodal_kernels")
    sizes = np.diff(two.rp)
    parents = np.array([-1] * (len(two.first) - 1))
    rp, rows = two.rp, two.rows
    for s in range(len(parents)):  # the parent supernode holds the first row below s's columns
        c = two.first[s + 1] - two.first[s]
        if sizes[s] > c:
            parents[s] = np.searchsorted(two.first, rows[rp[s] + c], side="right") - 1
    work = np.diff(two.first) * sizes.astype(float) ** 2
    a, b, top = kernels.two_parts(parents, work, supernodal.MAX_TOP)
    assert len(a) and len(b)
    np.testing.assert_array_equal(np.sort(np.concatenate([a, b, top])), np.arange(len(parents)))

    def ancestors(s):
        while parents[s] != -1:
            s = parents[s]
            yield s

    in_a, in_b = set(a.tolist()), set(b.tolist())
    for s in a:
        assert not in_b.intersection(ancestors(s))
    for s in b:
        assert not in_a.intersection(ancestors(s))
    assert max(work[a].sum(), work[b].sum()) <= 0.65 * (work[a].sum() + work[b].sum())


def test_a_non_positive_pivot_in_a_threaded_part_is_a_clear_error(monkeypatch):
    from core.engine import supernodal

    h, coords = _system(*tetra_box(14, 5, 5, (3.0, 1.0, 1.0)))
    h = h.tolil()
    h[3, 3] = -1.0
    monkeypatch.setattr(supernodal, "TWO_THREADS_WORK", 0.0)
    with pytest.raises(supernodal.NotPositiveDefinite, match="not positive definite"):
        _factor(h.tocsc(), coords)


def test_solves_on_two_threads_equal_solves_on_one(monkeypatch):
    from core.engine import supernodal

    h, coords = _system(*tetra_box(14, 5, 5, (3.0, 1.0, 1.0)))
    one = _factor(h, coords)
    monkeypatch.setattr(supernodal, "TWO_THREADS_SOLVE", 0)
    two = _factor(h, coords)
    assert one._parts is None and two._parts is not None
    rng = np.random.default_rng(5)
    for k in (1, 2, 3, 5, 4, 6):
        b = rng.normal(size=(h.shape[0], k))
        x = two.solve(b)
        np.testing.assert_allclose(x, one.solve(b), rtol=0, atol=1e-12 * np.abs(x).max())
        assert np.abs(h @ x - b).max() < 1e-9 * np.abs(b).max()
    # the first solves alternated one thread and two (both ran above), then one was chosen
    assert {two for two, _ in two._trials} == {False, True} and two._two_threads in (False, True)
    for choice in (False, True):
        two._two_threads = choice
        np.testing.assert_allclose(two.solve(b), one.solve(b), rtol=0, atol=1e-12 * np.abs(x).max())


def test_a_pattern_with_one_sided_entries_factors():
    """A condensed (Schur complement) matrix can hold an entry on one side of the diagonal whose
    mirror cancelled to an absent one: the factor treats the pattern as symmetric."""
    h, coords = _system(*triangle_grid(30, 12, 3.0, 1.2))
    n = h.shape[0]
    for i, j in ((0, n - 1), (n - 1, 0), (3, n // 2)):  # far apart: in different halves of the dissection
        one_sided = h.tolil()
        one_sided[i, j] = 1e-18
        one_sided = one_sided.tocsc()
        f = _factor(one_sided, coords)
        b = np.random.default_rng(1).normal(size=(n, 2))
        assert np.abs(one_sided @ f.solve(b) - b).max() < 1e-9 * np.abs(b).max()


def test_auto_picks_the_supernodal_factor_for_large_volumes_and_planar_meshes(monkeypatch):
    """Measured choice: supernodal for volumes and planar meshes, cholespy (when it is installed)
    for Surface mode's condensed surfaces."""
    from core.engine import linear_solve

    monkeypatch.setattr(linear_solve, "SUPERNODAL_MIN", 100)
    monkeypatch.setattr(jit, "worth_compiling", lambda size, threshold=None: True)
    p3, t3 = tetra_box(8, 5, 5)  # 200 vertices
    p2, t2 = triangle_grid(12, 12)
    volume = ReferenceSystem(ReferenceEnergy.from_shape(p3, t3), coords=p3)
    flat = ReferenceSystem(ReferenceEnergy.from_shape(p2, t2), coords=p2)
    s3 = np.column_stack([p2, np.zeros(len(p2))])
    ps, tets = surface_tet_mesh(s3, t2, None, 1.0, 0.1)
    surface = ReferenceSystem(ReferenceEnergy.from_shape(ps, tets), coords=ps)
    assert volume.factor.backend == "supernodal" and flat.factor.backend == "supernodal"
    assert surface.condensation is not None
    assert surface.factor.backend == ("cholesky" if "cholesky" in linear_solve.available_backends() else "supernodal")
    monkeypatch.setattr(linear_solve, "SUPERNODAL_MIN", 10**9)
    assert ReferenceSystem(ReferenceEnergy.from_shape(p3, t3)).factor.backend != "supernodal"


def test_solves_stay_on_one_thread_while_frames_are_overlapped(monkeypatch):
    from core.engine import supernodal
    from core.engine.core_use import second_core_busy, using_second_core

    h, coords = _system(*tetra_box(14, 5, 5, (3.0, 1.0, 1.0)))
    monkeypatch.setattr(supernodal, "TWO_THREADS_SOLVE", 0)
    f = _factor(h, coords)
    b = np.ones((h.shape[0], 3))
    with using_second_core():
        assert second_core_busy()
        for _ in range(supernodal.TRIALS):
            f.solve(b)
    assert not second_core_busy() and f._trials == []  # no two-thread trial ran meanwhile
    f.solve(b)
    assert len(f._trials) == 1
