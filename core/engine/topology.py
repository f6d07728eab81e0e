"""Combinatorics of a simplicial complex: which simplices are neighbours."""
import numpy as np
import scipy.sparse as sp

__all__ = ["simplex_adjacency"]


def simplex_adjacency(simplices, n_vertices=None):
    """Dual graph: simplices are adjacent when they share a facet (edge in 2D, triangle in 3D).

    Returns a symmetric (m, m) scipy CSR matrix of ones. Facets shared by more
    than two simplices (non-manifold) link each simplex to the next one in the
    group, so the group stays connected.
    """
    s = np.asarray(simplices, dtype=np.int64)
    m, k = s.shape
    # each facet: drop one vertex; sorted so shared facets compare equal
    facets = np.concatenate([np.delete(s, j, axis=1) for j in range(k)])
    owner = np.tile(np.arange(m), k)
    facets.sort(axis=1)
    n = int(s.max()) + 1
    if n ** (k - 1) < 2**62:  # one int64 key per facet: a plain sort instead of a lexsort
        key = facets[:, 0]
        for j in range(1, k - 1):
            key = key * n + facets[:, j]
        order = np.argsort(key, kind="stable")
        key = key[order]
        same = key[1:] == key[:-1]
    else:
        order = np.lexsort(facets.T[::-1])
        f = facets[order]
        same = np.all(f[1:] == f[:-1], axis=1)
    o = owner[order]
    a, b = o[:-1][same], o[1:][same]
    data = np.ones(2 * len(a))
    adj = sp.coo_matrix((data, (np.concatenate([a, b]), np.concatenate([b, a]))), shape=(m, m)).tocsr()
    adj.data[:] = 1.0
    return adj
