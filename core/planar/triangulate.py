"""Triangulations of a single simple polygon: ear clipping and constrained Delaunay.

Paper §3.1: "we apply Delaunay triangulations ... as the initial triangulation since Delaunay
triangulations maximize the minimum interior angle and, thus, avoid skinny triangles ... Delaunay
triangulations are unique, and similar regions in the shapes will result in similar
triangulations."  Fig. 7 compares this with ear clipping ("ear-capping"), which is provided too.

* :func:`ear_clipping` - O(n^2) ear clipping (vectorised ear test), boundary vertices only.
* :func:`lawson_flip` - Lawson's edge flips towards the constrained Delaunay triangulation
  (boundary edges are never flipped).
* :func:`constrained_delaunay` - ear clipping followed by Lawson flips = the CDT of the polygon
  (no Steiner points).  Written here; no Triangle / Shewchuk code.
* :func:`edge_adjacency`, :func:`triangle_angles`, :func:`min_angle`, :func:`signed_areas` -
  small vectorised mesh helpers used by the rest of the 2D pipeline.

Input polygons are (n, 2) counter-clockwise simple outlines (see :func:`core.contours.clean_polygon`);
triangles are returned as (n - 2, 3) int arrays of vertex indices, counter-clockwise.
"""
from __future__ import annotations

import numpy as np

__all__ = [
    "ear_clipping",
    "lawson_flip",
    "constrained_delaunay",
    "triangulate_polygon",
    "edge_adjacency",
    "signed_areas",
    "triangle_angles",
    "min_angle",
]


# --------------------------------------------------------------------------- helpers
def signed_areas(points, tris):
    """Signed area of each triangle (positive = counter-clockwise)."""
    p = np.asarray(points, dtype=float)
    t = np.asarray(tris, dtype=int)
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))


_NEXT, _PREV = [1, 2, 0], [2, 0, 1]     # the corners after and before each corner


def triangle_angles(points, tris):
    """(m, 3) interior angles in radians; column k is the angle at vertex ``tris[:, k]``."""
    p = np.asarray(points, dtype=float)
    t = np.asarray(tris, dtype=int)
    x, y = p[:, 0][t], p[:, 1][t]              # (m, 3) corner coordinates
    ux, uy = x[:, _NEXT] - x, y[:, _NEXT] - y  # to next
    vx, vy = x[:, _PREV] - x, y[:, _PREV] - y  # to previous
    return np.arctan2(np.abs(ux * vy - uy * vx), ux * vx + uy * vy)


def min_angle(points, tris, degrees=True):
    """Smallest interior angle of the triangulation."""
    a = float(triangle_angles(points, tris).min())
    return np.degrees(a) if degrees else a


def edge_adjacency(tris):
    """Neighbour table of a triangle mesh.

    Edge k of triangle t runs from ``tris[t, k]`` to ``tris[t, (k + 1) % 3]``.  Returns ``nbr``
    (m, 3): the triangle across edge k, or -1 on the boundary, and ``nbr_edge`` (m, 3): the local
    index of the same edge in that neighbour.  Vectorised (sort of edge keys)."""
    t = np.asarray(tris, dtype=np.int64)
    m = len(t)
    a = t.ravel()
    b = np.roll(t, -1, axis=1).ravel()
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * (int(t.max()) + 1 if m else 1) + hi
    order = np.argsort(key, kind="stable")
    ks = key[order]
    same = np.nonzero(ks[1:] == ks[:-1])[0]
    nbr = np.full(3 * m, -1, dtype=np.int64)
    e1, e2 = order[same], order[same + 1]
    nbr[e1] = e2
    nbr[e2] = e1
    nbr_t = np.where(nbr >= 0, nbr // 3, -1).reshape(m, 3)
    nbr_e = np.where(nbr >= 0, nbr % 3, -1).reshape(m, 3)
    return nbr_t, nbr_e


# --------------------------------------------------------------------------- ear clipping
def ear_clipping(poly):
    """Ear-clipping triangulation of a counter-clockwise simple polygon (boundary vertices only).

    Each candidate ear is tested against all remaining non-convex vertices at once (numpy), so the
    Python loop runs O(n) times per sweep.  Collinear (180 deg) vertices are never ear tips and
    count as obstacles, so no zero-area triangle is produced."""
    p = np.asarray(poly, dtype=float)
    n = len(p)
    if n < 3:
        raise ValueError("ear_clipping: need at least 3 vertices")
    scale = float(np.max(np.ptp(p, axis=0)))
    eps = 1e-14 * scale * scale
    nxt = list(range(1, n)) + [0]
    prv = [n - 1] + list(range(n - 1))
    X, Y = p[:, 0], p[:, 1]

    def cross(i):
        a, b = prv[i], nxt[i]
        return (X[i] - X[a]) * (Y[b] - Y[i]) - (Y[i] - Y[a]) * (X[b] - X[i])

    nonconvex = np.zeros(n, dtype=bool)
    pa = np.roll(p, 1, axis=0)
    pb = np.roll(p, -1, axis=0)
    cr0 = (p[:, 0] - pa[:, 0]) * (pb[:, 1] - p[:, 1]) - (p[:, 1] - pa[:, 1]) * (pb[:, 0] - p[:, 0])
    nonconvex[:] = cr0 <= eps
    alive = np.ones(n, dtype=bool)

    def is_ear(i):
        if nonconvex[i]:
            return False
        a, b = prv[i], nxt[i]
        cand = np.nonzero(nonconvex & alive)[0]
        if len(cand) == 0:
            return True
        cand = cand[(cand != a) & (cand != b)]
        if len(cand) == 0:
            return True
        px, py = X[cand], Y[cand]
        ax, ay, bx, by, cx, cy = X[a], Y[a], X[i], Y[i], X[b], Y[b]
        d1 = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        d2 = (cx - bx) * (py - by) - (cy - by) * (px - bx)
        d3 = (ax - cx) * (py - cy) - (ay - cy) * (px - cx)
        inside = (d1 >= -eps) & (d2 >= -eps) & (d3 >= -eps)
        return not inside.any()

    tris = []

    def clip(v):
        """Cut the ear at v; returns its previous neighbour."""
        a, b = prv[v], nxt[v]
        tris.append((a, v, b))
        alive[v] = False
        nxt[a], prv[b] = b, a
        nonconvex[a] = cross(a) <= eps
        nonconvex[b] = cross(b) <= eps
        return a, b

    remaining = n
    i = 0
    misses = 0
    while remaining > 3:
        if is_ear(i):
            a, b = clip(i)
            i = a if not nonconvex[a] else b
            misses = 0
            remaining -= 1
        else:
            i = nxt[i]
            misses += 1
            if misses > remaining:
                # numerical trouble: clip the most convex remaining vertex anyway
                idx = np.nonzero(alive)[0]
                i, _ = clip(max(idx, key=cross))
                misses = 0
                remaining -= 1
    i = int(np.nonzero(alive)[0][0])
    tris.append((prv[i], i, nxt[i]))
    return np.asarray(tris, dtype=np.int64)


# --------------------------------------------------------------------------- Lawson flips
def _incircle(ax, ay, bx, by, cx, cy, dx, dy):
    """> 0 when d is clearly inside the circumcircle of the counter-clockwise triangle abc
    (relative tolerance, so near-cocircular quads never flip back and forth)."""
    adx, ady = ax - dx, ay - dy
    bdx, bdy = bx - dx, by - dy
    cdx, cdy = cx - dx, cy - dy
    ad = adx * adx + ady * ady
    bd = bdx * bdx + bdy * bdy
    cd = cdx * cdx + cdy * cdy
    det = adx * (bdy * cd - bd * cdy) - ady * (bdx * cd - bd * cdx) + ad * (bdx * cdy - bdy * cdx)
    perm = ((abs(bdx * cdy) + abs(bdy * cdx)) * ad + (abs(cdx * ady) + abs(cdy * adx)) * bd
            + (abs(adx * bdy) + abs(ady * bdx)) * cd)
    return det - 1e-10 * perm


def lawson_flip(points, tris, *, fixed_edges=None, max_flips=None):
    """Flip interior edges until every one is locally Delaunay (Lawson's algorithm).

    Boundary edges (edges with one triangle) are never flipped; for a triangulation of a simple
    polygon that uses its vertices only, the result is its constrained Delaunay triangulation.
    ``fixed_edges`` optionally lists more edges (pairs) that must not be flipped.
    Returns a new (m, 3) array; triangle count and orientation are preserved."""
    p = np.asarray(points, dtype=float)
    T = np.asarray(tris, dtype=np.int64).copy()
    m = len(T)
    if m < 2:
        return T
    nbr_t, nbr_e = edge_adjacency(T)
    X = p[:, 0].tolist()
    Y = p[:, 1].tolist()
    scale = float(np.max(np.ptp(p, axis=0)))
    eps_or = 1e-15 * scale ** 2
    tl = T.tolist()
    nt = nbr_t.tolist()
    ne = nbr_e.tolist()
    fixed = set()
    if fixed_edges is not None:
        for a, b in fixed_edges:
            fixed.add((min(a, b), max(a, b)))
    stack = [(t, k) for t in range(m) for k in range(3) if nt[t][k] > t]
    if max_flips is None:
        max_flips = 50 * m * m + 1000
    flips = 0

    def orient(i, j, k):
        return (X[j] - X[i]) * (Y[k] - Y[i]) - (Y[j] - Y[i]) * (X[k] - X[i])

    while stack and flips < max_flips:
        t0, k = stack.pop()
        t1 = nt[t0][k]
        if t1 < 0:
            continue
        a, b, c = tl[t0][k], tl[t0][(k + 1) % 3], tl[t0][(k + 2) % 3]
        mloc = ne[t0][k]
        d = tl[t1][(mloc + 2) % 3]
        if fixed and (min(a, b), max(a, b)) in fixed:
            continue
        if _incircle(X[a], Y[a], X[b], Y[b], X[c], Y[c], X[d], Y[d]) <= 0.0:
            continue
        if orient(c, a, d) <= eps_or or orient(d, b, c) <= eps_or:
            continue
        # neighbours across the four outer edges
        n_bc, e_bc = nt[t0][(k + 1) % 3], ne[t0][(k + 1) % 3]
        n_ca, e_ca = nt[t0][(k + 2) % 3], ne[t0][(k + 2) % 3]
        n_ad, e_ad = nt[t1][(mloc + 1) % 3], ne[t1][(mloc + 1) % 3]
        n_db, e_db = nt[t1][(mloc + 2) % 3], ne[t1][(mloc + 2) % 3]
        # t0 = (c, a, d): edges ca, ad, dc ; t1 = (d, b, c): edges db, bc, cd
        tl[t0] = [c, a, d]
        tl[t1] = [d, b, c]
        nt[t0] = [n_ca, n_ad, t1]
        ne[t0] = [e_ca, e_ad, 2]
        nt[t1] = [n_db, n_bc, t0]
        ne[t1] = [e_db, e_bc, 2]
        if n_ad >= 0:
            nt[n_ad][e_ad], ne[n_ad][e_ad] = t0, 1
        if n_bc >= 0:
            nt[n_bc][e_bc], ne[n_bc][e_bc] = t1, 1
        if n_ca >= 0:
            ne[n_ca][e_ca] = 0
        if n_db >= 0:
            ne[n_db][e_db] = 0
        flips += 1
        stack.extend(((t0, 0), (t0, 1), (t1, 0), (t1, 1)))
    return np.asarray(tl, dtype=np.int64)


def constrained_delaunay(poly):
    """Constrained Delaunay triangulation of a counter-clockwise simple polygon (paper §3.1,
    "Delaunay triangulations as the initial triangulation"): ear clipping, then Lawson flips of
    interior edges.  Uses the polygon vertices only."""
    p = np.asarray(poly, dtype=float)
    return lawson_flip(p, ear_clipping(p))


def triangulate_polygon(poly, method="delaunay"):
    """``method`` = ``"delaunay"`` (constrained Delaunay) or ``"ear"`` (ear clipping)."""
    if method in ("delaunay", "cdt"):
        return constrained_delaunay(poly)
    if method in ("ear", "ears", "ear_clipping"):
        return ear_clipping(poly)
    raise ValueError(f"unknown triangulation method {method!r}")
