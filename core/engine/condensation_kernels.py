"""Compiled passes of core.engine.condensation: one loop over the condensed unknowns each.

Import through core.engine.jit.kernels("engine.condensation_kernels"). The coupling D^-1 H_ck
comes as CSR arrays (indptr, indices, data): row a holds the kept unknowns of a's simplex.
"""
import numba

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def reduce_rhs(indptr, indices, data, b_c, out):
    """out (the kept rows of b, C-contiguous) -= H_kc D^-1 b_c, in place."""
    cols = out.shape[1]
    for a in range(b_c.shape[0]):
        for p in range(indptr[a], indptr[a + 1]):
            k = indices[p]
            w = data[p]
            for j in range(cols):
                out[k, j] -= w * b_c[a, j]


@_jit
def recover_condensed(indptr, indices, data, inv_diag, b_c, x_k, out):
    """out[a] = D^-1 b_c[a] - sum over the kept unknowns k of a's simplex of (D^-1 H_ck)[a, k] x_k[k]."""
    cols = out.shape[1]
    for a in range(b_c.shape[0]):
        for j in range(cols):
            out[a, j] = inv_diag[a] * b_c[a, j]
        for p in range(indptr[a], indptr[a + 1]):
            k = indices[p]
            w = data[p]
            for j in range(cols):
                out[a, j] -= w * x_k[k, j]
