"""The compatible-triangulation record and the mesh queries shared by the planar stages.

Naming across the planar pipeline: ``P`` and ``Q`` are the (k, 2) vertex positions of the source
and the target shape, ``T`` the (m, 3) triangles they share, ``X`` the positions of one shape
when a function works on either.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .contours import signed_area
from .triangulate import edge_adjacency, signed_areas, triangle_angles

__all__ = [
    "CompatibleTriangulation",
    "check_compatible",
    "independent_edges",
    "interior_edges",
    "min_angles",
    "near_vertices",
]


@dataclass
class CompatibleTriangulation:
    """Two triangulations with the same connectivity.

    ``source_points`` (k, 2), ``target_points`` (k, 2), ``triangles`` (m, 3) counter-clockwise in
    both shapes; ``boundary`` = ``arange(n_boundary)``: the boundary vertices come first, in
    counter-clockwise order, vertex i of the source corresponding to vertex i of the target.
    ``input_vertices`` (n_input,): the vertex of each input polygon vertex, in the input order
    (long boundary edges are split, so the boundary may have more vertices than the input;
    default ``boundary``).  ``n_steiner`` counts the interior vertices; ``stats`` holds timings
    and angle figures."""
    source_points: np.ndarray
    target_points: np.ndarray
    triangles: np.ndarray
    boundary: np.ndarray
    n_steiner: int = 0
    stats: dict = field(default_factory=dict)
    input_vertices: np.ndarray | None = None

    def __post_init__(self):
        if self.input_vertices is None:
            self.input_vertices = np.asarray(self.boundary)

    @property
    def n_boundary(self):
        return len(self.boundary)

    def interpolator(self, *, symmetric=True, **kwargs):
        """The ARAP morph of the two shapes (:class:`core.engine.ARAPInterpolator`, ``kwargs``
        passed on).  Symmetric by default (paper §2.3, "blending the optimization problems from
        both directions"): 2D meshes are small, and on pairs whose one-directional morph flips
        triangles it usually flips none."""
        from ..engine import ARAPInterpolator
        return ARAPInterpolator(self.source_points, self.target_points, self.triangles,
                                symmetric=symmetric, **kwargs)

    def min_angle(self):
        """Smallest angle (degrees) over both shapes."""
        return float(np.degrees(min(triangle_angles(self.source_points, self.triangles).min(),
                                    triangle_angles(self.target_points, self.triangles).min())))


# --------------------------------------------------------------------------- quality helpers
def min_angles(X, T):
    """Per-triangle minimum angle (radians); 0 for non-positive triangles."""
    ang = triangle_angles(X, T).min(axis=1)
    return np.where(signed_areas(X, T) > 0, ang, 0.0)


def check_compatible(ct_or_src, target=None, triangles=None, n_boundary=None):
    """Raise ``AssertionError`` unless the triangulation is valid in both shapes: every triangle
    positive (area above 1e-12 * diagonal^2, the threshold of ARAPInterpolator), triangle areas
    summing to the polygon area, boundary edges exactly the polygon edges.  Returns the minimum angle in degrees."""
    if target is None:
        ct = ct_or_src
        P, Q, T, nb = ct.source_points, ct.target_points, ct.triangles, ct.n_boundary
    else:
        P, Q, T, nb = ct_or_src, target, triangles, n_boundary
    diag2 = float(np.sum(np.ptp(np.vstack([P, Q]), axis=0) ** 2))
    for X in (P, Q):
        ar = signed_areas(X, T)
        # same degeneracy threshold as ARAPInterpolator (1e-12 * diagonal^2)
        assert ar.min() > 1e-12 * diag2, "a triangle is flipped or degenerate"
        A = signed_area(X[:nb])
        assert abs(ar.sum() - A) <= 1e-9 * abs(A), "triangle areas do not sum to the polygon area"
    nt, _ = edge_adjacency(T)
    tt, kk = np.nonzero(nt < 0)
    u = T[tt, kk]
    v = T[tt, (kk + 1) % 3]
    assert len(u) == nb, "boundary edge count differs from the polygon"
    assert np.all(u < nb) and np.all(v == (u + 1) % nb), "boundary edges are not the polygon edges"
    return float(np.degrees(min(min_angles(P, T).min(), min_angles(Q, T).min())))


def interior_edges(T):
    nt, ne = edge_adjacency(T)
    t0, k = np.nonzero(nt >= 0)
    t1 = nt[t0, k]
    keep = t0 < t1
    t0, k, t1 = t0[keep], k[keep], t1[keep]
    e1 = ne[t0, k]
    a = T[t0, k]
    b = T[t0, (k + 1) % 3]
    c = T[t0, (k + 2) % 3]
    d = T[t1, (e1 + 2) % 3]
    return t0, t1, a, b, c, d


def independent_edges(t0, t1, score, m):
    """Subset of candidate edges (triangle pairs t0, t1) with no triangle used twice, greedy by
    score (vectorised claim: every triangle keeps its best candidate)."""
    if len(score) == 0:
        return np.zeros(0, dtype=bool)
    order = np.argsort(score, kind="stable")
    best = np.full(m, -1)
    idx = np.arange(len(score))
    best[t0[order]] = idx[order]   # later (higher score) assignments win
    best2 = np.full(m, -1)
    best2[t1[order]] = idx[order]
    # a triangle may appear as t0 of one candidate and t1 of another: merge the two claims
    claim = np.full(m, -1)
    sc = np.full(m, -np.inf)
    for arr in (best, best2):
        has = arr >= 0
        s = np.where(has, score[np.maximum(arr, 0)], -np.inf)
        up = s > sc
        claim[up] = arr[up]
        sc[up] = s[up]
    return (claim[t0] == idx) & (claim[t1] == idx)


def near_vertices(T, verts, nv, rings=2):
    """Boolean mask of the vertices within ``rings`` triangle rings of ``verts``."""
    mark = np.zeros(nv, dtype=bool)
    mark[verts] = True
    for _ in range(rings):
        tm = mark[T].any(axis=1)
        mark[T[tm].ravel()] = True
    return mark
