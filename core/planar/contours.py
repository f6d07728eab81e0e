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
  multi-scale turning-angle features and normalised arc length (coarse-to-fine), optional manual
  anchors; returns two polygons with the same vertex count, vertex i <-> vertex i.

Pure numpy; no Blender import.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "clean_polygon",
    "find_self_intersection",
    "signed_area",
    "resample_polygon",
    "turning_angles",
    "match_contours",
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


# --------------------------------------------------------------------------- resampling / features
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


_SCALES = (0.008, 0.02, 0.05, 0.12)   # chord half-windows as fractions of the perimeter
_WEIGHTS = (0.5, 1.0, 1.0, 1.0)


def _features(p, s, L, at=None, scales=None):
    """Multi-scale turning angle at arc-length positions ``at`` (default: the vertices).

    For each scale h the angle between the chords (x(u-h), x(u)) and (x(u), x(u+h)); this is a
    noise-robust curvature measure (pixel staircases average out at the coarser scales)."""
    if at is None:
        at = s
    x = _eval_at(p, s, L, at)
    f = []
    for h in (_SCALES if scales is None else scales):
        a = _eval_at(p, s, L, at - h * L)
        b = _eval_at(p, s, L, at + h * L)
        d1, d2 = x - a, b - x
        cr = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        f.append(np.arctan2(cr, (d1 * d2).sum(1)))
    return np.stack(f, axis=1)


def _feature_cost(fa, fb, weights=None):
    """(len(fa), len(fb)) weighted L1 feature distance."""
    c = np.zeros((len(fa), len(fb)))
    for k, w in enumerate(_WEIGHTS if weights is None else weights):
        c += w * np.abs(fa[:, k][:, None] - fb[:, k][None, :])
    return c


# --------------------------------------------------------------------------- dynamic programming
_ARC_WEIGHT = 3.0     # cost per unit of normalised arc-length mismatch
_STEP_PENALTY = 0.05  # extra cost of a non-diagonal step
_POS_WEIGHT = 1.0     # cost per unit of distance between normalised positions (the shapes are
                      # morphed in place, so corresponding points should be spatially coherent)


def _frame(p):
    """Centroid and scale (sqrt of area) used to compare positions of two outlines."""
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    A = 0.5 * cr.sum()
    c = np.array([((x + xn) * cr).sum(), ((y + yn) * cr).sum()]) / (6.0 * A)
    return c, np.sqrt(abs(A))


def _nrm(x, frame):
    return (x - frame[0]) / frame[1]


def _dtw_batch(C):
    """Dynamic time warping with fixed ends for a batch of cost grids ``C`` (B, N+1, M+1).

    Path from (0, 0) to (N, M) with steps (1,0), (0,1), (1,1); vectorised over the batch and along
    anti-diagonals.  Returns the total costs (B,)."""
    B, N1, M1 = C.shape
    INF = np.inf
    prev2 = np.full((B, N1), INF)
    prev1 = np.full((B, N1), INF)
    prev1[:, 0] = C[:, 0, 0]
    for k in range(1, N1 + M1 - 1):
        i0, i1 = max(0, k - M1 + 1), min(N1 - 1, k)
        ii = np.arange(i0, i1 + 1)
        jj = k - ii
        cur = np.full((B, N1), INF)
        best = np.full((B, len(ii)), INF)
        m = ii >= 1
        # from (i-1, j-1): anti-diagonal k-2, row i-1
        best[:, m] = prev2[:, ii[m] - 1]
        # from (i-1, j): anti-diagonal k-1, row i-1
        best[:, m] = np.minimum(best[:, m], prev1[:, ii[m] - 1] + _STEP_PENALTY)
        # from (i, j-1): anti-diagonal k-1, row i
        mj = jj >= 1
        best[:, mj] = np.minimum(best[:, mj], prev1[:, ii[mj]] + _STEP_PENALTY)
        cur[:, ii] = best + C[:, ii, jj]
        prev2, prev1 = prev1, cur
    return prev1[:, N1 - 1]


def _dtw_path(fa, fb, sa, sb, xa=None, xb=None):
    """Monotone alignment of feature sequences ``fa`` (N+1 rows) and ``fb`` (M+1 rows) with fixed
    ends; ``sa``, ``sb`` are the normalised arc-length positions in [0, 1].

    The cost grid is evaluated one anti-diagonal at a time (memory O(N*M) int8 back-pointers only).
    Returns the list of (i, j) cells on the optimal path."""
    N1, M1 = len(fa), len(fb)
    INF = np.inf
    bp = np.zeros((N1, M1), dtype=np.int8)
    prev2 = np.full(N1, INF)
    prev1 = np.full(N1, INF)
    prev1[0] = 0.0
    w = np.asarray(_WEIGHTS)
    for k in range(1, N1 + M1 - 1):
        i0, i1 = max(0, k - M1 + 1), min(N1 - 1, k)
        ii = np.arange(i0, i1 + 1)
        jj = k - ii
        c = (np.abs(fa[ii] - fb[jj]) @ w) + _ARC_WEIGHT * np.abs(sa[ii] - sb[jj])
        if xa is not None:
            c = c + _POS_WEIGHT * np.hypot(*(xa[ii] - xb[jj]).T)
        cand = np.full((3, len(ii)), INF)
        m = ii >= 1
        cand[0, m] = prev2[ii[m] - 1]
        cand[1, m] = prev1[ii[m] - 1] + _STEP_PENALTY
        mj = jj >= 1
        cand[2, mj] = prev1[ii[mj]] + _STEP_PENALTY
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


def _align_interval(pa, sa_all, La, ia0, ia1, pb, sb_all, Lb, jb0, jb1, frames=None):
    """Align the boundary arc a[ia0..ia1] with b[jb0..jb1] (indices may exceed n: unrolled).

    Returns the list of vertex-to-vertex matches (i, j) (unrolled indices) strictly increasing in
    both, including both end pairs."""
    na, nb = len(pa), len(pb)
    ia = np.arange(ia0, ia1 + 1)
    jb = np.arange(jb0, jb1 + 1)
    ua = sa_all[ia % na] + La * (ia // na)
    ub = sb_all[jb % nb] + Lb * (jb // nb)
    fa = _features(pa, sa_all, La, ua)
    fb = _features(pb, sb_all, Lb, ub)
    ta = (ua - ua[0]) / max(ua[-1] - ua[0], 1e-300)
    tb = (ub - ub[0]) / max(ub[-1] - ub[0], 1e-300)
    if len(ia) == 2 or len(jb) == 2:
        return [(ia0, jb0), (ia1, jb1)]
    xa = xb = None
    if frames is not None:
        xa = _nrm(_eval_at(pa, sa_all, La, ua), frames[0])
        xb = _nrm(_eval_at(pb, sb_all, Lb, ub), frames[1])
    path = _dtw_path(fa, fb, ta, tb, xa, xb)
    # vertex-to-vertex matches: cells entered by a diagonal step, plus both ends
    out = [(ia0, jb0)]
    for (i_prev, j_prev), (i, j) in zip(path[:-1], path[1:]):
        if i == i_prev + 1 and j == j_prev + 1 and i < len(ia) - 1 and j < len(jb) - 1:
            out.append((ia0 + i, jb0 + j))
    out.append((ia1, jb1))
    return out


def _coarse_offset(pa, pb, K=128, frames=None):
    """Best cyclic start for b given a's vertex 0: returns the arc-length parameter on b matched
    to a's vertex 0, searched over all K offsets of uniform K-point resamplings (batched DTW).
    Only feature scales wider than the sample spacing are used (no aliasing of sub-sample
    shifts)."""
    sa, La = _arclength(pa)
    sb, Lb = _arclength(pb)
    sc = [h for h in _SCALES if h >= 2.0 / K]
    wt = [w for h, w in zip(_SCALES, _WEIGHTS) if h >= 2.0 / K]
    ua = np.arange(K + 1) * (La / K)
    fa = _features(pa, sa, La, ua, scales=sc)
    grid = np.arange(K + 1) / K
    arc = _ARC_WEIGHT * np.abs(grid[:, None] - grid[None, :])
    ub0 = np.arange(K) * (Lb / K)
    fb0 = _features(pb, sb, Lb, ub0, scales=sc)
    F = _feature_cost(fa, fb0, weights=wt)  # (K+1, K)
    if frames is not None:
        xa = _nrm(_eval_at(pa, sa, La, ua), frames[0])
        xb = _nrm(_eval_at(pb, sb, Lb, ub0), frames[1])
        F = F + _POS_WEIGHT * np.hypot(xa[:, None, 0] - xb[None, :, 0], xa[:, None, 1] - xb[None, :, 1])
    offs = np.arange(K)
    jidx = (np.arange(K + 1)[None, :] + offs[:, None]) % K  # (K, K+1)
    C = F[:, jidx].transpose(1, 0, 2) + arc[None]
    cost = _dtw_batch(C)
    o = int(np.argmin(cost))
    return o * (Lb / K), cost


def _salient_vertex(p, s, L):
    f = _features(p, s, L)
    return int(np.argmax(f[:, 1:].sum(1)))


def match_contours(a, b, *, anchors=None, count=None, names=("source", "target"),
                   use_position=True, return_info=False):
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

    Returns
    -------
    a2, b2 : (K, 2) ndarrays, counter-clockwise, vertex i of ``a2`` corresponds to vertex i of
    ``b2``.  With ``return_info=True`` a third value, a dict with ``index_a`` / ``index_b``
    (original index of each output vertex or -1 if inserted), is returned.

    Method: coarse-to-fine dynamic programming.  Coarse: both outlines resampled to 128 points,
    all 128 cyclic offsets evaluated at once by a batched DTW over multi-scale turning angles and
    normalised arc length.  Fine: the start pair is moved to a salient (sharpest) vertex of ``a``
    and refined locally, then one full-resolution DTW (vectorised along anti-diagonals) aligns the
    two vertex sequences; between vertex-to-vertex matches the remaining vertices are distributed
    proportionally to arc length.
    """
    pa, ida, inva = clean_polygon(a, names[0], return_index=True)
    pb, idb, invb = clean_polygon(b, names[1], return_index=True)
    na, nb = len(pa), len(pb)
    sa, La = _arclength(pa)
    sb, Lb = _arclength(pb)
    frames = (_frame(pa), _frame(pb)) if use_position else None

    if anchors is not None and len(anchors) > 0:
        anc = np.asarray(anchors, dtype=int).reshape(-1, 2)
        if np.any(anc[:, 0] < 0) or np.any(anc[:, 0] >= len(inva)) or \
                np.any(anc[:, 1] < 0) or np.any(anc[:, 1] >= len(invb)):
            raise ValueError("anchors: index out of range")
        ai = inva[anc[:, 0]]
        bj = invb[anc[:, 1]]
        order = np.argsort(ai, kind="stable")
        ai, bj = ai[order], bj[order]
        if len(np.unique(ai)) != len(ai) or len(np.unique(bj)) != len(bj):
            raise ValueError("anchors: an outline vertex is used by two anchors")
        # b indices must be cyclically increasing
        rel = np.mod(bj - bj[0], nb)
        if np.any(np.diff(rel) <= 0):
            raise ValueError("anchors: the anchor pairs are not in the same cyclic order on both "
                             "outlines")
        starts = [(int(ai[k]), int(bj[0] + rel[k])) for k in range(len(ai))]
    else:
        # coarse offset from a's salient vertex
        i0 = _salient_vertex(pa, sa, La)
        pa_r = np.roll(pa, -i0, axis=0)
        u_b, _ = _coarse_offset(pa_r, pb, frames=frames)
        # refine: among b vertices within +-1.5/128 perimeter of u_b, the most similar feature
        fa0 = _features(pa, sa, La, sa[i0:i0 + 1])
        dist = np.abs(((sb - u_b + Lb / 2) % Lb) - Lb / 2)
        near = np.nonzero(dist <= 1.5 * Lb / 128)[0]
        if len(near) == 0:
            near = np.array([int(np.argmin(dist))])
        fbn = _features(pb, sb, Lb, sb[near])
        cst = _feature_cost(fa0, fbn)[0] + _ARC_WEIGHT * dist[near] / Lb
        if frames is not None:
            cst = cst + _POS_WEIGHT * np.hypot(*(_nrm(pb[near], frames[1]) -
                                                 _nrm(pa[i0], frames[0])).T)
        j0 = int(near[np.argmin(cst)])
        starts = [(i0, j0)]

    # fine alignment between consecutive start pairs (unrolled indices)
    matches = []
    for k in range(len(starts)):
        i_s, j_s = starts[k]
        if k + 1 < len(starts):
            i_e, j_e = starts[k + 1]
        else:
            i_e, j_e = starts[0][0] + na, starts[0][1] + nb
        if j_e <= j_s:
            j_e += nb
        seg = _align_interval(pa, sa, La, i_s, i_e, pb, sb, Lb, j_s, j_e, frames=frames)
        matches.extend(seg[:-1])
    # matches: strictly increasing unrolled (i, j); build the parameter pairs of the union
    i_base, j_base = starts[0]
    mi = np.array([m[0] for m in matches] + [i_base + na], dtype=int)
    mj = np.array([m[1] for m in matches] + [j_base + nb], dtype=int)
    Ua = sa[mi % na] + La * (mi // na)
    Ub = sb[mj % nb] + Lb * (mj // nb)
    ia_all = np.arange(i_base, i_base + na)
    jb_all = np.arange(j_base, j_base + nb)
    ua_all = sa[ia_all % na] + La * (ia_all // na)
    ub_all = sb[jb_all % nb] + Lb * (jb_all // nb)
    a_to_b = np.interp(ua_all, Ua, Ub)
    b_to_a = np.interp(ub_all, Ub, Ua)
    match_of_a = np.full(na, -1)
    match_of_a[mi[:-1] % na] = mj[:-1] % nb
    matched_b = np.zeros(nb, dtype=bool)
    matched_b[mj[:-1] % nb] = True
    only_b = ~matched_b[jb_all % nb]
    pu = np.concatenate([ua_all, b_to_a[only_b]])
    pv = np.concatenate([a_to_b, ub_all[only_b]])
    sA = np.concatenate([ia_all % na, np.full(int(only_b.sum()), -1)])
    sB = np.concatenate([match_of_a[ia_all % na], jb_all[only_b] % nb])
    order = np.lexsort((pv, pu))
    pu, pv, sA, sB = pu[order], pv[order], sA[order], sB[order]
    # merge an a-only and a b-only neighbour that nearly coincide (avoids tiny boundary edges)
    tol_a = 0.3 * np.median(np.linalg.norm(np.roll(pa, -1, 0) - pa, axis=1))
    tol_b = 0.3 * np.median(np.linalg.norm(np.roll(pb, -1, 0) - pb, axis=1))
    close = (np.diff(pu) < tol_a) & (np.diff(pv) < tol_b)
    comp = ((sB[:-1] < 0) & (sA[1:] < 0)) | ((sA[:-1] < 0) & (sB[1:] < 0))
    cand = np.nonzero(close & comp)[0]
    keep = np.ones(len(pu), dtype=bool)
    last = -2
    for k in cand:          # non-overlapping merges of entry k and k+1
        if k == last + 1:
            continue
        last = k
        if sA[k] < 0:
            pu[k], sA[k] = pu[k + 1], sA[k + 1]
        if sB[k] < 0:
            pv[k], sB[k] = pv[k + 1], sB[k + 1]
        keep[k + 1] = False
    pu, pv, sA, sB = pu[keep], pv[keep], sA[keep], sB[keep]
    # minimum spacing: an entry closer than 5% of the median edge to the previous one (in either
    # outline) is dropped - tiny boundary edges would force tiny triangles that the ARAP engine
    # treats as degenerate.  Entries matching two original vertices are preferred.
    gap_a, gap_b = tol_a / 6.0, tol_b / 6.0
    keep = np.ones(len(pu), dtype=bool)
    last = 0
    for k in range(1, len(pu)):
        if pu[k] - pu[last] < gap_a or pv[k] - pv[last] < gap_b:
            both_k = sA[k] >= 0 and sB[k] >= 0
            both_l = sA[last] >= 0 and sB[last] >= 0
            if both_k and not both_l and last != 0:
                keep[last] = False
                last = k
            else:
                keep[k] = False
        else:
            last = k
    if pu[0] + La - pu[last] < gap_a or pv[0] + Lb - pv[last] < gap_b:
        if last != 0:
            keep[last] = False
    pu, pv, sA, sB = pu[keep], pv[keep], sA[keep], sB[keep]
    ok = np.concatenate([[True], (np.diff(pu) > 0) & (np.diff(pv) > 0)])
    pu, pv, sA, sB = pu[ok], pv[ok], sA[ok], sB[ok]

    if count is not None:
        count = int(count)
        if count < 3:
            raise ValueError("count must be at least 3")
        full = (pu, pv, sA, sB)
        pu, pv, sA, sB = _resample_common(pa, sa, La, pb, sb, Lb, pu, pv, sA, sB, count,
                                          anchors_a=None if anchors is None else
                                          [s[0] for s in starts])
        # resampling may cut across a narrow gap: put original vertices back there
        for _ in range(50):
            a2, b2 = _points(pa, sa, La, pb, sb, Lb, pu, pv, sA, sB)
            hit = find_self_intersection(a2) or find_self_intersection(b2)
            if hit is None:
                break
            K = len(pu)
            add = np.zeros(len(full[0]), dtype=bool)
            fu = full[0]
            for i in hit:   # add the original pair nearest the middle of each crossing segment
                lo_u = pu[i]
                hi_u = pu[i + 1] if i + 1 < K else pu[0] + La
                fu_i = np.where(fu < pu[0], fu + La, fu) if i + 1 >= K else fu
                inside = np.nonzero((fu_i > lo_u) & (fu_i < hi_u) & ~np.isin(fu, pu))[0]
                if len(inside):
                    add[inside[np.argmin(np.abs(fu_i[inside] - 0.5 * (lo_u + hi_u)))]] = True
            if not add.any():
                break
            pu = np.concatenate([pu, full[0][add]])
            pv = np.concatenate([pv, full[1][add]])
            sA = np.concatenate([sA, full[2][add]])
            sB = np.concatenate([sB, full[3][add]])
            o = np.argsort(pu, kind="stable")
            pu, pv, sA, sB = pu[o], pv[o], sA[o], sB[o]
            ok = np.ones(len(pu), dtype=bool)
            last = 0
            for k in range(1, len(pu)):   # keep both parameters strictly increasing
                if pu[k] - pu[last] > 1e-9 * La and pv[k] - pv[last] > 1e-9 * Lb:
                    last = k
                else:
                    ok[k] = False
            pu, pv, sA, sB = pu[ok], pv[ok], sA[ok], sB[ok]
    a2, b2 = _points(pa, sa, La, pb, sb, Lb, pu, pv, sA, sB)
    if return_info:
        info = {
            "index_a": np.where(sA >= 0, ida[np.maximum(sA, 0)], -1),
            "index_b": np.where(sB >= 0, idb[np.maximum(sB, 0)], -1),
        }
        return a2, b2, info
    return a2, b2


def _points(pa, sa, La, pb, sb, Lb, pu, pv, sA, sB):
    """Coordinates of the matched pairs; exact original coordinates where available."""
    a2 = _eval_at(pa, sa, La, pu)
    b2 = _eval_at(pb, sb, Lb, pv)
    a2[sA >= 0] = pa[sA[sA >= 0]]
    b2[sB >= 0] = pb[sB[sB >= 0]]
    return a2, b2


def _resample_common(pa, sa, La, pb, sb, Lb, pu, pv, sA, sB, count, anchors_a=None,
                     corner_deg=35.0):
    """Resample the matched boundary (monotone parameter pairs pu <-> pv) to ``count`` pairs:
    uniform in the mean normalised arc length, with samples snapped onto sharp corners (turning
    angle above ``corner_deg`` in either outline) and anchors, sharpest first."""
    u0 = pu[0]
    ta = (pu - u0) / La
    tb = (pv - pv[0]) / Lb
    tm = 0.5 * (ta + tb)  # strictly increasing in [0, 1)
    tm_c = np.concatenate([tm, [1.0]])
    pu_c = np.concatenate([pu, [pu[0] + La]])
    pv_c = np.concatenate([pv, [pv[0] + Lb]])
    samples = np.arange(count) / count
    # corners / anchors as mandatory parameters
    turn_a = np.abs(turning_angles(pa))
    turn_b = np.abs(turning_angles(pb))
    sharp = np.zeros(len(pu))
    ma = sA >= 0
    sharp[ma] = np.maximum(sharp[ma], turn_a[sA[ma]])
    mb = sB >= 0
    sharp[mb] = np.maximum(sharp[mb], turn_b[sB[mb]])
    mand = np.nonzero(sharp > np.radians(corner_deg))[0]
    prio = sharp[mand]
    if anchors_a is not None:
        anc = np.nonzero(np.isin(sA, np.asarray(anchors_a) % len(pa)))[0]
        mand = np.concatenate([anc, mand])
        prio = np.concatenate([np.full(len(anc), np.inf), prio])
    used = np.zeros(count, dtype=bool)
    snapped = {}
    for k in mand[np.argsort(-prio, kind="stable")]:
        pos = tm[k] * count
        s = int(np.round(pos)) % count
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
    if 0 in snapped:
        pass
    ok = np.concatenate([[True], (np.diff(U) > 0) & (np.diff(V) > 0)])
    return U[ok], V[ok], nA[ok], nB[ok]
