"""Compiled assembly of H = K^T W K (eq. 9) from the element matrices, straight into CSC with
sorted row indices (no COO triplets, no duplicate summation pass).

Import through core.engine.jit.kernels("engine.assembly_kernels").
"""
import numba
import numpy as np

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def _neighbours(v, simplices, around_v, mark, out):
    """Write the distinct vertices of the simplices around_v (those of vertex v) into out, each
    once (mark[u] == v once written); return how many."""
    w = 0
    for f in around_v:
        for b in range(simplices.shape[1]):
            u = simplices[f, b]
            if mark[u] != v:
                mark[u] = v
                out[w] = u
                w += 1
    return w


@_jit
def assemble(simplices, local, n):
    """(indptr, indices, data) of the symmetric (n, n) matrix sum_f P_f^T local_f P_f, where
    simplex f = simplices[f] (m, k) scatters its (k, k) element matrix local[f]."""
    m, k = simplices.shape
    count = np.zeros(n + 1, np.int64)  # simplices around each vertex, CSR
    for f in range(m):
        for a in range(k):
            count[simplices[f, a] + 1] += 1
    for v in range(n):
        count[v + 1] += count[v]
    around = np.empty(count[n], np.int64)
    slot = np.empty(m * k, np.int64)  # which corner of its simplex the vertex is
    fill = count[:n].copy()
    for f in range(m):
        for a in range(k):
            v = simplices[f, a]
            around[fill[v]] = f
            slot[fill[v]] = a
            fill[v] += 1
    indptr = np.zeros(n + 1, np.int64)
    mark = np.full(n, -1, np.int64)
    scratch = np.empty(n, np.int64)
    for v in range(n):  # pattern: the distinct vertices of the simplices around v
        indptr[v + 1] = indptr[v] + _neighbours(v, simplices, around[count[v] : count[v + 1]], mark, scratch)
    indices = np.empty(indptr[n], np.int64)
    data = np.zeros(indptr[n])
    pos = np.empty(n, np.int64)
    mark[:] = -1
    for v in range(n):
        _neighbours(v, simplices, around[count[v] : count[v + 1]], mark, indices[indptr[v] : indptr[v + 1]])
        col = indices[indptr[v] : indptr[v + 1]]
        col.sort()
        for i in range(len(col)):
            pos[col[i]] = indptr[v] + i
        for p in range(count[v], count[v + 1]):
            f = around[p]
            a = slot[p]
            for b in range(k):
                data[pos[simplices[f, b]]] += local[f, b, a]  # column v = corner a: rows b
    return indptr, indices, data
