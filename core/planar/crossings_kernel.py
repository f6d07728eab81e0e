"""Compiled dynamic programme of :func:`.crossings.min_weight_triangulation` (numba).

Import this module through ``core.engine.jit.kernels("planar.crossings_kernel")`` (disk cache).
The same recurrence, C[i, j] = W[i, j] + min over k of (C[i, k] + C[k, j] + mu * penalty(i, k,
j)) over the triangles whose sides are edges or diagonals, with the same penalty (1 / sin of the
smallest angle - 1, as :func:`.crossings._shape_penalty`) and the same tie rule (the first k
of the least cost), one sub-polygon at a time instead of one index span at a time.
"""
import numba
import numpy as np

from ..engine.jit import cache_enabled
from .flip_kernel import _corner  # the angle at the first vertex of a triangle

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def _penalty(P, i, k, j):
    m = min(min(_corner(P, i, k, j), _corner(P, k, j, i)), _corner(P, j, i, k))
    return 1.0 / max(np.sin(m), 1e-9) - 1.0


@_jit
def min_weight_table(P, W, mu, V, C, K):
    """Fill C (n, n; inf where no triangulation) and K (n, n; the apex k of the best triangle on
    chord (i, j), -1 where none) for the polygon P with chord weights W and the valid edges and
    diagonals V (n, n bool)."""
    n = P.shape[0]
    for i in range(n - 1):
        C[i, i + 1] = 0.0
    for d in range(2, n):
        for i in range(n - d):
            j = i + d
            if not V[i, j]:
                continue
            best, bk = np.inf, -1
            for k in range(i + 1, j):
                if not (V[i, k] and V[k, j]):
                    continue
                c = C[i, k] + C[k, j]
                if np.isfinite(c):
                    c += mu * _penalty(P, i, k, j)
                if c < best:
                    best, bk = c, k
            if bk >= 0:
                C[i, j] = best + W[i, j]
                K[i, j] = bk
