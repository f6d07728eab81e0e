"""Factor-once sparse solver for the symmetric positive definite systems of eq. 10.

SuperLU with a symmetric ordering (minimum degree on A^T + A) and diagonal
pivoting: on 3D tetrahedral Laplacians this is orders of magnitude faster than
SciPy's default COLAMD column ordering (1.4 s vs 139 s measured on ~50k vertices).
"""
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["SPDFactor"]


class SPDFactor:
    """LU factorisation of a sparse SPD matrix, reused for any number of right-hand sides.

    solve(b) accepts (n,) or (n, k) and solves all k columns in one call
    (the x, y(, z) coordinates share the matrix, paper §2.2).
    """

    def __init__(self, matrix):
        a = sp.csc_matrix(matrix)
        self.shape = a.shape
        self._lu = spla.splu(
            a,
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )

    @property
    def nnz(self):
        """Non-zeros of the L and U factors (memory indicator)."""
        return int(self._lu.L.nnz + self._lu.U.nnz)

    def solve(self, b):
        return self._lu.solve(np.asarray(b, dtype=np.float64))
