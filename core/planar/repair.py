"""Repair of the worst triangles of a compatible triangulation by local edge splits (an addition
to the paper's smoothing, §3.1).

Vertex moves cannot open an angle whose two edges both stay: the smallest angle of a triangle
is bounded by the rays of its two edges at that corner, whatever is done inside the triangle.
Where the angle smoothing and the simultaneous flips are stuck, one of those two edges (an
interior one) is split at its midpoint in both shapes (collinear, so valid in both), the
neighbourhood is smoothed and flipped compatibly, and the split is kept only if it raises the
smallest angle of that neighbourhood over BOTH shapes.  One triangle at a time, worst first: a
handful of triangles per mesh, so the cost stays small.
"""
from __future__ import annotations

import numpy as np

from .compatible_mesh import interior_edges, min_angles, near_vertices
from .refinement import split_edges
from .smoothing import flip_pass, smooth_vertices
from .triangulate import signed_areas, triangle_angles

__all__ = ["repair_bad_triangles"]


def _both_quality(P, Q, T):
    """Per-triangle smallest angle (radians) over both shapes."""
    return np.minimum(min_angles(P, T), min_angles(Q, T))


def _quality_after(P, Q, T, q, P2, Q2, T2):
    """:func:`_both_quality` of (P2, Q2, T2) from ``q``, that of (P, Q, T), where T2 keeps the
    rows of T in place (some rewritten) and may append rows and vertices: recomputed only on the
    new or rewritten rows and on those with a vertex that moved in either shape (the others keep
    their corners and positions, so their quality is q's)."""
    m, nv = len(T), len(P)
    moved = np.ones(len(P2), dtype=bool)
    moved[:nv] = np.any(P2[:nv] != P, axis=1) | np.any(Q2[:nv] != Q, axis=1)
    redo = np.ones(len(T2), dtype=bool)
    redo[:m] = np.any(T2[:m] != T, axis=1) | moved[T2[:m]].any(axis=1)
    q2 = np.empty(len(T2))
    q2[:m] = q
    q2[redo] = _both_quality(P2, Q2, T2[redo])
    return q2


def _edges_at_worst_corner(P, Q, tri):
    """The two edges (u, v) of triangle ``tri`` at its smallest angle (in the shape where that
    angle is smallest), longer one first (its length in that shape)."""
    ang = np.stack([triangle_angles(P, tri[None])[0], triangle_angles(Q, tri[None])[0]])
    s, k = np.unravel_index(np.argmin(ang), ang.shape)
    X = P if s == 0 else Q
    w, nxt, prv = tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]
    edges = [(w, nxt), (w, prv)]
    edges.sort(key=lambda e: -float(np.linalg.norm(X[e[0]] - X[e[1]])))
    return edges


def _smooth_locally(P, Q, T, mov, rng, compiled):
    """Smoothing and flips (:mod:`.smoothing`) of the vertices ``mov`` (bool mask) on the submesh
    of their triangles only (the rest of the mesh does not change): (P, Q, T)."""
    tri = np.nonzero(mov[T].any(axis=1))[0]
    verts, sub = np.unique(T[tri], return_inverse=True)
    sub = sub.reshape(-1, 3)
    m = mov[verts]
    p = smooth_vertices(P[verts], sub, m, rng, sweeps=4, other=Q[verts], compiled=compiled)
    q = smooth_vertices(Q[verts], sub, m, rng, sweeps=4, other=p, compiled=compiled)
    sub, _ = flip_pass(p, q, sub, max_rounds=10, compiled=compiled)
    P, Q, T = P.copy(), Q.copy(), T.copy()
    P[verts], Q[verts], T[tri] = p, q, verts[sub]
    return P, Q, T


def _try_split(P, Q, T, n_boundary, q, edge_rows, e, rng, compiled):
    """Split interior edge row ``e`` of ``edge_rows`` and smooth around it; the new (P, Q, T) if
    that raises the smallest angle (both shapes) of the changed neighbourhood, else None."""
    t0, t1, a, b, c, d = edge_rows
    sel = np.array([e])
    P2, Q2, T2, mid = split_edges(P, Q, T, (t0[sel], t1[sel], a[sel], b[sel], c[sel], d[sel]))
    mov = near_vertices(T2, mid, len(P2), rings=2)
    mov[:n_boundary] = False
    P2, Q2, T2 = _smooth_locally(P2, Q2, T2, mov, rng, compiled)
    # moved vertices lie within 2 rings of the midpoint, flips stay on their triangles
    region = near_vertices(T2, mid, len(P2), rings=3)
    q2 = _quality_after(P, Q, T, q, P2, Q2, T2)
    old = q[region[:len(P)][T].any(axis=1)].min()
    new = q2[region[T2].any(axis=1)].min()
    if new > old + 1e-9 and q2.min() >= q.min() - 1e-12:
        return P2, Q2, T2
    return None


def _try_collapse(P, Q, T, n_boundary, q, x, w, rng, compiled):
    """Merge interior vertex ``x`` into its neighbour ``w`` (the edge (x, w) and its two
    triangles disappear) and smooth around w; the new (P, Q, T) if every triangle stays positive
    in both shapes, the link condition holds and the smallest angle (both shapes) of the
    neighbourhood rises, else None."""
    has_x, has_w = (T == x).any(axis=1), (T == w).any(axis=1)
    shared = has_x & has_w
    if shared.sum() != 2:
        return None
    ring = lambda m: set(T[m].ravel().tolist())  # noqa: E731
    if ring(has_x) & ring(has_w) != ring(shared):
        return None        # x and w have a common neighbour off their two triangles: a fold
    T2 = T[~shared]
    T2 = np.where(T2 == x, w, T2)
    moved = (T2 == w).any(axis=1)
    for X in (P, Q):
        scale = float(np.max(np.ptp(X, axis=0)))
        if signed_areas(X, T2[moved]).min() <= 1e-10 * scale * scale:
            return None
    T2 = T2 - (T2 > x)
    P2, Q2 = np.delete(P, x, axis=0), np.delete(Q, x, axis=0)
    w2 = w - (w > x)
    mov = near_vertices(T2, [w2], len(P2), rings=2)
    mov[:n_boundary] = False
    if mov.any():
        P2, Q2, T2 = _smooth_locally(P2, Q2, T2, mov, rng, compiled)
    q2 = _both_quality(P2, Q2, T2)
    old = q[near_vertices(T, [x, w], len(P), rings=3)[T].any(axis=1)].min()
    new = q2[near_vertices(T2, [w2], len(P2), rings=3)[T2].any(axis=1)].min()
    if new > old + 1e-9 and q2.min() >= q.min() - 1e-12:
        return P2, Q2, T2
    return None


def _boundary_edge(u, v, n_boundary):
    """(i, j) if u, v are consecutive boundary vertices (the mesh's boundary edge i -> j), else None."""
    if u >= n_boundary or v >= n_boundary:
        return None
    if (u + 1) % n_boundary == v:
        return u, v
    if (v + 1) % n_boundary == u:
        return v, u
    return None


def _try_boundary_split(P, Q, T, n_boundary, q, edge, w, rng, compiled):
    """Insert a boundary vertex on boundary edge ``edge`` = (i, j) at the same fraction in both
    shapes (collinear: the outlines do not change), as vertex i + 1, fan its triangle, flip and
    smooth around it.  Two fractions are tried: the midpoint, and where the piece at the corner
    ``w`` becomes as long as w's other boundary edge in the shape where it is worse.  The new
    (P, Q, T, k) if that raises the smallest angle (both shapes) of the neighbourhood, else None."""
    i, j = edge
    n = n_boundary
    other = (w - 1) % n if w == i else (w + 1) % n       # w's other boundary neighbour
    fracs = [0.5]
    for X in (P, Q):
        ratio = np.linalg.norm(X[other] - X[w]) / max(np.linalg.norm(X[j] - X[i]), 1e-300)
        f = float(np.clip(ratio, 0.2, 0.8))
        fracs.append(f if w == i else 1.0 - f)
    k = i + 1                                            # the new vertex (after i; n if j == 0)
    r, c = np.nonzero((T == i) & (np.roll(T, -1, axis=1) == j))
    if len(r) != 1:
        return None
    row = T[r[0]]
    apex = row[(c[0] + 2) % 3]
    best = None
    old = q[near_vertices(T, [i, j], len(P), rings=3)[T].any(axis=1)].min()
    for f in sorted(set(round(x, 6) for x in fracs)):
        P2 = np.insert(P, k, P[i] + f * (P[j] - P[i]), axis=0)
        Q2 = np.insert(Q, k, Q[i] + f * (Q[j] - Q[i]), axis=0)
        T2 = T + (T >= k)
        ii, jj, aa = (x + (x >= k) for x in (i, j, apex))
        T2[r[0]] = [ii, k, aa]
        T2 = np.vstack([T2, [[k, jj, aa]]])
        mov = near_vertices(T2, [k], len(P2), rings=2)
        mov[:n + 1] = False
        if mov.any():
            P2, Q2, T2 = _smooth_locally(P2, Q2, T2, mov, rng, compiled)
        else:
            T2, _ = flip_pass(P2, Q2, T2, max_rounds=10, around=(T2 == k).any(axis=1), compiled=compiled)
        q2 = _both_quality(P2, Q2, T2)
        new = q2[near_vertices(T2, [k], len(P2), rings=3)[T2].any(axis=1)].min()
        if new > old + 1e-9 and q2.min() >= q.min() - 1e-12 and (best is None or new > best[0]):
            best = (new, P2, Q2, T2)
    return None if best is None else (*best[1:], k)


def repair_bad_triangles(P, Q, T, n_boundary, angle=10.0, *, max_trials=60, seed=0, report=None,
                         compiled=False, split_boundary=False):
    """Raise the triangles below ``angle`` (degrees, in either shape), worst first: for the two
    edges at a bad triangle's smallest corner, split an interior edge at its midpoint, or merge
    its interior end into the corner (a compatible collapse), or - with ``split_boundary`` -
    insert a boundary vertex on a boundary edge (same fraction in both shapes: the outlines do
    not change); each kept only if it raises the smallest angle around it in both shapes (see the
    module docstring).  Boundary vertices never move.  A triangle whose two edges at its
    smallest corner are both boundary edges sits in a sharp corner of the outline, which no
    triangulation can open.  At most ``max_trials`` moves are tried.  ``report`` (a dict,
    optional) receives ``trials``, ``splits``, ``collapses``, ``boundary_splits``;
    ``compiled``: the compiled smoothing kernel.

    Returns (P, Q, T, n_boundary, new): ``new`` (bool, per output boundary vertex) marks the
    inserted boundary vertices (all False without ``split_boundary``)."""
    lim = np.radians(angle)
    rng = np.random.default_rng(seed)
    stuck = set()
    new_b = np.zeros(n_boundary, dtype=bool)
    count = dict(trials=0, splits=0, collapses=0, boundary_splits=0)

    def attempts(pick, q, rows):
        """The moves for triangle ``pick``, cheapest first, each a thunk giving the new mesh."""
        lo, hi = np.minimum(rows[2], rows[3]), np.maximum(rows[2], rows[3])
        edges = _edges_at_worst_corner(P, Q, T[pick])
        w = int(np.intersect1d(edges[0], edges[1])[0])
        for u, v in edges:
            hit = np.nonzero((lo == min(u, v)) & (hi == max(u, v)))[0]
            if len(hit):
                yield "splits", lambda e=int(hit[0]): _try_split(P, Q, T, n_boundary, q, rows, e, rng, compiled)
        for u, v in edges:
            x, y = (v, u) if v >= n_boundary else (u, v)
            if x >= n_boundary:
                yield "collapses", lambda x=x, y=y: _try_collapse(P, Q, T, n_boundary, q, x, y, rng, compiled)
        if split_boundary:
            for u, v in edges:
                be = _boundary_edge(u, v, n_boundary)
                if be is not None:
                    yield "boundary_splits", lambda be=be: _try_boundary_split(P, Q, T, n_boundary, q, be, w,
                                                                               rng, compiled)

    q = None                      # the quality of the current mesh, kept while no move is taken
    while count["trials"] < max_trials:
        if q is None:
            q = _both_quality(P, Q, T)
        bad = np.nonzero(q < lim)[0]
        bad = bad[np.argsort(q[bad])]
        pick = next((t for t in bad.tolist() if tuple(sorted(T[t].tolist())) not in stuck), None)
        if pick is None:
            break
        done = False
        for kind, attempt in attempts(pick, q, interior_edges(T)):
            if count["trials"] >= max_trials:
                break
            count["trials"] += 1
            out = attempt()
            if out is None:
                continue
            count[kind] += 1
            done = True
            q = None
            if kind == "boundary_splits":
                P, Q, T, k = out
                new_b = np.insert(new_b, k, True)
                n_boundary += 1
                stuck.clear()          # vertex ids from k on moved up by one
            else:
                P, Q, T = out
            break
        if not done:
            stuck.add(tuple(sorted(T[pick].tolist())))
    if report is not None:
        report.update(count)
    return P, Q, T, n_boundary, new_b
