"""Factor-once sparse solver for the symmetric positive definite systems of eq. 10.

Three backends, same results (to round-off):

* ``"supernodal"`` -- the compiled supernodal Cholesky factor (core.engine.supernodal; needs
  numba): nested-dissection ordering and dense supernode blocks, on two threads; factors 1.5-2.6x
  faster than cholespy at 25k-90k unknowns, solves at up to 1.6x its time, with the GIL released.
  "auto" uses it for volumes and planar meshes from SUPERNODAL_MIN unknowns (see there).
* ``"cholesky"`` -- cholespy's sparse Cholesky (BSD, a wheel on PyPI), used when it
  is installed: about half the memory of an LU factor and 2-3x faster back-substitution.
* ``"superlu"`` -- SciPy's SuperLU with a symmetric ordering (minimum degree on
  A^T + A) and diagonal pivoting. On 3D tetrahedral Laplacians this is orders of
  magnitude faster than SciPy's default COLAMD column ordering (1.4 s vs 139 s
  measured on ~50k vertices). Always available.
"""
import atexit
import weakref

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import jit

__all__ = ["SPDFactor", "available_backends", "SUPERNODAL_MIN"]

#: from this many unknowns "auto" prefers the supernodal factor, when its compiled kernels are
#: cached on disk, for volumes and planar meshes. Measured (bench_core, idle): 48k tets set-up
#: 1.12 s against cholespy's 2.95, frames() 23.7 against 22.2 ms; 90k triangles set-up 0.46
#: against 0.71 s, frames() 8.5 against 8.8 ms. Not for Surface mode's condensed surfaces: a
#: 126k-vertex Surface bake through the operator took 7.0 s against cholespy's 5.2 s.
SUPERNODAL_MIN = 20_000
#: without a disk cache, compiling the supernodal kernels costs ~10 s once per process: "auto"
#: then prefers it only from this many unknowns
SUPERNODAL_UNCACHED_MIN = 150_000

try:  # optional speed-up
    from cholespy import CholeskySolverD, MatrixType
except ImportError:  # pragma: no cover - depends on the environment
    CholeskySolverD = None


# Factors still alive when Python exits (e.g. in a precompute cache) would make cholespy's
# bindings print "nanobind: leaked instances" warnings; drop them before interpreter teardown.
_LIVE_CHOLESKY = weakref.WeakSet()


@atexit.register
def _release_cholesky_factors():
    for factor in list(_LIVE_CHOLESKY):
        factor._chol = None


def available_backends():
    """Names of the usable factorisation backends."""
    return (["supernodal"] if jit.available() else []) + (["cholesky"] if CholeskySolverD is not None else []) + [
        "superlu"]


#: a fresh factor and one solve of planar ARAP matrices (the symmetric variant factors once per
#: frame), best of 5-15, ms: 1k unknowns cholespy 3.2, SuperLU 1.9, supernodal 2.8; 3k 11.8 / 6.4 /
#: 9.2; 10k 49 / 27 / 33; 30k 188 / 126 / 154: the frames' backend without a cached supernodal
#: refactorisation (core.engine.blended_factor)
ONE_SOLVE_PLANAR = "superlu"


def _auto_backend(n, surface):
    compiled = n >= SUPERNODAL_MIN and jit.worth_compiling(n, SUPERNODAL_UNCACHED_MIN)
    if compiled and (not surface or CholeskySolverD is None):
        return "supernodal"
    return "cholesky" if CholeskySolverD is not None else "superlu"


class SPDFactor:
    """Factorisation of a sparse SPD matrix, reused for any number of right-hand sides.

    solve(b) accepts (n,) or (n, k) and solves all k columns in one call
    (the x, y(, z) coordinates share the matrix, paper §2.2).
    backend: "auto" (default: supernodal for large volumes and planar meshes, or for any large
    matrix when cholespy is missing, if compiled kernels pay -- see SUPERNODAL_MIN; else cholesky
    if available, else superlu), "supernodal", "cholesky" or "superlu".
    coords: (n, d) positions of the unknowns, which guide the supernodal ordering.
    surface: the matrix is a Surface-mode surface's (condensed), for which "auto" keeps cholespy.
    ordering: SuperLU only: the elimination order of an earlier factor of a matrix with the same
    pattern (its ``ordering``), which then skips the minimum-degree ordering (the symmetric
    variant's frames: a 2.3k-unknown planar matrix factors in 1.56 ms instead of 2.33, the same
    fill).
    """

    def __init__(self, matrix, backend="auto", coords=None, surface=False, ordering=None):
        if backend == "auto":
            backend = _auto_backend(matrix.shape[0], surface)
        if backend not in available_backends():
            raise ValueError(f"factorisation backend {backend!r} is not available here: {available_backends()}")
        self.backend = backend
        self.shape = matrix.shape
        matrix = sp.csc_matrix(matrix)
        # stored zeros (e.g. zero cotangent weights) would only add fill; the supernodal factor's
        # symmetrisation drops them itself
        if backend != "supernodal" and not np.all(matrix.data):
            matrix = matrix.copy()  # the caller's matrix stays as it is
            matrix.eliminate_zeros()
        if backend == "supernodal":
            from .supernodal import SupernodalCholesky

            self._snode = SupernodalCholesky(matrix, coords)
        elif backend == "cholesky":
            coo = sp.coo_matrix(matrix)
            self._chol = CholeskySolverD(
                self.shape[0], coo.row.astype(np.int32), coo.col.astype(np.int32),
                coo.data.astype(np.float64), MatrixType.COO,
            )
            _LIVE_CHOLESKY.add(self)
        else:
            self._order = ordering
            if ordering is not None:
                matrix = sp.csc_matrix(matrix[ordering][:, ordering])
            self._lu = spla.splu(
                sp.csc_matrix(matrix),
                permc_spec="MMD_AT_PLUS_A" if ordering is None else "NATURAL",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
            #: the elimination order (unknowns in the order eliminated), for `ordering` of the next
            self.ordering = np.argsort(self._lu.perm_c) if ordering is None else ordering

    @property
    def preferred_columns(self):
        """Right-hand-side columns per solve() call that amortise best (measured: SuperLU's
        multi-column solve is slower than column blocks of 3; cholespy gains up to ~24)."""
        return {"cholesky": 24, "supernodal": 3}.get(self.backend, 3)

    @property
    def releases_gil(self):
        """Does solve() release the GIL (so that two threads can solve at once)?"""
        return self.backend == "supernodal"

    def solve(self, b, out=None):
        """x with A x = b for b (n,) or (n, k); into `out` ((n, k), C-contiguous) if given."""
        if self.backend == "supernodal":
            return self._snode.solve(b, out)
        b = np.asarray(b, dtype=np.float64)
        if self.backend == "superlu":
            if self._order is None:
                x = self._lu.solve(b)
            else:
                x = np.empty_like(b)
                x[self._order] = self._lu.solve(b[self._order])
            if out is None:
                return x
            out[...] = x.reshape(out.shape)
            return out
        rhs = np.ascontiguousarray(b if b.ndim == 2 else b[:, None])
        x = np.empty_like(rhs) if out is None else out
        self._chol.solve(rhs, x)
        return x if b.ndim == 2 or out is not None else x[:, 0]
