"""The per-frame factor of the symmetric variant (paper §2.3).

Blending the optimisation problems of both directions makes the matrix of eq. 10 depend on t:
H(λ) = (1 − λ) H_P + λ H_Q with λ = t clipped to [0, 1], so every frame factors anew.  Only the
numbers change, never the pattern: :class:`BlendedFactor` puts both matrices' free blocks on the
union of their patterns once, so a frame's matrix is one blend of two data arrays, and with the
compiled supernodal factor (core.engine.supernodal) the fill-reducing ordering and the symbolic
analysis of the first frame serve every later one (numeric factorisation only).  Without compiled
kernels (or when they would have to be compiled first) each frame is factored anew: by SuperLU in
2D, reusing the first frame's elimination order, by SPDFactor's "auto" choice in 3D (SuperLU
there too reuses the order).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from . import jit
from .linear_solve import ONE_SOLVE_PLANAR, SUPERNODAL_UNCACHED_MIN, SPDFactor, available_backends
from .supernodal import SupernodalCholesky

__all__ = ["BlendedFactor", "blended_backend", "SUPERNODAL_KERNEL"]

#: the compiled function whose presence in the disk cache tells that the supernodal kernels load
#: without compiling (jit.cached)
SUPERNODAL_KERNEL = ("engine.supernodal_kernels", "multifrontal_part")


def blended_backend(n_unknowns, dim, solver="auto"):
    """The factorisation of the frames: ``solver`` unless "auto".  "auto" is "supernodal" when
    its compiled kernels are in the disk cache (compiling them costs ~14 s once; the add-on
    compiles them ahead with the other 2D kernels, core.planar.warm_up) or from
    SUPERNODAL_UNCACHED_MIN unknowns; else in 2D ONE_SOLVE_PLANAR, the cheapest fresh factor of a
    planar matrix, and in 3D SPDFactor's "auto".  Measured per frame (factor, solve, right-hand
    side; bench/bench_symmetric_frames.py): planar 1k / 30k unknowns 0.9 / 31 ms refactorised
    against 2.2 / 119 ms by SuperLU with a reused order; a twisted 5.3k-vertex tet box 21 ms
    against 77 ms by cholespy."""
    if solver != "auto":
        return solver
    fallback = ONE_SOLVE_PLANAR if dim == 2 else "auto"
    if not jit.available():
        return fallback
    if n_unknowns >= SUPERNODAL_UNCACHED_MIN or jit.cached(*SUPERNODAL_KERNEL):
        return "supernodal"
    return fallback


class BlendedFactor:
    """Factors of the free block of (1 − λ) H_P + λ H_Q for any λ in [0, 1].

    h_p, h_q: the (n, n) matrices of both directions; free_block: ReferenceSystem.free_block;
    coords: positions of the free unknowns (the supernodal ordering); backend: "supernodal"
    (refactorisations of the first frame's factor), "superlu" (its elimination order reused) or
    any other SPDFactor backend (a new factor per frame; see :func:`blended_backend`).  Both
    blocks are put on one symmetric pattern, the union of both and their transposes with stored
    zeros kept, and their values symmetrised, so every frame's matrix is stored alike (the
    refactorisation needs exactly the first frame's pattern, whatever entries vanish).  Calling
    it with λ returns an object with ``solve(b)``.  Thread-safe: every call returns a new factor.
    """

    def __init__(self, h_p, h_q, free_block, coords, backend="superlu"):
        if backend not in ("auto", *available_backends()):
            raise ValueError(f"factorisation backend {backend!r} is not available here: {available_backends()}")
        a, b = sp.coo_matrix(free_block(h_p)), sp.coo_matrix(free_block(h_q))
        rows = np.concatenate([a.row, a.col, b.row, b.col])
        cols = np.concatenate([a.col, a.row, b.col, b.row])
        union = sp.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=a.shape)  # duplicates summed
        union.sort_indices()
        self.shape = union.shape
        self._indptr, self._indices = union.indptr, union.indices
        self._keys = np.repeat(np.arange(self.shape[1], dtype=np.int64), np.diff(self._indptr)) * self.shape[0] \
            + self._indices
        self._data_p, self._data_q = self._on_union(a), self._on_union(b)
        self.backend = backend
        self._coords = coords
        self._first = None     # supernodal: the first frame's factor, whose analysis the next reuse
        self._ordering = None  # superlu: the first frame's elimination order

    def _on_union(self, m):
        """The symmetrised entries (m + m^T) / 2 of m at the positions of the union pattern (0 where
        it stores none)."""
        m = sp.coo_matrix(m)
        out = np.zeros(len(self._keys))
        for r, c in ((m.row, m.col), (m.col, m.row)):
            np.add.at(out, np.searchsorted(self._keys, c.astype(np.int64) * self.shape[0] + r), 0.5 * m.data)
        return out

    def matrix(self, lam):
        """The free block of (1 − λ) H_P + λ H_Q (CSC, the union pattern)."""
        data = (1.0 - lam) * self._data_p + lam * self._data_q
        return sp.csc_matrix((data, self._indices, self._indptr), shape=self.shape)

    def __call__(self, lam):
        m = self.matrix(lam)
        if self.backend == "supernodal":
            first = self._first
            if first is not None:
                return first.refactored(m)
            self._first = SupernodalCholesky(m, self._coords, as_stored=True)
            return self._first
        factor = SPDFactor(m, backend=self.backend, coords=self._coords, ordering=self._ordering)
        if factor.backend == "superlu" and self._ordering is None:
            self._ordering = factor.ordering  # every frame's matrix has the same pattern
        return factor
