"""Compatible cuts that split an island with holes into simple polygons.

The paper's compatible triangulation (§3.1) is for two simple polygons.  An island with h holes
is made of simple pieces first: every hole gets two cuts, each from one of its vertices to a
vertex of the outer outline or of a hole that is already cut, chosen at CORRESPONDING vertices
of the matched outlines (vertex i of the source outline <-> vertex i of the target outline), so
the same cut exists in both shapes.  A cut is admissible only if it is valid in both shapes: it
leaves both end vertices into the island's interior and touches no outline edge and no other
cut.  The 2h cuts give h + 1 faces (each hole adds two cuts to a connected, bridgeless cut
graph: the first joins it to the rest, the second splits a face), every face a simple polygon
with the same vertex sequence in both shapes, ready for
:func:`core.planar.compatible.compatible_triangulation`.

Cuts are straight where possible.  When no hole can be joined by straight cuts (the holes sit
differently in the two shapes, or the cuts of other holes are in the way), a cut may bend once:
its bend point is a new vertex placed independently in each shape (offset across the straight
cut), so it only has to be valid in each shape on its own.  Each cut (each part of a bent one)
is pre-split into the same number of collinear points in both shapes, about the local outline
spacing, so the two pieces along a cut share exactly the same boundary vertices and weld
without cracks.

Choice of the cuts: per hole, the pair of admissible cuts of least cost, where the cost of a cut
is its length in both shapes (each relative to the island's sqrt(area)) plus penalties for
small angles with the outline at its ends, for passing close to other outline vertices and for
a bend, and the pair cost adds a penalty when the two cuts leave the hole close to each other
(both pieces should get a fair share of the hole's outline).  Holes are cut nearest-first,
greedily; a hole that gets stuck behind earlier cuts is moved to the front (or, if it was first,
to the back) and the island is cut again, at most once per hole.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .mesh_measures import polygon_area as _signed_area

__all__ = ["Cut", "IslandPieces", "cut_island"]

_BENT_POOL = 400       # cheapest candidate pairs tried with a bend when no straight pair exists
_BENDS = [(f, lam) for f in (0.5, 0.25, 0.75) for lam in (0.15, -0.15, 0.3, -0.3, 0.6, -0.6, 1.0, -1.0)]
_BEND_COST = 0.25      # extra cost of a bent cut (relative to sqrt(island area))
_TOP = 160             # admissible candidates kept per hole for the pair choice
_MIN_SEP = 0.3         # preferred separation of a hole's two cuts (fraction of its perimeter)
_MIN_ANGLE = np.radians(30.0)   # cuts at smaller angles to the outline are penalised


@dataclass
class Cut:
    """A cut between outline vertices ``ends`` (global ids); ``inner`` are the ids of its
    pre-split points (and its bend point, if it bends) in order from ``ends[0]`` to ``ends[1]``."""
    ends: tuple
    inner: np.ndarray


@dataclass
class IslandPieces:
    """An island with its cuts.  ``source_points``/``target_points`` (k, 2): the outline vertices
    (loop after loop) followed by the cut points; ``loops``: id arrays of the outer outline
    (counter-clockwise) and of the holes (clockwise), so the island is on the left of every loop;
    ``pieces``: id arrays of the simple polygons (counter-clockwise in both shapes)."""
    source_points: np.ndarray
    target_points: np.ndarray
    loops: list
    cuts: list = field(default_factory=list)
    pieces: list = field(default_factory=list)


def _orient(p, q, r):
    return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])


def _in_cone(X, prv, nxt, v, b):
    """Segment from vertex v towards point b leaves v into the region on the left of its loop
    (O'Rourke's InCone test, vectorised over index array v and points b)."""
    a0, a, a1 = X[prv[v]], X[v], X[nxt[v]]
    convex = _orient(a, a1, a0) >= 0
    conv_ok = (_orient(a, b, a0) > 0) & (_orient(b, a, a1) > 0)
    refl_ok = ~((_orient(a, b, a1) >= 0) & (_orient(b, a, a0) >= 0))
    return np.where(convex, conv_ok, refl_ok)


def _touching(A, B, C, D, tol, skip=None, block=64):
    """For segments A[k]-B[k]: True if it touches or crosses a segment C[l]-D[l]; pairs with
    ``skip(k_indices, l)`` True (a (len(k_indices), len(C)) mask) are ignored.  Bounding-box
    culling, row blocks."""
    out = np.zeros(len(A), dtype=bool)
    if len(C) == 0 or len(A) == 0:
        return out
    lo2, hi2 = np.minimum(C, D), np.maximum(C, D)

    def sgn(x):
        return np.where(np.abs(x) <= tol, 0.0, np.sign(x))
    for s in range(0, len(A), block):
        k = np.arange(s, min(s + block, len(A)))
        a, b = A[k], B[k]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        bb = ((lo[:, None, 0] <= hi2[None, :, 0]) & (lo2[None, :, 0] <= hi[:, None, 0])
              & (lo[:, None, 1] <= hi2[None, :, 1]) & (lo2[None, :, 1] <= hi[:, None, 1]))
        if skip is not None:
            bb &= ~skip(k)
        i, j = np.nonzero(bb)
        if len(i) == 0:
            continue
        p, q, r, t = a[i], b[i], C[j], D[j]
        hit = ((sgn(_orient(p, q, r)) * sgn(_orient(p, q, t)) <= 0)
               & (sgn(_orient(r, t, p)) * sgn(_orient(r, t, q)) <= 0))
        out[s + np.unique(i[hit])] = True
    return out


def _end_angles(X, prv, nxt, v, b):
    """Smallest angle between the segment from vertex v towards point b and the outline edges at v."""
    d = b - X[v]
    out = np.full(len(v), np.pi)
    for nb in (X[nxt[v]], X[prv[v]]):
        f = nb - X[v]
        cr = np.abs(d[:, 0] * f[:, 1] - d[:, 1] * f[:, 0])
        out = np.minimum(out, np.arctan2(cr, (d * f).sum(1)))
    return out


class _Island:
    """Loop topology and per-shape geometry of one island."""

    def __init__(self, loops_s, loops_g):
        sizes = [len(p) for p in loops_s]
        self.start = np.cumsum([0] + sizes)
        self.S = np.vstack(loops_s)
        self.G = np.vstack(loops_g)
        n = len(self.S)
        self.comp = np.repeat(np.arange(len(sizes)), sizes)
        idx = np.arange(n)
        base, size = self.start[self.comp], np.asarray(sizes)[self.comp]
        self.nxt = base + (idx - base + 1) % size
        self.prv = base + (idx - base - 1) % size
        self.arc = {}
        self.scale = {}
        for key, X in (("S", self.S), ("G", self.G)):
            seg = np.linalg.norm(X[self.nxt] - X, axis=1)
            cum = np.zeros(n)
            for k in range(len(sizes)):
                sl = slice(self.start[k], self.start[k + 1])
                c = np.cumsum(seg[sl])
                cum[sl] = np.concatenate([[0.0], c[:-1]]) / c[-1]
            self.arc[key] = cum                      # arc-length fraction along the own loop
            area = sum(_signed_area(X[self.start[k]:self.start[k + 1]]) for k in range(len(sizes)))
            self.scale[key] = np.sqrt(abs(area))
        self.h = {key: 0.5 * (np.linalg.norm(X[self.nxt] - X, axis=1) + np.linalg.norm(X[self.prv] - X, axis=1))
                  for key, X in (("S", self.S), ("G", self.G))}

    def shapes(self):
        return (("S", self.S), ("G", self.G))


def _candidates(isl, hole, allowed, used):
    """All (hole vertex, allowed vertex) pairs with both ends unused, and their cost."""
    v = np.arange(isl.start[hole], isl.start[hole + 1])
    w = np.concatenate([np.arange(isl.start[k], isl.start[k + 1]) for k in allowed])
    v, w = v[~used[v]], w[~used[w]]
    V, W = np.repeat(v, len(w)), np.tile(w, len(v))
    cost = np.zeros(len(V))
    for key, X in isl.shapes():
        cost += np.linalg.norm(X[W] - X[V], axis=1) / isl.scale[key]
    return V, W, cost


def _admissible(isl, key, V, W, M, segs):
    """Which cuts V[k] -> M[k] -> W[k] (a bend point M, or the midpoint for a straight cut) are
    valid in shape ``key``: both halves leave their outline vertex into the island, touch no
    outline edge except at that vertex and touch no chosen cut ``segs``; and their penalty for
    small angles with the outline at the ends and for passing closer than half the local spacing
    to another outline vertex (such a vertex forces thin triangles)."""
    X = isl.S if key == "S" else isl.G
    tol = 1e-12 * isl.scale[key] ** 2
    e0, e1 = np.arange(len(X)), isl.nxt
    ok = _in_cone(X, isl.prv, isl.nxt, V, M) & _in_cone(X, isl.prv, isl.nxt, W, M)
    C = np.array([c[0] for c in segs]).reshape(-1, 2)
    D = np.array([c[1] for c in segs]).reshape(-1, 2)
    pen = np.zeros(len(V))
    for end in (V, W):
        idx = np.nonzero(ok)[0]
        u = end[idx]

        def incident(k, u=u):   # the outline edges at the half's vertex: covered by the cone test
            return (e0[None] == u[k, None]) | (e1[None] == u[k, None])
        ok[idx[_touching(X[u], M[idx], X[e0], X[e1], tol, skip=incident)]] = False
        idx = np.nonzero(ok)[0]
        ok[idx[_touching(X[end[idx]], M[idx], C, D, tol)]] = False
        ang = _end_angles(X, isl.prv, isl.nxt, end, M)
        pen += np.maximum(0.0, _MIN_ANGLE - ang) / _MIN_ANGLE
        # clearance of the half end -> M from the outline vertices not next to the cut's ends
        a, d = X[end], M - X[end]
        rel = X[None, :, :] - a[:, None, :]                               # (k, n, 2)
        t = np.clip((rel * d[:, None]).sum(-1) / np.maximum((d * d).sum(-1), 1e-300)[:, None], 0.0, 1.0)
        dist = np.linalg.norm(rel - t[..., None] * d[:, None], axis=-1)
        i = np.arange(len(X))[None]
        near = np.zeros(dist.shape, dtype=bool)
        for u in (V, W):
            near |= (i == u[:, None]) | (i == isl.nxt[u][:, None]) | (i == isl.prv[u][:, None])
        clear = np.where(near, np.inf, dist / (0.5 * isl.h[key][None])).min(axis=1)
        pen += np.maximum(0.0, 1.0 - clear)
    return ok, pen


def _pair_cross(X, V, W, M, tol):
    """(k, k) matrix: cuts V[k] -> M[k] -> W[k] and V[l] -> M[l] -> W[l] touch or cross (their
    ends are distinct vertices)."""
    def sgn(x):
        return np.where(np.abs(x) <= tol, 0.0, np.sign(x))
    out = np.zeros((len(V), len(V)), dtype=bool)
    for a, b in ((X[V], M), (M, X[W])):
        for c, d in ((X[V], M), (M, X[W])):
            p, q, r, t = a[:, None], b[:, None], c[None, :], d[None, :]
            out |= ((sgn(_orient(p, q, r)) * sgn(_orient(p, q, t)) <= 0)
                    & (sgn(_orient(r, t, p)) * sgn(_orient(r, t, q)) <= 0))
    return out


def _cyc(d):
    d = np.abs(d) % 1.0
    return np.minimum(d, 1.0 - d)


def _choose_pair(isl, V, W, MS, MG, cost):
    """Best pair (k, l) of candidate cuts for one hole: distinct ends, not crossing in either
    shape, least total cost plus a penalty when they leave the hole (or reach the same loop)
    close to each other.  None if no pair exists."""
    n = len(V)
    total = cost[:, None] + cost[None, :]
    ok = (V[:, None] != V[None, :]) & (W[:, None] != W[None, :]) & ~np.eye(n, dtype=bool)
    for (key, X), M in zip(isl.shapes(), (MS, MG)):
        ok &= ~_pair_cross(X, V, W, M, 1e-12 * isl.scale[key] ** 2)
    sep_v = 0.5 * sum(_cyc(isl.arc[k][V][:, None] - isl.arc[k][V][None, :]) for k in ("S", "G"))
    sep_w = 0.5 * sum(_cyc(isl.arc[k][W][:, None] - isl.arc[k][W][None, :]) for k in ("S", "G"))
    same = isl.comp[W][:, None] == isl.comp[W][None, :]
    total = total + 4.0 * np.maximum(0.0, _MIN_SEP - sep_v) / _MIN_SEP
    total = total + np.where(same, 2.0 * np.maximum(0.0, 0.1 - sep_w) / 0.1, 0.0)
    total[~ok] = np.inf
    k = int(np.argmin(total))
    if not np.isfinite(total.flat[k]):
        return None
    return divmod(k, n)


def _cut_points(isl, v, w, ms, mg, bent):
    """Pre-split points of the cut v -> m -> w (m the bend point in each shape, a point of the
    cut only when it bends): each part gets as many segments as the local outline spacing needs
    in the denser shape, at the same fractions in both shapes."""
    halves = [(v, None), (None, w)] if bent else [(v, w)]
    pts_s, pts_g = [], []
    for k, (a, b) in enumerate(halves):
        m = 1
        for (key, X), bend in zip(isl.shapes(), (ms, mg)):
            p, q = (X[a] if a is not None else bend), (X[b] if b is not None else bend)
            h = isl.h[key][v if a is not None else w]
            m = max(m, int(np.ceil(np.linalg.norm(q - p) / max(h, 1e-300) - 1e-9)))
        last = k + 1 < len(halves)            # the bend point itself ends the first half
        f = (np.arange(1, m + last) / m)[:, None]
        for (key, X), bend, out in zip(isl.shapes(), (ms, mg), (pts_s, pts_g)):
            p, q = (X[a] if a is not None else bend), (X[b] if b is not None else bend)
            out.append(p + f * (q - p))
    return np.vstack(pts_s), np.vstack(pts_g)


def _straight_pool(isl, V, W, cost, cut_s, cut_g):
    """Straight cuts admissible in both shapes, validated in cost order until ``_TOP`` are found;
    returns (bent flags, V, W, MS, MG, cost) of the ``_TOP`` cheapest, MS/MG the midpoints."""
    good, good_cost = [], []
    for s in range(0, len(V), 4 * _TOP):
        sl = slice(s, s + 4 * _TOP)
        ok = np.ones(len(V[sl]), dtype=bool)
        pen = np.zeros(len(ok))
        for (key, X), segs in zip(isl.shapes(), (cut_s, cut_g)):
            o, p = _admissible(isl, key, V[sl], W[sl], 0.5 * (X[V[sl]] + X[W[sl]]), segs)
            ok &= o
            pen += p
        good.append(np.arange(s, s + len(ok))[ok])
        good_cost.append((cost[sl] + pen)[ok])
        if sum(len(g) for g in good) >= _TOP:
            break
    good, good_cost = np.concatenate(good), np.concatenate(good_cost)
    top = np.argsort(good_cost, kind="stable")[:_TOP]
    g = good[top]
    return (np.zeros(len(g), dtype=bool), V[g], W[g], 0.5 * (isl.S[V[g]] + isl.S[W[g]]),
            0.5 * (isl.G[V[g]] + isl.G[W[g]]), good_cost[top])


def _bent_pool(isl, V, W, cut_s, cut_g):
    """Cuts with one bend: per shape, the cheapest admissible polyline V -> M -> W with M offset
    from the straight cut (``_BENDS``: fraction along it, offset across it relative to its
    length) or the straight cut itself; a pair (V, W) qualifies when both shapes have one and
    at least one of them bends.  Same return value as :func:`_straight_pool`."""
    best = {}
    for (key, X), segs in zip(isl.shapes(), (cut_s, cut_g)):
        d = X[W] - X[V]
        perp = np.stack([-d[:, 1], d[:, 0]], axis=1)
        cost = np.full(len(V), np.inf)
        M = 0.5 * (X[V] + X[W])
        bends = np.zeros(len(V), dtype=bool)
        for f, lam in [(0.5, 0.0)] + _BENDS:
            P = X[V] + f * d + lam * perp
            ok, pen = _admissible(isl, key, V, W, P, segs)
            c = (np.linalg.norm(P - X[V], axis=1) + np.linalg.norm(X[W] - P, axis=1)) / isl.scale[key] + pen
            c = np.where(ok, c + (_BEND_COST if lam else 0.0), np.inf)
            better = c < cost
            cost[better], M[better], bends[better] = c[better], P[better], lam != 0.0
        best[key] = (cost, M, bends)
    cost = best["S"][0] + best["G"][0]
    ok = np.isfinite(cost) & (best["S"][2] | best["G"][2])
    return (np.ones(int(ok.sum()), dtype=bool), V[ok], W[ok], best["S"][1][ok], best["G"][1][ok], cost[ok])


def _trace_faces(n_outline, nxt, cuts):
    """Faces of the outline loops plus cuts: at an outline vertex reached along its loop with a
    cut attached, turn into the cut; after a cut continue along the loop."""
    cut_at = {}
    for c in cuts:
        a, b = c.ends
        cut_at[a] = (b, c.inner)
        cut_at[b] = (a, c.inner[::-1])
    seen = np.zeros(n_outline, dtype=bool)
    faces = []
    for start in range(n_outline):
        if seen[start]:
            continue
        face, v = [], start
        while True:
            seen[v] = True
            face.append(v)
            w = nxt[v]
            if w in cut_at:
                z, inner = cut_at[w]
                face.append(w)
                face.extend(inner.tolist())
                v = z
            else:
                v = w
            if v == start:
                break
        faces.append(np.array(face, dtype=np.int64))
    return faces


def _cut_holes(isl, holes):
    """Greedy cuts for the holes in the given order (a hole that cannot be joined yet waits for
    the others).  Returns (chosen cuts, None) or (partial cuts, first hole that got stuck)."""
    used = np.zeros(len(isl.S), dtype=bool)
    cut_s, cut_g, chosen = [], [], []
    connected = [0]
    first, holes = (holes[0] if holes else None), list(holes)
    bend = False         # one-bend cuts for the first hole, else only when no hole can be joined straight
    while holes:
        progress = False
        for k in list(holes):
            V, W, cost = _candidates(isl, k, connected, used)
            order = np.argsort(cost, kind="stable")
            V, W, cost = V[order], W[order], cost[order]
            pool = _straight_pool(isl, V, W, cost, cut_s, cut_g)
            pair = _choose_pair(isl, *pool[1:]) if len(pool[0]) >= 2 else None
            if pair is None and (bend or k == first):
                more = _bent_pool(isl, V[:_BENT_POOL], W[:_BENT_POOL], cut_s, cut_g)
                pool = tuple(np.concatenate([p, q]) for p, q in zip(pool, more))
                pair = _choose_pair(isl, *pool[1:]) if len(pool[0]) >= 2 else None
            if pair is None:
                continue
            for j in pair:
                v, w, ms, mg, b = int(pool[1][j]), int(pool[2][j]), pool[3][j], pool[4][j], bool(pool[0][j])
                used[v] = used[w] = True
                for segs, X, m in ((cut_s, isl.S, ms), (cut_g, isl.G, mg)):
                    segs.extend([(X[v], m), (m, X[w])])
                chosen.append((v, w, ms, mg, b))
            connected.append(k)
            holes.remove(k)
            progress = True
            if bend:
                break
        if not progress and bend:
            return chosen, holes[0]
        bend = not progress
    return chosen, None


def cut_island(source_loops, target_loops, name="island"):
    """Cut an island with holes into simple pieces, compatibly in both shapes.

    Parameters
    ----------
    source_loops, target_loops : list of (n_k, 2) arrays
        Matched loops (same vertex count per loop, vertex i <-> vertex i): the outer outline
        counter-clockwise first, then the holes clockwise (the island on the left of each).
    name : str
        Island name for error messages.

    Returns
    -------
    IslandPieces
        With 2h cuts and h + 1 pieces for h holes (one piece, the outer loop, without holes).

    Raises ``ValueError`` if a hole has no pair of cuts (straight or with one bend) valid in both
    shapes in any of the tried orders.
    """
    isl = _Island(source_loops, target_loops)
    n = len(isl.S)
    loops = [np.arange(isl.start[k], isl.start[k + 1]) for k in range(len(source_loops))]
    holes = list(range(1, len(source_loops)))
    # nearest holes first (smallest straight distance to the outer outline, summed over the shapes);
    # when a hole gets stuck behind the cuts of the holes before it, start again with it first
    if holes:
        near = [_candidates(isl, k, [0], np.zeros(n, dtype=bool))[2].min() for k in holes]
        holes = [holes[i] for i in np.argsort(near, kind="stable")]
    # (or, if it was first already, last: then it may be joined to the other holes)
    chosen, stuck = _cut_holes(isl, holes)
    for _ in range(len(holes)):
        if stuck is None:
            break
        rest = [h for h in holes if h != stuck]
        holes = rest + [stuck] if holes[0] == stuck else [stuck] + rest
        chosen, stuck = _cut_holes(isl, holes)
    if stuck is not None:
        raise ValueError(f"{name}: hole {stuck - 1} cannot be joined to the outline by two cuts that lie "
                         f"inside both shapes; make the hole and its surroundings more alike in the two shapes")
    # cut points after the outline vertices
    S, G, cuts = [isl.S], [isl.G], []
    nxt_id = n
    for v, w, ms, mg, b in chosen:
        ps, pg = _cut_points(isl, v, w, ms, mg, b)
        S.append(ps)
        G.append(pg)
        cuts.append(Cut(ends=(v, w), inner=np.arange(nxt_id, nxt_id + len(ps))))
        nxt_id += len(ps)
    S, G = np.vstack(S), np.vstack(G)
    faces = _trace_faces(n, isl.nxt, cuts)
    expect = len(source_loops)
    if len(faces) != expect:
        raise RuntimeError(f"{name}: internal error: {len(faces)} pieces from {len(cuts)} cuts, expected {expect}")
    for f in faces:
        if len(np.unique(f)) != len(f) or _signed_area(S[f]) <= 0 or _signed_area(G[f]) <= 0:
            raise RuntimeError(f"{name}: internal error: a piece between the cuts is not a simple "
                               f"counter-clockwise polygon")
    return IslandPieces(source_points=S, target_points=G, loops=loops, cuts=cuts, pieces=faces)
