"""Monotone alignment of two outlines by dynamic programming (the automatic part of the boundary
correspondence, paper §3 intro: "the remaining vertices are matched automatically").

Features are multi-scale turning angles at arc-length positions of an outline (any object with
``at(u)`` and ``length``, see :class:`.contours.Outline`); costs mix the feature distance, the
normalised arc-length mismatch and, optionally, the distance between normalised positions.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "ARC_WEIGHT",
    "POS_WEIGHT",
    "SCALES",
    "WEIGHTS",
    "dtw_batch",
    "dtw_path",
    "feature_cost",
    "features",
]

SCALES = (0.008, 0.02, 0.05, 0.12)   # chord half-windows as fractions of the perimeter
WEIGHTS = (0.5, 1.0, 1.0, 1.0)
ARC_WEIGHT = 3.0      # cost per unit of normalised arc-length mismatch
STEP_PENALTY = 0.05   # extra cost of a non-diagonal step
POS_WEIGHT = 1.0      # cost per unit of distance between normalised positions (the shapes are
                      # morphed in place, so corresponding points should be spatially coherent)


def features(outline, at, scales=None):
    """Multi-scale turning angle at arc-length positions ``at`` of ``outline``.

    For each scale h the angle between the chords (x(u-h), x(u)) and (x(u), x(u+h)); this is a
    noise-robust curvature measure (pixel staircases average out at the coarser scales)."""
    x = outline.at(at)
    f = []
    for h in (SCALES if scales is None else scales):
        a = outline.at(at - h * outline.length)
        b = outline.at(at + h * outline.length)
        d1, d2 = x - a, b - x
        cr = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        f.append(np.arctan2(cr, (d1 * d2).sum(1)))
    return np.stack(f, axis=1)


def feature_cost(fa, fb, weights=None):
    """(len(fa), len(fb)) weighted L1 feature distance."""
    c = np.zeros((len(fa), len(fb)))
    for k, w in enumerate(WEIGHTS if weights is None else weights):
        c += w * np.abs(fa[:, k][:, None] - fb[:, k][None, :])
    return c


def dtw_batch(C):
    """Dynamic time warping with fixed ends for a batch of cost grids ``C`` (B, N+1, M+1).

    Path from (0, 0) to (N, M) with steps (1,0), (0,1), (1,1); vectorised over the batch and along
    anti-diagonals (the cells (i, k - i) of anti-diagonal k are every (M)-th entry of a row-major
    grid: slices, no index arrays).  Returns the total costs (B,)."""
    B, N1, M1 = C.shape
    flat = np.ascontiguousarray(C).reshape(B, N1 * M1)
    step = max(M1 - 1, 1)
    prev2 = np.full((B, N1), np.inf)
    prev1 = np.full((B, N1), np.inf)
    prev1[:, 0] = C[:, 0, 0]
    for k in range(1, N1 + M1 - 1):
        i0, i1 = max(0, k - M1 + 1), min(N1 - 1, k)
        best = np.full((B, i1 - i0 + 1), np.inf)
        lo = max(i0, 1)           # rows i >= 1: from (i-1, j-1) and from (i-1, j)
        if lo <= i1:
            best[:, lo - i0:] = np.minimum(prev2[:, lo - 1:i1], prev1[:, lo - 1:i1] + STEP_PENALTY)
        hi = min(i1, k - 1)       # rows with j >= 1: from (i, j-1)
        if hi >= i0:
            best[:, :hi - i0 + 1] = np.minimum(best[:, :hi - i0 + 1], prev1[:, i0:hi + 1] + STEP_PENALTY)
        cur = np.full((B, N1), np.inf)
        first = i0 * (M1 - 1) + k
        cur[:, i0:i1 + 1] = best + flat[:, first:first + (i1 - i0) * step + 1:step]
        prev2, prev1 = prev1, cur
    return prev1[:, N1 - 1]


def dtw_path(fa, fb, sa, sb, xa=None, xb=None):
    """Monotone alignment of feature sequences ``fa`` (N+1 rows) and ``fb`` (M+1 rows) with fixed
    ends; ``sa``, ``sb`` are the normalised arc-length positions in [0, 1], ``xa``, ``xb`` the
    optional normalised positions.

    The cost grid is evaluated one anti-diagonal at a time (memory O(N*M) int8 back-pointers only).
    Returns the list of (i, j) cells on the optimal path."""
    N1, M1 = len(fa), len(fb)
    INF = np.inf
    bp = np.zeros((N1, M1), dtype=np.int8)
    prev2 = np.full(N1, INF)
    prev1 = np.full(N1, INF)
    prev1[0] = 0.0
    w = np.asarray(WEIGHTS)
    for k in range(1, N1 + M1 - 1):
        i0, i1 = max(0, k - M1 + 1), min(N1 - 1, k)
        ii = np.arange(i0, i1 + 1)
        jj = k - ii
        c = (np.abs(fa[ii] - fb[jj]) @ w) + ARC_WEIGHT * np.abs(sa[ii] - sb[jj])
        if xa is not None:
            c = c + POS_WEIGHT * np.hypot(*(xa[ii] - xb[jj]).T)
        cand = np.full((3, len(ii)), INF)
        m = ii >= 1
        cand[0, m] = prev2[ii[m] - 1]
        cand[1, m] = prev1[ii[m] - 1] + STEP_PENALTY
        mj = jj >= 1
        cand[2, mj] = prev1[ii[mj]] + STEP_PENALTY
        arg = np.argmin(cand, axis=0)
        cur = np.full(N1, INF)
        cur[ii] = cand[arg, np.arange(len(ii))] + c
        bp[ii, jj] = arg
        prev2, prev1 = prev1, cur
    # backtrack
    i, j = N1 - 1, M1 - 1
    path = [(i, j)]
    while i > 0 or j > 0:
        a = bp[i, j]
        if i == 0:
            j -= 1
        elif j == 0:
            i -= 1
        elif a == 0:
            i, j = i - 1, j - 1
        elif a == 1:
            i -= 1
        else:
            j -= 1
        path.append((i, j))
    return path[::-1]
