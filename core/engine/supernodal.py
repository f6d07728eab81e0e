"""A supernodal sparse Cholesky factor of the matrix of eq. 9, compiled (numba), for large meshes.

The matrix H of the least-squares system (eqs. 9-10) is factored once as P H P^T = L L^T and every
frame is one forward and one back substitution (paper §2.2). Three steps:

1. **Ordering** (fill reduction): nested dissection -- halve the graph of H, by the vertices'
   coordinates when given (a mesh's reference positions; between two layers of a regular grid)
   or by breadth-first levels, order the halves first and the separator between them last,
   recursively down to single vertices. The elimination tree is then
   post-ordered, so that every subtree is a contiguous run of columns.
2. **Symbolic analysis**: the elimination tree and the column counts of L (row subtrees), the
   fundamental supernodes (runs of columns whose structures nest exactly) and their row structures.
3. **Numeric factorisation**, multifrontal: each supernode gathers its columns of H and its
   children's update matrices into a dense front and eliminates its columns in panels; the
   blocks of L are kept dense (no row index per entry).

Measured against cholespy (a simplicial factor with METIS ordering; bench/bench_factor.py): this
factors 2-2.4x faster at 25k-90k unknowns.  The ordering's fill matches METIS's (exact fill of L:
3.02M against 3.03M entries on 90k triangles, 12.15M against 12.0M on 48k tets); the relaxed
supernodes store about 15% explicit zeros on top.  One solve alone still takes 1.0-1.6x as long on
triangle meshes, whose supernodes are small (most have 5-16 columns: short dense kernels).
Unlike the other backends, its solve releases the GIL, so two frames can be solved at once on two
cores (core.engine.frame_blocks).
"""
import copy
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import scipy.sparse as sp

from . import jit
from .core_use import second_core_busy

#: the factorisation runs on two threads (two independent subtrees of the elimination tree, then
#: their ancestors) from this many multiply-adds of work; below, one thread
TWO_THREADS_WORK = 20e6
#: at most this many supernodes are moved above the split while looking for two balanced subtrees
MAX_TOP = 64
#: solves run their two independent parts on two threads from this many stored entries of L, if
#: the first TRIALS solves measured that to pay
TWO_THREADS_SOLVE = 2_000_000
TRIALS = 4
#: a pivot below this share of its column's diagonal entry in A means the matrix is singular to
#: working precision (rounding leaves a singular matrix's last pivots a few ulps either side of 0)
PIVOT_TOLERANCE = 1e-12

_pool = None
_pool_lock = threading.Lock()


def _second_thread():
    """The one worker thread that every two-thread solve shares (created on first use)."""
    global _pool
    with _pool_lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(1, thread_name_prefix="arap-solve")
        return _pool

__all__ = ["SupernodalCholesky", "NotPositiveDefinite"]


class NotPositiveDefinite(ValueError):
    """The matrix has a non-positive pivot: it is singular or indefinite."""


class SupernodalCholesky:
    """P A P^T = L L^T of a sparse symmetric positive definite matrix A (n, n) (both triangles given;
    factored as (A + A^T) / 2, so that an entry present on one side only still counts).

    coords: (n, d) positions of the unknowns (guides the ordering), or None.
    as_stored: the matrix (CSC, sorted indices, no duplicates) is symmetric, values and pattern,
    and its pattern is kept as it is stored, explicit zeros included (so that :meth:`refactored`
    takes any matrix stored the same way, e.g. every frame of a blend whose entries may vanish).
    Raises NotPositiveDefinite for a matrix that is not positive definite.
    """

    def __init__(self, matrix, coords=None, as_stored=False):
        k = jit.kernels("engine.supernodal_kernels")
        a = sp.csc_matrix(matrix, dtype=np.float64)
        if not as_stored:
            a = ((a + a.T) * 0.5).tocsc()  # a symmetric pattern (a Schur complement may have one-sided entries)
            a.sum_duplicates()
            a.eliminate_zeros()
        n = self.n = a.shape[0]
        coords = np.empty((n, 0)) if coords is None else np.ascontiguousarray(coords, dtype=np.float64)
        csc = a.indptr.astype(np.int64), a.indices.astype(np.int64), a.data
        #: the stored pattern (indptr, indices) of the matrix factored, for :meth:`refactored`
        self.pattern = csc[:2]
        perm = k.nested_dissection(*csc[:2], coords, k.LEAF)
        pattern = k.permute_symmetric(*csc, perm)[:2]
        parent, _ = k.elimination_tree(n, *pattern, False)
        self.perm = perm = np.ascontiguousarray(perm[k.postorder(parent)])
        ptr, idx, val = k.permute_symmetric(*csc, perm)
        parent, counts = k.elimination_tree(n, ptr, idx, True)
        self.first, sizes = k.relaxed_supernodes(k.fundamental_supernodes(parent, counts), parent, counts,
                                                  k.RELAX_COLUMNS, k.RELAX_ZEROS)
        rp, rows, head, nxt = k.supernode_structure(n, self.first, sizes, parent, ptr, idx)
        cols = np.diff(self.first)
        self.lp = np.concatenate([[0], np.cumsum(cols * (cols + 1) // 2 + (sizes - cols) * cols)])
        self._structure = (rp, rows, head, nxt, k.supernode_parents(head, nxt), cols * sizes.astype(np.float64) ** 2)
        self._numeric(k, ptr, idx, val, a.diagonal())
        self.rp, self.rows = rp, rows.astype(np.int32)
        self._passes = k.PASSES
        self._up = np.arange(len(self.first) - 1)      # every supernode, leaves first
        self._down = np.ascontiguousarray(self._up[::-1])
        self._parts = None  # the solve's split over two threads, if it pays
        self._two_threads, self._trials, self._trial_lock = None, [], threading.Lock()
        if self.entries >= TWO_THREADS_SOLVE:
            part_a, part_b, top = k.two_parts(k.supernode_parents(head, nxt), cols * sizes.astype(np.float64), MAX_TOP)
            if len(part_a):
                owner = np.zeros(len(cols), np.int64)
                owner[part_a], owner[part_b] = 1, 2
                owner = np.repeat(owner, cols)  # per column (unknown): 1, 2 or 0 (above both parts)
                self._parts = (part_a, part_b, top, owner, np.flatnonzero(owner == 0),
                               *(np.ascontiguousarray(part[::-1]) for part in (part_a, part_b, top)))

    def _numeric(self, k, ptr, idx, val, diagonal):
        """Step 3 into a new ``lx``: the blocks of L of the permuted matrix (ptr, idx, val)."""
        rp, rows, head, nxt, sparent, work = self._structure
        self.lx = np.empty(self.lp[-1])
        bad = self._factor(k, (self.n, self.first, rp, rows, head, nxt, ptr, idx, val, self.lp, self.lx), sparent, work)
        if bad < 0:
            bad = self._tiny_pivot(diagonal[self.perm])
        if bad >= 0:
            raise NotPositiveDefinite(
                f"the matrix is not positive definite (the pivot of unknown {int(self.perm[bad])} is not positive, "
                "or zero to working precision)")

    def has_pattern(self, matrix):
        """Is ``matrix`` (CSC) stored with exactly the pattern of the matrix factored here?"""
        return (matrix.shape == (self.n, self.n) and np.array_equal(matrix.indptr, self.pattern[0])
                and np.array_equal(matrix.indices, self.pattern[1]))

    def refactored(self, matrix):
        """The factor of another symmetric matrix stored with this one's :attr:`pattern`
        (:meth:`has_pattern`; e.g. the next frame of the symmetric variant, whose matrix blends two
        fixed ones): the ordering and the symbolic analysis are this factor's, only the numeric
        factorisation runs (a 1.5k-unknown planar matrix: about 0.8 ms against 3.1 for a new
        factor).  This factor is left as it is."""
        if not self.has_pattern(matrix):
            raise ValueError("refactored() needs a matrix with the pattern of the factored one")
        k = jit.kernels("engine.supernodal_kernels")
        new = copy.copy(self)
        new._two_threads, new._trials, new._trial_lock = None, [], threading.Lock()
        data = np.asarray(matrix.data, dtype=np.float64)
        new._numeric(k, *k.permute_symmetric(*self.pattern, data, self.perm), matrix.diagonal())
        return new

    def _tiny_pivot(self, diagonal):
        """The first column whose pivot L[j, j]^2 is below PIVOT_TOLERANCE times diagonal[j]
        (A's diagonal, permuted), or -1."""
        cols = np.diff(self.first)
        i = np.arange(self.n) - np.repeat(self.first[:-1], cols)  # column within its supernode
        where = np.repeat(self.lp[:-1], cols) + i * (i + 1) // 2 + i
        small = np.flatnonzero(self.lx[where] ** 2 <= PIVOT_TOLERANCE * diagonal)
        return int(small[0]) if len(small) else -1

    @staticmethod
    def _factor(k, args, sparent, work):
        """Run the multifrontal factorisation (kernels.multifrontal_part) into args' lx: two
        independent parts of the tree in two threads (the kernel releases the GIL), then the
        supernodes above them with the fronts the parts left. Returns the kernel's `bad`."""
        from numba import types
        from numba.typed import List

        def carry():
            return List.empty_list(types.float64[:, ::1])

        ns = len(sparent)
        at = np.full(ns, -1, np.int64)
        part_a, part_b, top = (np.empty(0, np.int64),) * 2 + (np.arange(ns),)
        if work.sum() >= TWO_THREADS_WORK:
            part_a, part_b, top = k.two_parts(sparent, work, MAX_TOP)
        fronts = carry()
        if len(part_a):
            with ThreadPoolExecutor(2, thread_name_prefix="arap-factor") as pool:
                done = list(pool.map(lambda part: k.multifrontal_part(part, *args, carry(), at), (part_a, part_b)))
            at = at.copy()
            for bad, left, ids in done:
                if bad >= 0:
                    return bad
                for front, s in zip(left, ids):
                    at[s] = len(fronts)
                    fronts.append(front)
        return k.multifrontal_part(top, *args, fronts, at)[0]

    def _solve_measured(self, b, out):
        """out = A^-1 b on one thread or two. Decided by measurement: the first TRIALS solves
        alternate one thread and two, and two threads stay only if their best is >= 10% faster
        (they lose when the other core is busy)."""
        with self._trial_lock:
            choice = self._two_threads
            two = choice if choice is not None else len(self._trials) % 2 == 1
        t0 = time.perf_counter()
        if two:
            self._solve_on_two_threads(b, out)
        else:
            self._solve_on_one_thread(b, out)
        if choice is None:
            with self._trial_lock:
                self._trials.append((two, time.perf_counter() - t0))
                if len(self._trials) >= TRIALS and self._two_threads is None:
                    best = {k: min(t for w, t in self._trials if w == k) for k in (False, True)}
                    self._two_threads = best[True] < 0.9 * best[False]

    def _solve_on_one_thread(self, b, out):
        """out = A^-1 b (n, G K): forward L y = P b, back L^T z = y, out = P^T z, the G groups of
        K columns in one pass over L."""
        k = _group_width(b.shape[1])
        forward, back = self._passes[k]
        blocks = self.first, self.rp, self.rows, self.lp, self.lx
        x = _grouped(b[self.perm], k)
        forward(self._up, *blocks, x, x, self.perm, -1)
        back(self._down, *blocks, x)
        out[self.perm] = x.transpose(1, 0, 2).reshape(self.n, -1)
        return out

    def _solve_on_two_threads(self, b, out):
        """out = A^-1 b (n, G K): the two parts' forward substitutions at once (each keeps its
        updates of the rows above both parts to itself), those rows, then back down."""
        k = _group_width(b.shape[1])
        forward, back = self._passes[k]
        part_a, part_b, top, owner, top_rows, down_a, down_b, down_top = self._parts
        blocks = self.first, self.rp, self.rows, self.lp, self.lx
        x = _grouped(b[self.perm], k)
        acc_a, acc_b = np.zeros_like(x), np.zeros_like(x)
        other = _second_thread().submit(forward, part_a, *blocks, x, acc_a, owner, 1)
        forward(part_b, *blocks, x, acc_b, owner, 2)
        other.result()
        x[:, top_rows] += acc_a[:, top_rows] + acc_b[:, top_rows]
        forward(top, *blocks, x, x, owner, -1)
        back(down_top, *blocks, x)
        other = _second_thread().submit(back, down_a, *blocks, x)
        back(down_b, *blocks, x)
        other.result()
        out[self.perm] = x.transpose(1, 0, 2).reshape(self.n, -1)
        return out

    @property
    def entries(self):
        """Stored entries of L (the lower trapezoids of the dense blocks)."""
        return len(self.lx)

    def solve(self, b, out=None):
        """x with A x = b for b (n,) or (n, k); into `out` ((n, k), C-contiguous) if given.

        The columns go through L in groups of 3 or 2 (the widest that divides k; else blocks of
        3), all groups in one pass: two frames of a 3D morph (k = 6) cost one pass over L, not
        two."""
        b = np.asarray(b, dtype=np.float64)
        cols = b if b.ndim == 2 else b[:, None]
        x = np.empty(cols.shape) if out is None else out
        k = cols.shape[1]
        step = k if _group_width(k) > 1 or k == 1 else 3
        for j in range(0, k, step):
            w = min(step, k - j)
            bj = np.ascontiguousarray(cols[:, j : j + w])
            xj = x if w == k else np.empty((self.n, w))
            one = self._parts is None or second_core_busy()  # overlapped frames have the other core
            (self._solve_on_one_thread if one else self._solve_measured)(bj, xj)
            if xj is not x:
                x[:, j : j + w] = xj
        return x if b.ndim == 2 or out is not None else x[:, 0]


def _group_width(k):
    """The columns per group for k right-hand-side columns: 3 or 2 if it divides k, else k
    itself when k < 3, else 1."""
    for width in (3, 2):
        if k % width == 0:
            return width
    return k if k < 3 else 1


def _grouped(x, k):
    """(n, G k) -> (G, n, k), C-contiguous: the layout of the compiled substitutions."""
    n = x.shape[0]
    return np.ascontiguousarray(x.reshape(n, -1, k).transpose(1, 0, 2))
