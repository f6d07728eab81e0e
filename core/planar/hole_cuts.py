"""Compatible cuts that split an island with holes into simple polygons.

The paper's compatible triangulation (§3.1) is for two simple polygons.  An island with h holes
is made of simple pieces first: every hole gets two straight cuts, each from one of its vertices
to a vertex of the outer outline or of a hole that is already cut, chosen at CORRESPONDING
vertices of the matched outlines (vertex i of the source outline <-> vertex i of the target
outline), so the same cut exists in both shapes.  A cut is admissible only if it is valid in
both shapes: it leaves both end vertices into the island's interior and touches no outline edge
and no other cut.  The 2h cuts give h + 1 faces (each hole adds two cuts to a connected,
bridgeless cut graph: the first joins it to the rest, the second splits a face), every face a
simple polygon with the same vertex sequence in both shapes, ready for
:func:`core.planar.compatible.compatible_triangulation`.

Each cut is pre-split into the same number of collinear points in both shapes (about the local
outline spacing), so the two pieces along a cut share exactly the same boundary vertices and
weld without cracks.

Choice of the cuts: per hole, the pair of admissible cuts of least cost, where the cost of a cut
is its length in both shapes (each relative to the island's sqrt(area)) plus penalties for
small angles with the outline at its ends and for passing close to other outline vertices, and
the pair cost adds a penalty when the two cuts leave the hole close to each other (both pieces
should get a fair share of the hole's outline).
Holes are cut nearest-first.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .mesh_measures import polygon_area as _signed_area

__all__ = ["Cut", "IslandPieces", "cut_island"]

_TOP = 160             # admissible candidates kept per hole for the pair choice
_MIN_SEP = 0.3         # preferred separation of a hole's two cuts (fraction of its perimeter)
_MIN_ANGLE = np.radians(30.0)   # cuts at smaller angles to the outline are penalised


@dataclass
class Cut:
    """A straight cut between outline vertices ``ends`` (global ids); ``inner`` are the ids of
    its pre-split points in order from ``ends[0]`` to ``ends[1]``."""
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


def _in_cone(X, prv, nxt, v, w):
    """Segment v -> w leaves vertex v into the region on the left of its loop (O'Rourke's InCone
    test, vectorised over index arrays)."""
    a0, a, a1, b = X[prv[v]], X[v], X[nxt[v]], X[w]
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


def _end_angles(X, prv, nxt, v, w):
    """Smallest angle between segment v -> w and the two outline edges at v."""
    d = X[w] - X[v]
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


def _admissible(isl, V, W, cuts_s, cuts_g):
    """Which candidate cuts V[k] - W[k] are valid in both shapes (leave both ends into the
    island, touch no outline edge other than at their ends, touch no chosen cut), and their
    penalty for small angles with the outline at the ends."""
    ok = np.ones(len(V), dtype=bool)
    pen = np.zeros(len(V))
    e0 = np.arange(len(isl.S))
    e1 = isl.nxt

    def incident(k):   # outline edges at a cut's ends: covered by the cone test
        v, w = V[k, None], W[k, None]
        return (e0[None] == v) | (e1[None] == v) | (e0[None] == w) | (e1[None] == w)
    for (key, X), segs in zip(isl.shapes(), (cuts_s, cuts_g)):
        tol = 1e-12 * isl.scale[key] ** 2
        ok &= _in_cone(X, isl.prv, isl.nxt, V, W) & _in_cone(X, isl.prv, isl.nxt, W, V)
        idx = np.nonzero(ok)[0]
        sub_v, sub_w = V[idx], W[idx]
        ok[idx[_touching(X[sub_v], X[sub_w], X[e0], X[e1], tol,
                         skip=lambda k: incident(idx[k]))]] = False
        if segs:
            idx = np.nonzero(ok)[0]
            C, D = np.array([c[0] for c in segs]), np.array([c[1] for c in segs])
            ok[idx[_touching(X[V[idx]], X[W[idx]], C, D, tol)]] = False
        for a, b in ((V, W), (W, V)):
            ang = _end_angles(X, isl.prv, isl.nxt, a, b)
            pen += np.maximum(0.0, _MIN_ANGLE - ang) / _MIN_ANGLE
    return ok, pen


def _clearance_penalty(isl, V, W):
    """Penalty for cuts V[k] - W[k] passing closer than half the local outline spacing to an
    outline vertex other than their ends (such a vertex forces thin triangles), in either shape."""
    pen = np.zeros(len(V))
    for key, X in isl.shapes():
        a, d = X[V], X[W] - X[V]
        rel = X[None, :, :] - a[:, None, :]                               # (k, n, 2)
        t = np.clip((rel * d[:, None]).sum(-1) / (d * d).sum(-1)[:, None], 0.0, 1.0)
        dist = np.linalg.norm(rel - t[..., None] * d[:, None], axis=-1)
        idx = np.arange(len(X))[None]
        ends = (idx == V[:, None]) | (idx == W[:, None]) | (idx == isl.nxt[V][:, None]) | \
            (idx == isl.prv[V][:, None]) | (idx == isl.nxt[W][:, None]) | (idx == isl.prv[W][:, None])
        clear = np.where(ends, np.inf, dist / (0.5 * isl.h[key][None])).min(axis=1)
        pen += np.maximum(0.0, 1.0 - clear)
    return pen


def _pair_cross(X, V, W, tol):
    """(k, k) matrix: candidate cuts k and l touch or cross (ends are distinct vertices)."""
    a, b = X[V], X[W]
    p, q = a[:, None], b[:, None]
    r, t = a[None, :], b[None, :]

    def sgn(x):
        return np.where(np.abs(x) <= tol, 0.0, np.sign(x))
    return ((sgn(_orient(p, q, r)) * sgn(_orient(p, q, t)) <= 0)
            & (sgn(_orient(r, t, p)) * sgn(_orient(r, t, q)) <= 0))


def _cyc(d):
    d = np.abs(d) % 1.0
    return np.minimum(d, 1.0 - d)


def _choose_pair(isl, V, W, cost):
    """Best pair (k, l) of candidate cuts for one hole: distinct ends, not crossing in either
    shape, least total cost plus a penalty when they leave the hole (or reach the same loop)
    close to each other.  None if no pair exists."""
    n = len(V)
    total = cost[:, None] + cost[None, :]
    ok = (V[:, None] != V[None, :]) & (W[:, None] != W[None, :]) & ~np.eye(n, dtype=bool)
    for key, X in isl.shapes():
        ok &= ~_pair_cross(X, V, W, 1e-12 * isl.scale[key] ** 2)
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


def _cut_points(isl, v, w):
    """Pre-split points of cut v - w: as many segments as the local outline spacing needs in the
    denser shape, at the same fractions in both shapes."""
    m = 1
    for key, X in isl.shapes():
        h = 0.5 * (isl.h[key][v] + isl.h[key][w])
        m = max(m, int(np.ceil(np.linalg.norm(X[w] - X[v]) / max(h, 1e-300) - 1e-9)))
    f = (np.arange(1, m) / m)[:, None]
    return isl.S[v] + f * (isl.S[w] - isl.S[v]), isl.G[v] + f * (isl.G[w] - isl.G[v])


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

    Raises ``ValueError`` if a hole has no pair of straight cuts valid in both shapes.
    """
    isl = _Island(source_loops, target_loops)
    n = len(isl.S)
    loops = [np.arange(isl.start[k], isl.start[k + 1]) for k in range(len(source_loops))]
    holes = list(range(1, len(source_loops)))
    used = np.zeros(n, dtype=bool)
    cut_s, cut_g, chosen = [], [], []
    connected = [0]
    # nearest holes first (smallest straight distance to the outer outline, summed over the shapes)
    if holes:
        near = [_candidates(isl, k, [0], used)[2].min() for k in holes]
        holes = [holes[i] for i in np.argsort(near, kind="stable")]
    while holes:
        progress = False
        for k in list(holes):
            V, W, cost = _candidates(isl, k, connected, used)
            order = np.argsort(cost, kind="stable")
            V, W, cost = V[order], W[order], cost[order]
            found = None
            good, good_cost = [], []
            for s in range(0, len(V), 4 * _TOP):   # validate in cost order until _TOP admissible
                sl = slice(s, s + 4 * _TOP)
                ok, pen = _admissible(isl, V[sl], W[sl], cut_s, cut_g)
                good.append(np.arange(s, s + len(ok))[ok])
                good_cost.append((cost[sl] + pen)[ok])
                if sum(len(g) for g in good) >= _TOP:
                    break
            good, good_cost = np.concatenate(good), np.concatenate(good_cost)
            top = np.argsort(good_cost, kind="stable")[:_TOP]
            good, good_cost = good[top], good_cost[top] + _clearance_penalty(isl, V[good[top]], W[good[top]])
            pair = _choose_pair(isl, V[good], W[good], good_cost) if len(good) >= 2 else None
            if pair is not None:
                found = [(int(V[good[j]]), int(W[good[j]])) for j in pair]
            if found is None:
                continue
            for v, w in found:
                used[v] = used[w] = True
                cut_s.append((isl.S[v], isl.S[w]))
                cut_g.append((isl.G[v], isl.G[w]))
                chosen.append((v, w))
            connected.append(k)
            holes.remove(k)
            progress = True
        if not progress:
            raise ValueError(f"{name}: hole {holes[0] - 1} cannot be joined to the outline by two straight cuts "
                             f"that lie inside both shapes; make the hole and its surroundings more alike "
                             f"in the two shapes")
    # cut points after the outline vertices
    S, G, cuts = [isl.S], [isl.G], []
    nxt_id = n
    for v, w in chosen:
        ps, pg = _cut_points(isl, v, w)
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
