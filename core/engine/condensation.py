"""Static condensation: unknowns that belong to one simplex only are eliminated before factoring.

Beyond the paper. Surface mode (core.volume.surface_tets) gives every triangle an apex vertex
that lies in that triangle's tetrahedron only; it is an unknown of eq. 8 like any other, but its
row of H (eq. 9) couples it to its own simplex alone. Split the free unknowns into kept ones k
and such private ones c, at most one per simplex: H_cc is then diagonal (D), and

    [H_kk  H_kc] [x_k]   [b_k]        S x_k = b_k - H_kc D^-1 b_c,   S = H_kk - H_kc D^-1 H_ck,
    [H_ck  D   ] [x_c] = [b_c]   <=>  x_c = D^-1 (b_c - H_ck x_k).

S is the Schur complement (symmetric positive definite like H) with the sparsity of H_kk: the
surface mesh's own pattern, a third of the unknowns of the apex system. Factoring S instead of
H is exact (the same x to round-off) and, measured on the horse, 4x faster to factor and 2x
faster to back-substitute. The two extra steps per frame are one pass over the private unknowns
each (compiled, core.engine.condensation_kernels, or a sparse product).
"""
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from . import jit

__all__ = ["Condensation", "MIN_SHARE"]

#: condense only when at least this share of the free unknowns is private to one simplex
#: (below it the factor barely shrinks and the two extra passes are not worth it)
MIN_SHARE = 0.1


def _index(positions, count):
    """A slice when positions are 0..count-1 in order (a view, no gather), else the array."""
    return slice(0, count) if np.array_equal(positions, np.arange(count)) else positions


@dataclass
class Condensation:
    """The split of the free unknowns into kept (factored) and condensed (eliminated) ones.

    kept, condensed: positions among the free unknowns (slices when contiguous);
    inv_diag: 1 / D (nc,); coupling: D^-1 H_ck as CSR (nc, nk) -- row a lists the kept
    unknowns of a's simplex; coupling_t: its transpose H_kc D^-1 as CSR (nk, nc).
    """

    kept: object
    condensed: object
    inv_diag: np.ndarray
    coupling: sp.csr_matrix
    coupling_t: sp.csr_matrix
    compiled: bool

    @classmethod
    def find(cls, h_free, simplices, free_positions, n):
        """The condensation of the free block h_free (CSC) of H, or None when too few unknowns qualify.

        simplices: (m, d+1) vertex indices; free_positions: (n,) position of each vertex among the
        free unknowns (-1 for pinned vertices).
        """
        degree = np.bincount(simplices.ravel(), minlength=n)
        private = (degree[simplices] == 1) & (free_positions[simplices] >= 0)
        # at most one per simplex, so that D stays diagonal: the last (Surface mode's apex)
        private &= np.cumsum(private[:, ::-1], axis=1)[:, ::-1] == 1
        condensed = np.sort(free_positions[simplices[private]])
        nf = h_free.shape[0]
        if len(condensed) < max(1, MIN_SHARE * nf):
            return None
        mask = np.ones(nf, bool)
        mask[condensed] = False
        kept = np.flatnonzero(mask)
        inv_diag = 1.0 / h_free.diagonal()[condensed]
        h_kc = h_free[kept][:, condensed]
        coupling = (sp.diags(inv_diag) @ h_kc.T).tocsr()
        coupling.sort_indices()
        kept_index = _index(kept, len(kept))
        # condensed unknowns are a suffix when kept is the prefix
        condensed_index = slice(len(kept), nf) if isinstance(kept_index, slice) else condensed
        compiled = jit.worth_compiling(len(condensed))
        result = cls(kept_index, condensed_index, inv_diag, coupling, coupling.T.tocsr(), compiled)
        if compiled:
            result._warm_up()
        return result

    def reduced(self, h_free):
        """S = H_kk - H_kc D^-1 H_ck, the matrix that is factored (CSC)."""
        h_kk = h_free[self.kept][:, self.kept]
        h_kc = h_free[self.kept][:, self.condensed]
        return sp.csc_matrix(h_kk - h_kc @ self.coupling)

    def reduce(self, b):
        """b_k - H_kc D^-1 b_c for right-hand sides b (n_free, c) of all free unknowns: (n_kept, c)."""
        b_c = b[self.condensed]
        if self.compiled:
            out = np.array(b[self.kept], order="C")
            jit.kernels("engine.condensation_kernels").reduce_rhs(
                self.coupling.indptr, self.coupling.indices, self.coupling.data, np.ascontiguousarray(b_c), out)
            return out
        return b[self.kept] - self.coupling_t @ b_c

    def recover(self, x_k, b, out=None):
        """All free unknowns (n_free, c) from the kept ones x_k: x_c = D^-1 (b_c - H_ck x_k); into
        `out` (n_free, c, C-contiguous) if given (x_k may already be its kept rows)."""
        x = np.empty((b.shape[0], x_k.shape[1])) if out is None else out
        if not np.may_share_memory(x, x_k):  # x_k is x's kept rows or a separate array
            x[self.kept] = x_k
        b_c = b[self.condensed]
        if self.compiled:
            view = isinstance(self.condensed, slice)  # rows of x: written in place
            x_c = x[self.condensed] if view else np.empty(b_c.shape)
            jit.kernels("engine.condensation_kernels").recover_condensed(
                self.coupling.indptr, self.coupling.indices, self.coupling.data, self.inv_diag,
                np.ascontiguousarray(b_c), np.ascontiguousarray(x_k), x_c)
            if not view:
                x[self.condensed] = x_c
        else:
            x[self.condensed] = b_c * self.inv_diag[:, None] - self.coupling @ x_k
        return x

    def _warm_up(self):
        """Compile both kernels now (on one unknown), not in the first frame."""
        k = jit.kernels("engine.condensation_kernels")
        indptr, indices, data = np.zeros(2, np.int32), np.zeros(1, np.int32), np.zeros(1)
        k.reduce_rhs(indptr, indices, data, np.zeros((1, 3)), np.zeros((1, 3)))
        k.recover_condensed(indptr, indices, data, np.ones(1), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)))
