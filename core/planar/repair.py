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
from .triangulate import triangle_angles

__all__ = ["repair_bad_triangles"]


def _both_quality(P, Q, T):
    """Per-triangle smallest angle (radians) over both shapes."""
    return np.minimum(min_angles(P, T), min_angles(Q, T))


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
    sub, _ = flip_pass(p, q, sub, max_rounds=10)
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
    q2 = _both_quality(P2, Q2, T2)
    old = q[region[:len(P)][T].any(axis=1)].min()
    new = q2[region[T2].any(axis=1)].min()
    if new > old + 1e-9 and q2.min() >= q.min() - 1e-12:
        return P2, Q2, T2
    return None


def repair_bad_triangles(P, Q, T, n_boundary, angle=10.0, *, max_trials=60, seed=0, report=None,
                         compiled=False):
    """Raise the triangles below ``angle`` (degrees, in either shape) by compatible splits of an
    edge at their smallest corner (see the module docstring).  Boundary vertices never move and
    the boundary edges are never split, so the outlines are untouched; a triangle whose two edges
    at its smallest corner are both boundary edges is a sharp corner of the outline, which no
    triangulation can open.  At most ``max_trials`` splits are tried.  ``report`` (a dict,
    optional) receives ``trials`` and ``splits``; ``compiled``: the compiled smoothing kernel.
    Returns (P, Q, T)."""
    lim = np.radians(angle)
    rng = np.random.default_rng(seed)
    stuck = set()
    trials = splits = 0
    while trials < max_trials:
        q = _both_quality(P, Q, T)
        bad = np.nonzero(q < lim)[0]
        bad = bad[np.argsort(q[bad])]
        pick = next((t for t in bad.tolist() if tuple(sorted(T[t].tolist())) not in stuck), None)
        if pick is None:
            break
        rows = interior_edges(T)
        lo, hi = np.minimum(rows[2], rows[3]), np.maximum(rows[2], rows[3])
        done = False
        for u, v in _edges_at_worst_corner(P, Q, T[pick]):
            hit = np.nonzero((lo == min(u, v)) & (hi == max(u, v)))[0]
            if len(hit) == 0 or trials >= max_trials:
                continue      # a boundary edge: cannot be opened by a split
            trials += 1
            out = _try_split(P, Q, T, n_boundary, q, rows, int(hit[0]), rng, compiled)
            if out is not None:
                P, Q, T = out
                splits += 1
                done = True
                break
        if not done:
            stuck.add(tuple(sorted(T[pick].tolist())))
    if report is not None:
        report.update(trials=trials, splits=splits)
    return P, Q, T
