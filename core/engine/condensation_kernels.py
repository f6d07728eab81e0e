"""Compiled passes of core.engine.condensation: one loop over the condensed unknowns each.

Import through core.engine.jit.kernels("engine.condensation_kernels"). The coupling D^-1 H_ck
comes as CSR arrays (indptr, indices, data): row a holds the kept unknowns of a's simplex. Three
columns (one 3D frame) take an unrolled path, twice as fast as the general loop.
"""
import numba

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def reduce_rhs(indptr, indices, data, b_c, out):
    """out (the kept rows of b, C-contiguous) -= H_kc D^-1 b_c, in place."""
    cols = out.shape[1]
    for a in range(b_c.shape[0]):
        if cols == 3:
            b0, b1, b2 = b_c[a, 0], b_c[a, 1], b_c[a, 2]
            for p in range(indptr[a], indptr[a + 1]):
                k, w = indices[p], data[p]
                out[k, 0] -= w * b0
                out[k, 1] -= w * b1
                out[k, 2] -= w * b2
            continue
        for p in range(indptr[a], indptr[a + 1]):
            k, w = indices[p], data[p]
            for j in range(cols):
                out[k, j] -= w * b_c[a, j]


@_jit
def recover_condensed(indptr, indices, data, inv_diag, b_c, x_k, out):
    """out[a] = D^-1 b_c[a] - sum over the kept unknowns k of a's simplex of (D^-1 H_ck)[a, k] x_k[k]."""
    cols = out.shape[1]
    for a in range(b_c.shape[0]):
        s = inv_diag[a]
        if cols == 3:
            o0, o1, o2 = s * b_c[a, 0], s * b_c[a, 1], s * b_c[a, 2]
            for p in range(indptr[a], indptr[a + 1]):
                k, w = indices[p], data[p]
                o0 -= w * x_k[k, 0]
                o1 -= w * x_k[k, 1]
                o2 -= w * x_k[k, 2]
            out[a, 0], out[a, 1], out[a, 2] = o0, o1, o2
            continue
        for j in range(cols):
            out[a, j] = s * b_c[a, j]
        for p in range(indptr[a], indptr[a + 1]):
            k, w = indices[p], data[p]
            for j in range(cols):
                out[a, j] -= w * x_k[k, j]
