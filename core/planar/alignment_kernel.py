"""Compiled coarse alignment (numba): the batched DTW of :func:`.contours._coarse_offset` over
all cyclic offsets, straight from the feature costs.

Import this module through ``core.engine.jit.kernels("planar.alignment_kernel")`` (disk cache).
The cost of cell (i, j) under offset o is F[i, (j + o) % K] + arc[i, j], read where it is used
instead of gathered into a (K, K + 1, K + 1) grid, and the programme of
:func:`.alignment.dtw_batch` (steps (1, 0), (0, 1), (1, 1), the non-diagonal ones with
``penalty``) runs row by row: the same sums and minima, so the same costs.
"""
import numba
import numpy as np

from ..engine.jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def offset_costs(F, arc, penalty):
    """DTW cost with fixed ends (0, 0) -> (N, N) of every cyclic offset o of the columns:
    F (N + 1, K) feature costs, arc (N + 1, N + 1) the arc-length term.  Returns (K,)."""
    N1, K = F.shape
    M1 = arc.shape[1]
    out = np.empty(K)
    prev = np.empty(M1)
    cur = np.empty(M1)
    for o in range(K):
        for i in range(N1):
            for j in range(M1):
                c = F[i, (j + o) % K] + arc[i, j]
                if i == 0 and j == 0:
                    cur[j] = c
                    continue
                best = np.inf
                if i >= 1 and j >= 1:
                    best = prev[j - 1]
                if i >= 1:
                    best = min(best, prev[j] + penalty)
                if j >= 1:
                    best = min(best, cur[j - 1] + penalty)
                cur[j] = best + c
            prev, cur = cur, prev
        out[o] = prev[M1 - 1]
    return out
