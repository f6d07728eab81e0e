"""Closed 2D outlines: validation, resampling and boundary correspondence.

Paper §3 (intro): the compatible-dissection step "assume[s] that the correspondence of the
boundaries has been established, i.e. a bijective map between boundary vertices is given",
found automatically, "in difficult cases, few correspondences could be specified manually and
the remaining vertices are matched automatically".  This module provides exactly that input for
§3.1:

* :func:`clean_polygon` - drop repeated points, orient counter-clockwise, reject degenerate or
  self-intersecting outlines with a ``ValueError`` naming the polygon and the first crossing pair.
* :func:`find_self_intersection` - vectorised O(n^2) segment test in bounded-memory blocks.
* :func:`resample_polygon` - uniform arc-length resampling.
* :func:`match_contours` - cyclic start offset and monotone alignment by dynamic programming over
  multi-scale turning-angle features and normalised arc length (coarse-to-fine, see
  :mod:`.alignment`), optional manual anchors; returns two polygons with the same vertex count,
  vertex i <-> vertex i.

Pure numpy; no Blender import.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..engine import jit
from .alignment import (
    ARC_WEIGHT,
    POS_WEIGHT,
    SCALES,
    STEP_PENALTY,
    WEIGHTS,
    dtw_batch,
    dtw_path,
    feature_cost,
    features,
)

__all__ = [
    "Outline",
    "clean_polygon",
    "find_self_intersection",
    "signed_area",
    "resample_polygon",
    "turning_angles",
    "match_contours",
    "correspondence_spread",
    "mirror_outline",
]


# --------------------------------------------------------------------------- validation
def signed_area(p):
    """Signed area of a closed polygon (positive when counter-clockwise)."""
    p = np.asarray(p, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _orient(ax, ay, bx, by, cx, cy):
    return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)


def find_self_intersection(p, *, block=256, tol=None):
    """First pair ``(i, j)``, i < j, of non-adjacent edges of the closed polygon ``p`` that touch
    or cross (edge k runs from ``p[k]`` to ``p[(k+1) % n]``), or ``None`` if the outline is simple.

    Adjacent edges that fold back onto each other (a zero-width spike) are reported too.
    Vectorised: edges are tested in row blocks of ``block`` x n pairs, so memory is O(block * n)
    and the pair found is the lexicographically smallest one.
    """
    p = np.asarray(p, dtype=float)
    n = len(p)
    if n < 3:
        return None
    q = np.roll(p, -1, axis=0)
    scale = float(np.max(np.ptp(p, axis=0))) or 1.0
    if tol is None:
        tol = 1e-12 * scale * scale
    d = q - p
    # adjacent edges folding back: collinear and opposite
    d2 = np.roll(d, -1, axis=0)
    cr = d[:, 0] * d2[:, 1] - d[:, 1] * d2[:, 0]
    dt = (d * d2).sum(1)
    fold = np.nonzero((np.abs(cr) <= tol) & (dt < 0))[0]
    fold_pair = None
    if len(fold):
        k = int(fold[0])
        fold_pair = (k, (k + 1) % n) if k + 1 < n else (0, n - 1)
    # bounding boxes
    lo = np.minimum(p, q)
    hi = np.maximum(p, q)
    best = None
    for s in range(0, n, block):
        e = min(n, s + block)
        i = np.arange(s, e)[:, None]
        j = np.arange(n)[None, :]
        valid = j > i + 1
        valid &= ~((i == 0) & (j == n - 1))
        bb = ((lo[s:e, None, 0] <= hi[None, :, 0]) & (lo[None, :, 0] <= hi[s:e, None, 0])
              & (lo[s:e, None, 1] <= hi[None, :, 1]) & (lo[None, :, 1] <= hi[s:e, None, 1]))
        cand = valid & bb
        if not cand.any():
            continue
        ii, jj = np.nonzero(cand)
        ii = ii + s
        a, b, c, dd = p[ii], q[ii], p[jj], q[jj]
        o1 = _orient(a[:, 0], a[:, 1], b[:, 0], b[:, 1], c[:, 0], c[:, 1])
        o2 = _orient(a[:, 0], a[:, 1], b[:, 0], b[:, 1], dd[:, 0], dd[:, 1])
        o3 = _orient(c[:, 0], c[:, 1], dd[:, 0], dd[:, 1], a[:, 0], a[:, 1])
        o4 = _orient(c[:, 0], c[:, 1], dd[:, 0], dd[:, 1], b[:, 0], b[:, 1])
        s1 = np.where(np.abs(o1) <= tol, 0, np.sign(o1))
        s2 = np.where(np.abs(o2) <= tol, 0, np.sign(o2))
        s3 = np.where(np.abs(o3) <= tol, 0, np.sign(o3))
        s4 = np.where(np.abs(o4) <= tol, 0, np.sign(o4))
        hit = (s1 * s2 <= 0) & (s3 * s4 <= 0)
        # fully collinear pairs: bounding boxes already overlap, but make sure they overlap on the line
        col = (s1 == 0) & (s2 == 0)
        if col.any():
            u = b - a
            t_c = ((c - a) * u).sum(1)
            t_d = ((dd - a) * u).sum(1)
            uu = (u * u).sum(1)
            ovl = (np.maximum(t_c, t_d) >= 0) & (np.minimum(t_c, t_d) <= uu)
            hit &= ~col | ovl
        if hit.any():
            k = np.nonzero(hit)[0][0]  # row-major order -> smallest (i, j)
            best = (int(ii[k]), int(jj[k]))
            break
    if fold_pair is not None and (best is None or fold_pair < best):
        return fold_pair
    return best


def clean_polygon(points, name="polygon", *, return_index=False):
    """Validate and normalise one closed outline.

    Removes repeated consecutive points and a repeated closing point, and orients the result
    counter-clockwise.  Raises ``ValueError`` mentioning ``name`` if fewer than three distinct
    points remain, if the area is zero, or if the outline self-intersects (the message gives the
    first crossing segment pair as indices into the cleaned, counter-clockwise outline and into the
    input).

    With ``return_index=True`` also returns ``index`` where ``index[k]`` is the input index of
    cleaned vertex ``k``, and ``inverse`` mapping every input index to its cleaned vertex.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name}: expected an (N, 2) array of points, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: contains non-finite coordinates")
    n0 = len(p)
    if n0 == 0:
        raise ValueError(f"{name}: fewer than 3 distinct points (got 0)")
    scale = float(np.max(np.ptp(p, axis=0))) if n0 else 0.0
    eps = 1e-12 * max(scale, 1e-300)
    # drop points equal to their predecessor (cyclically, which also removes a closing duplicate)
    keep = np.ones(n0, dtype=bool)
    idx = np.arange(n0)
    diff = np.linalg.norm(p - np.roll(p, 1, axis=0), axis=1)
    keep = diff > eps
    if not keep.any():
        keep[0] = True
    idx = idx[keep]
    q = p[idx]
    if len(q) < 3:
        raise ValueError(f"{name}: fewer than 3 distinct points (got {len(q)})")
    area = signed_area(q)
    if abs(area) <= 1e-12 * scale * scale:
        raise ValueError(f"{name}: zero area (all points collinear?)")
    if area < 0:
        q = q[::-1].copy()
        idx = idx[::-1].copy()
    hit = find_self_intersection(q)
    if hit is not None:
        i, j = hit
        n = len(q)
        oi = (int(idx[i]), int(idx[(i + 1) % n]))
        oj = (int(idx[j]), int(idx[(j + 1) % n]))
        raise ValueError(
            f"{name}: self-intersecting outline: segment {i} and segment {j} cross "
            f"(counter-clockwise cleaned indices; input points {oi[0]}-{oi[1]} and {oj[0]}-{oj[1]})")
    if return_index:
        inverse = np.empty(n0, dtype=int)
        # input points that were dropped map to the kept point they duplicate
        k_of = np.zeros(n0, dtype=int)
        k_of[idx] = np.arange(len(idx))
        mark = np.zeros(n0, dtype=bool)
        mark[idx] = True
        # forward-fill along the input order (dropped point = previous kept one)
        pos = np.where(mark, np.arange(n0), -1)
        pos = np.maximum.accumulate(pos)
        if pos[0] < 0:  # leading duplicates of the last point
            last = np.nonzero(mark)[0][-1]
            pos[pos < 0] = last
        inverse[:] = k_of[pos]
        return q, idx, inverse
    return q


# --------------------------------------------------------------------------- outlines
def _arclength(p):
    """Cumulative arc length at each vertex (starting at 0) and the total perimeter."""
    seg = np.linalg.norm(np.roll(p, -1, axis=0) - p, axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    return s[:-1], float(s[-1])


def _eval_at(p, s, L, u):
    """Points on the closed polygon ``p`` at arc-length parameters ``u`` (any real, wraps)."""
    u = np.mod(np.asarray(u, dtype=float), L)
    pc = np.vstack([p, p[:1]])
    sc = np.concatenate([s, [L]])
    x = np.interp(u, sc, pc[:, 0])
    y = np.interp(u, sc, pc[:, 1])
    return np.column_stack([x, y])


@dataclass(frozen=True)
class Outline:
    """A cleaned closed outline (counter-clockwise) parametrised by arc length.

    ``points`` (n, 2); ``arc`` (n,) the arc length at each vertex (``arc[0] = 0``); ``length`` the
    perimeter; ``index`` the input index of each vertex and ``inverse`` the vertex of each input
    point (see :func:`clean_polygon`)."""
    points: np.ndarray
    arc: np.ndarray
    length: float
    index: np.ndarray
    inverse: np.ndarray

    @classmethod
    def from_points(cls, points, name):
        p, index, inverse = clean_polygon(points, name, return_index=True)
        arc, length = _arclength(p)
        return cls(p, arc, length, index, inverse)

    def __len__(self):
        return len(self.points)

    def at(self, u):
        """Points at arc-length parameters ``u`` (any real, wraps around)."""
        return _eval_at(self.points, self.arc, self.length, u)

    def unrolled(self, i):
        """Arc-length parameter of vertex indices ``i`` that may exceed n (i = n is vertex 0 one
        turn later)."""
        i = np.asarray(i)
        return self.arc[i % len(self)] + self.length * (i // len(self))

    def frame(self):
        """Centroid and scale (sqrt of area) used to compare positions of two outlines."""
        x, y = self.points[:, 0], self.points[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cr = x * yn - xn * y
        A = 0.5 * cr.sum()
        c = np.array([((x + xn) * cr).sum(), ((y + yn) * cr).sum()]) / (6.0 * A)
        return c, np.sqrt(abs(A))


def resample_polygon(points, count):
    """``count`` points uniformly spaced in arc length along the closed polygon, starting at
    vertex 0."""
    p = np.asarray(points, dtype=float)
    s, L = _arclength(p)
    return _eval_at(p, s, L, np.arange(count) * (L / count))


def turning_angles(p):
    """Signed exterior (turning) angle at each vertex, positive at convex vertices of a CCW
    polygon.  Sum is 2*pi for a simple CCW polygon."""
    d_in = p - np.roll(p, 1, axis=0)
    d_out = np.roll(p, -1, axis=0) - p
    cr = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
    dt = (d_in * d_out).sum(1)
    return np.arctan2(cr, dt)


def _nrm(x, frame):
    return (x - frame[0]) / frame[1]


@dataclass
class _Pairs:
    """Matched parameter pairs along the two outlines: arc-length parameters ``u`` (on A, unrolled,
    increasing) and ``v`` (on B), and the vertex each pair sits on in A (``ia``) and B (``ib``),
    -1 where the pair is a point inserted on an edge."""
    u: np.ndarray
    v: np.ndarray
    ia: np.ndarray
    ib: np.ndarray

    def take(self, sel):
        return _Pairs(self.u[sel], self.v[sel], self.ia[sel], self.ib[sel])

    def __len__(self):
        return len(self.u)


# --------------------------------------------------------------------------- matching stages
def _align_interval(A, B, ia0, ia1, jb0, jb1, frames=None):
    """Align the boundary arc A[ia0..ia1] with B[jb0..jb1] (indices may exceed n: unrolled).

    Returns the list of vertex-to-vertex matches (i, j) (unrolled indices) strictly increasing in
    both, including both end pairs."""
    ia = np.arange(ia0, ia1 + 1)
    jb = np.arange(jb0, jb1 + 1)
    if len(ia) == 2 or len(jb) == 2:
        return [(ia0, jb0), (ia1, jb1)]
    ua, ub = A.unrolled(ia), B.unrolled(jb)
    fa, fb = features(A, ua), features(B, ub)
    ta = (ua - ua[0]) / max(ua[-1] - ua[0], 1e-300)
    tb = (ub - ub[0]) / max(ub[-1] - ub[0], 1e-300)
    xa = xb = None
    if frames is not None:
        xa = _nrm(A.at(ua), frames[0])
        xb = _nrm(B.at(ub), frames[1])
    path = dtw_path(fa, fb, ta, tb, xa, xb)
    # vertex-to-vertex matches: cells entered by a diagonal step, plus both ends
    out = [(ia0, jb0)]
    for (i_prev, j_prev), (i, j) in zip(path[:-1], path[1:]):
        if i == i_prev + 1 and j == j_prev + 1 and i < len(ia) - 1 and j < len(jb) - 1:
            out.append((ia0 + i, jb0 + j))
    out.append((ia1, jb1))
    return out


def _coarse_offset(A, B, i0, K=128, frames=None, compiled=False):
    """Best cyclic start on B for A's vertex ``i0``: the arc-length parameter on B matched to it,
    searched over all K offsets of uniform K-point resamplings (batched DTW), and the DTW costs
    of all offsets.  Only feature scales wider than the sample spacing are used (no aliasing of
    sub-sample shifts).  ``compiled``: the DTW by the compiled kernel (:mod:`.alignment_kernel`,
    the same costs)."""
    sc = [h for h in SCALES if h >= 2.0 / K]
    wt = [w for h, w in zip(SCALES, WEIGHTS) if h >= 2.0 / K]
    ua = A.arc[i0] + np.arange(K + 1) * (A.length / K)
    fa = features(A, ua, scales=sc)
    grid = np.arange(K + 1) / K
    arc = ARC_WEIGHT * np.abs(grid[:, None] - grid[None, :])
    ub0 = np.arange(K) * (B.length / K)
    fb0 = features(B, ub0, scales=sc)
    F = feature_cost(fa, fb0, weights=wt)  # (K+1, K)
    if frames is not None:
        xa = _nrm(A.at(ua), frames[0])
        xb = _nrm(B.at(ub0), frames[1])
        F = F + POS_WEIGHT * np.hypot(xa[:, None, 0] - xb[None, :, 0], xa[:, None, 1] - xb[None, :, 1])
    if compiled:
        cost = jit.kernels("planar.alignment_kernel").offset_costs(np.ascontiguousarray(F), arc, STEP_PENALTY)
    else:
        offs = np.arange(K)
        jidx = (np.arange(K + 1)[None, :] + offs[:, None]) % K  # (K, K+1)
        cost = dtw_batch(F[:, jidx].transpose(1, 0, 2) + arc[None])
    o = int(np.argmin(cost))
    return o * (B.length / K), cost


def _salient_vertex(A):
    f = features(A, A.arc)
    return int(np.argmax(f[:, 1:].sum(1)))


def _anchor_starts(A, B, anchors):
    """Start pairs (unrolled vertex indices, increasing) from manual anchors into the input."""
    anc = np.asarray(anchors, dtype=int).reshape(-1, 2)
    if np.any(anc[:, 0] < 0) or np.any(anc[:, 0] >= len(A.inverse)) or \
            np.any(anc[:, 1] < 0) or np.any(anc[:, 1] >= len(B.inverse)):
        raise ValueError("anchors: index out of range")
    ai = A.inverse[anc[:, 0]]
    bj = B.inverse[anc[:, 1]]
    order = np.argsort(ai, kind="stable")
    ai, bj = ai[order], bj[order]
    if len(np.unique(ai)) != len(ai) or len(np.unique(bj)) != len(bj):
        raise ValueError("anchors: an outline vertex is used by two anchors")
    # b indices must be cyclically increasing
    rel = np.mod(bj - bj[0], len(B))
    if np.any(np.diff(rel) <= 0):
        raise ValueError("anchors: the anchor pairs are not in the same cyclic order on both "
                         "outlines")
    return [(int(ai[k]), int(bj[0] + rel[k])) for k in range(len(ai))]


def _automatic_start(A, B, frames, compiled=False):
    """One start pair: A's salient vertex and the most similar B vertex near its coarse match.
    Also returns the best coarse DTW cost (the quality of the whole alignment)."""
    i0 = _salient_vertex(A)
    u_b, costs = _coarse_offset(A, B, i0, frames=frames, compiled=compiled)
    # refine: among b vertices within +-1.5/128 perimeter of u_b, the most similar feature
    Lb = B.length
    fa0 = features(A, A.arc[i0:i0 + 1])
    dist = np.abs(((B.arc - u_b + Lb / 2) % Lb) - Lb / 2)
    near = np.nonzero(dist <= 1.5 * Lb / 128)[0]
    if len(near) == 0:
        near = np.array([int(np.argmin(dist))])
    fbn = features(B, B.arc[near])
    cst = feature_cost(fa0, fbn)[0] + ARC_WEIGHT * dist[near] / Lb
    if frames is not None:
        cst = cst + POS_WEIGHT * np.hypot(*(_nrm(B.points[near], frames[1]) -
                                            _nrm(A.points[i0], frames[0])).T)
    j0 = int(near[np.argmin(cst)])
    return [(i0, j0)], float(costs.min())


def _vertex_matches(A, B, starts, frames):
    """Vertex-to-vertex matches (unrolled, strictly increasing) of a fine alignment between
    consecutive start pairs, closed by the first start one turn later."""
    na, nb = len(A), len(B)
    matches = []
    for k in range(len(starts)):
        i_s, j_s = starts[k]
        if k + 1 < len(starts):
            i_e, j_e = starts[k + 1]
        else:
            i_e, j_e = starts[0][0] + na, starts[0][1] + nb
        if j_e <= j_s:
            j_e += nb
        matches.extend(_align_interval(A, B, i_s, i_e, j_s, j_e, frames=frames)[:-1])
    i_base, j_base = starts[0]
    mi = np.array([m[0] for m in matches] + [i_base + na], dtype=int)
    mj = np.array([m[1] for m in matches] + [j_base + nb], dtype=int)
    return mi, mj


def _union_pairs(A, B, mi, mj):
    """Every vertex of both outlines as a parameter pair: a vertex of one outline is matched to
    the point of the other given by arc-length interpolation between the vertex matches."""
    na, nb = len(A), len(B)
    Ua, Ub = A.unrolled(mi), B.unrolled(mj)
    ia_all = np.arange(mi[0], mi[0] + na)
    jb_all = np.arange(mj[0], mj[0] + nb)
    ua_all, ub_all = A.unrolled(ia_all), B.unrolled(jb_all)
    a_to_b = np.interp(ua_all, Ua, Ub)
    b_to_a = np.interp(ub_all, Ub, Ua)
    match_of_a = np.full(na, -1)
    match_of_a[mi[:-1] % na] = mj[:-1] % nb
    matched_b = np.zeros(nb, dtype=bool)
    matched_b[mj[:-1] % nb] = True
    only_b = ~matched_b[jb_all % nb]
    pairs = _Pairs(u=np.concatenate([ua_all, b_to_a[only_b]]),
                   v=np.concatenate([a_to_b, ub_all[only_b]]),
                   ia=np.concatenate([ia_all % na, np.full(int(only_b.sum()), -1)]),
                   ib=np.concatenate([match_of_a[ia_all % na], jb_all[only_b] % nb]))
    return pairs.take(np.lexsort((pairs.v, pairs.u)))


def _median_edge(p):
    return float(np.median(np.linalg.norm(np.roll(p, -1, 0) - p, axis=1)))


def _merge_close(A, B, pairs):
    """Merge an A-only and a B-only neighbour that nearly coincide (avoids tiny boundary edges)."""
    u, v, sA, sB = pairs.u.copy(), pairs.v.copy(), pairs.ia.copy(), pairs.ib.copy()
    tol_a = 0.3 * _median_edge(A.points)
    tol_b = 0.3 * _median_edge(B.points)
    close = (np.diff(u) < tol_a) & (np.diff(v) < tol_b)
    comp = ((sB[:-1] < 0) & (sA[1:] < 0)) | ((sA[:-1] < 0) & (sB[1:] < 0))
    cand = np.nonzero(close & comp)[0]
    keep = np.ones(len(u), dtype=bool)
    last = -2
    for k in cand:          # non-overlapping merges of entry k and k+1
        if k == last + 1:
            continue
        last = k
        if sA[k] < 0:
            u[k], sA[k] = u[k + 1], sA[k + 1]
        if sB[k] < 0:
            v[k], sB[k] = v[k + 1], sB[k + 1]
        keep[k + 1] = False
    return _Pairs(u, v, sA, sB).take(keep)


def _enforce_spacing(A, B, pairs):
    """Minimum spacing: an entry closer than 5% of the median edge to the previous one (in either
    outline) is dropped - tiny boundary edges would force tiny triangles that the ARAP engine
    treats as degenerate.  Entries matching two original vertices are preferred."""
    u, v, sA, sB = pairs.u, pairs.v, pairs.ia, pairs.ib
    gap_a = 0.05 * _median_edge(A.points)
    gap_b = 0.05 * _median_edge(B.points)
    keep = np.ones(len(u), dtype=bool)
    last = 0
    for k in range(1, len(u)):
        if u[k] - u[last] < gap_a or v[k] - v[last] < gap_b:
            both_k = sA[k] >= 0 and sB[k] >= 0
            both_l = sA[last] >= 0 and sB[last] >= 0
            if both_k and not both_l and last != 0:
                keep[last] = False
                last = k
            else:
                keep[k] = False
        else:
            last = k
    if u[0] + A.length - u[last] < gap_a or v[0] + B.length - v[last] < gap_b:
        if last != 0:
            keep[last] = False
    pairs = pairs.take(keep)
    return pairs.take(np.concatenate([[True], (np.diff(pairs.u) > 0) & (np.diff(pairs.v) > 0)]))


def _points(A, B, pairs):
    """Coordinates of the matched pairs; exact original coordinates where available."""
    a2 = A.at(pairs.u)
    b2 = B.at(pairs.v)
    a2[pairs.ia >= 0] = A.points[pairs.ia[pairs.ia >= 0]]
    b2[pairs.ib >= 0] = B.points[pairs.ib[pairs.ib >= 0]]
    return a2, b2


def _resample_common(A, B, pairs, count, anchors_a=None, corner_deg=35.0):
    """Resample the matched boundary (monotone parameter pairs) to ``count`` pairs: uniform in the
    mean normalised arc length, with samples snapped onto sharp corners (turning angle above
    ``corner_deg`` in either outline) and anchors, sharpest first."""
    pu, pv, sA, sB = pairs.u, pairs.v, pairs.ia, pairs.ib
    ta = (pu - pu[0]) / A.length
    tb = (pv - pv[0]) / B.length
    tm = 0.5 * (ta + tb)  # strictly increasing in [0, 1)
    tm_c = np.concatenate([tm, [1.0]])
    pu_c = np.concatenate([pu, [pu[0] + A.length]])
    pv_c = np.concatenate([pv, [pv[0] + B.length]])
    samples = np.arange(count) / count
    # corners / anchors as mandatory parameters
    turn_a = np.abs(turning_angles(A.points))
    turn_b = np.abs(turning_angles(B.points))
    sharp = np.zeros(len(pu))
    ma = sA >= 0
    sharp[ma] = np.maximum(sharp[ma], turn_a[sA[ma]])
    mb = sB >= 0
    sharp[mb] = np.maximum(sharp[mb], turn_b[sB[mb]])
    mand = np.nonzero(sharp > np.radians(corner_deg))[0]
    prio = sharp[mand]
    if anchors_a is not None:
        anc = np.nonzero(np.isin(sA, np.asarray(anchors_a) % len(A)))[0]
        mand = np.concatenate([anc, mand])
        prio = np.concatenate([np.full(len(anc), np.inf), prio])
    used = np.zeros(count, dtype=bool)
    snapped = {}
    for k in mand[np.argsort(-prio, kind="stable")]:
        s = int(np.round(tm[k] * count)) % count
        if used[s]:
            continue
        used[s] = True
        snapped[s] = k
    t = samples.copy()
    for s, k in snapped.items():
        t[s] = tm[k]
    # keep strictly increasing (snapping moves a sample by at most half a spacing)
    t[0] = min(t[0], 0.5 / count) if 0 not in snapped else t[0]
    t = np.maximum.accumulate(t)
    U = np.interp(t, tm_c, pu_c)
    V = np.interp(t, tm_c, pv_c)
    nA = np.full(count, -1)
    nB = np.full(count, -1)
    for s, k in snapped.items():
        U[s], V[s] = pu[k], pv[k]
        nA[s], nB[s] = sA[k], sB[k]
    out = _Pairs(U, V, nA, nB)
    return out.take(np.concatenate([[True], (np.diff(U) > 0) & (np.diff(V) > 0)]))


def _restore_gaps(A, B, pairs, full):
    """Resampling may cut across a narrow gap: put the original pairs of ``full`` back into
    the segments that cross, until both matched outlines are simple."""
    for _ in range(50):
        a2, b2 = _points(A, B, pairs)
        hit = find_self_intersection(a2) or find_self_intersection(b2)
        if hit is None:
            break
        pu, K, fu = pairs.u, len(pairs), full.u
        add = np.zeros(len(full), dtype=bool)
        for i in hit:   # add the original pair nearest the middle of each crossing segment
            lo_u = pu[i]
            hi_u = pu[i + 1] if i + 1 < K else pu[0] + A.length
            fu_i = np.where(fu < pu[0], fu + A.length, fu) if i + 1 >= K else fu
            inside = np.nonzero((fu_i > lo_u) & (fu_i < hi_u) & ~np.isin(fu, pu))[0]
            if len(inside):
                add[inside[np.argmin(np.abs(fu_i[inside] - 0.5 * (lo_u + hi_u)))]] = True
        if not add.any():
            break
        more = full.take(add)
        pairs = _Pairs(np.concatenate([pairs.u, more.u]), np.concatenate([pairs.v, more.v]),
                       np.concatenate([pairs.ia, more.ia]), np.concatenate([pairs.ib, more.ib]))
        pairs = pairs.take(np.argsort(pairs.u, kind="stable"))
        ok = np.ones(len(pairs), dtype=bool)
        last = 0
        for k in range(1, len(pairs)):   # keep both parameters strictly increasing
            if pairs.u[k] - pairs.u[last] > 1e-9 * A.length and pairs.v[k] - pairs.v[last] > 1e-9 * B.length:
                last = k
            else:
                ok[k] = False
        pairs = pairs.take(ok)
    return pairs


MIRROR_RATIO = 0.6    # the other orientation is reported when its correspondence spread is below
                      # this fraction (measured: 0.01-0.5 on pairs facing opposite ways, 0.8-30
                      # on pairs facing the same way)


def mirror_outline(points):
    """The outline reflected about the vertical line through its centroid (x -> 2 c_x - x): the
    same shape facing the other way, in place."""
    p = np.asarray(points, dtype=float)
    c, _ = Outline.from_points(p, "outline").frame()
    return np.column_stack([2.0 * c[0] - p[:, 0], p[:, 1]])


def match_contours(a, b, *, anchors=None, count=None, names=("source", "target"),
                   use_position=True, mirror=False, return_info=False, compiled=False):
    """Boundary correspondence of two closed outlines (paper §3: "a bijective map between boundary
    vertices"; automatic, with optional manual anchors).

    Parameters
    ----------
    a, b : (N, 2), (M, 2) array_like
        Closed outlines, any orientation and start, N != M allowed.  Validated with
        :func:`clean_polygon` (``ValueError`` names ``names[0]`` / ``names[1]``).
    anchors : list of (i, j), optional
        Index pairs into the ORIGINAL ``a`` and ``b`` that must correspond.  They must be in the
        same cyclic order along both outlines.  Between anchors the alignment is automatic.
    count : int, optional
        Number of output vertices (a few more are added back where uniform resampling would
        make an outline self-intersect, e.g. across a narrow gap).  Default: every original
        vertex of both outlines is kept and
        the other outline gets a matching vertex inserted (so the count is between max(N, M) and
        N + M; vertex-to-vertex matches are merged).  With ``count`` the matched boundary is
        resampled uniformly in the common parameter, snapping samples to sharp corners and
        anchors so they stay vertices.

    use_position : bool
        Also compare positions normalised by centroid and sqrt(area) (the morph is done in
        place, so corresponding points should be near each other); set False for shapes given
        in unrelated poses/frames.
    mirror : bool
        Match ``a`` with the mirror image of ``b`` (:func:`mirror_outline`; ``b2`` is then on
        the mirrored target).  A correspondence keeps the orientation, so shapes facing
        opposite ways map heads to tails; mirroring the target fixes that.

    Returns
    -------
    a2, b2 : (K, 2) ndarrays, counter-clockwise, vertex i of ``a2`` corresponds to vertex i of
    ``b2``.  With ``return_info=True`` a third value, a dict with ``index_a`` / ``index_b``
    (original index of each output vertex or -1 if inserted) and, without anchors, the mirror
    check: the target is matched in its other orientation too, ``mirror_ratio`` is that
    match's :func:`correspondence_spread` over this one's (below 1: the other orientation keeps
    parts in place better), ``mirror_better`` is ``mirror_ratio < MIRROR_RATIO`` and ``message``
    says what to do.
    compiled : bool
        The coarse alignment by the compiled kernel (:mod:`.alignment_kernel`; the same costs).

    Method: coarse-to-fine dynamic programming (:mod:`.alignment`).  Coarse: both outlines
    resampled to 128 points, all 128 cyclic offsets evaluated at once by a batched DTW over
    multi-scale turning angles and normalised arc length.  Fine: the start pair is moved to a
    salient (sharpest) vertex of ``a`` and refined locally, then one full-resolution DTW
    (vectorised along anti-diagonals) aligns the two vertex sequences; between vertex-to-vertex
    matches the remaining vertices are distributed proportionally to arc length.
    """
    A = Outline.from_points(a, names[0])
    B = Outline.from_points(mirror_outline(b) if mirror else b, names[1])
    frames = (A.frame(), B.frame()) if use_position else None
    if anchors is not None and len(anchors) > 0:
        starts = _anchor_starts(A, B, anchors)
    else:
        starts, _ = _automatic_start(A, B, frames, compiled)
    mi, mj = _vertex_matches(A, B, starts, frames)
    pairs = _enforce_spacing(A, B, _merge_close(A, B, _union_pairs(A, B, mi, mj)))
    if count is not None:
        count = int(count)
        if count < 3:
            raise ValueError("count must be at least 3")
        full = pairs
        pairs = _resample_common(A, B, pairs, count,
                                 anchors_a=None if anchors is None else [s[0] for s in starts])
        pairs = _restore_gaps(A, B, pairs, full)
    a2, b2 = _points(A, B, pairs)
    if return_info:
        info = {
            "index_a": np.where(pairs.ia >= 0, A.index[np.maximum(pairs.ia, 0)], -1),
            "index_b": np.where(pairs.ib >= 0, B.index[np.maximum(pairs.ib, 0)], -1),
            "mirror_ratio": None, "mirror_better": False, "message": "",
        }
        if not anchors:
            _mirror_check(a, b, a2, b2, info, names=names, count=count, use_position=use_position,
                          mirror=mirror)
        return a2, b2, info
    return a2, b2


def correspondence_spread(a2, b2):
    """Mean distance between corresponding points of two matched outlines after normalising
    each by its centroid and sqrt(area): small when the correspondence keeps parts in place
    (heads on heads), large when it maps heads to tails."""
    fa, fb = Outline.from_points(a2, "a").frame(), Outline.from_points(b2, "b").frame()
    return float(np.mean(np.linalg.norm(_nrm(a2, fa) - _nrm(b2, fb), axis=1)))


def _mirror_check(a, b, a2, b2, info, *, names, count, use_position, mirror):
    """Match against the other orientation of the target too; report when it keeps parts in
    place much better (``mirror_ratio`` = its spread over this one's)."""
    m2, n2 = match_contours(a, b if mirror else mirror_outline(b), count=count, names=names,
                            use_position=use_position)
    ratio = correspondence_spread(m2, n2) / max(correspondence_spread(a2, b2), 1e-300)
    info["mirror_ratio"] = ratio
    info["mirror_better"] = ratio < MIRROR_RATIO
    if info["mirror_better"]:
        what = "the target as given" if mirror else "the mirrored target"
        info["message"] = (f"{names[0]} matches {what} much better (parts stay in place "
                           f"{1.0 / ratio:.1f} times better): the shapes face opposite ways; "
                           f"{'turn Mirror Target off' if mirror else 'use Mirror Target'}")
