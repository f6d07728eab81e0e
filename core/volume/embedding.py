"""Embedding of surface points in a tetrahedral mesh (barycentric coordinates).

fTetWild does not keep the input vertices (it fits a new surface inside an envelope), so the
input surface is carried by the tet mesh the way a cage carries a model: every surface vertex
``p`` is written as ``p = sum_j b_j x_{tet[j]} + r`` with barycentric coordinates ``b`` (summing
to 1) in a tetrahedron of the mesh and a residual ``r`` that is zero for points inside the mesh.

Search (vectorised): a :class:`scipy.spatial.cKDTree` over tet centroids gives ``k`` candidate
tets per point; barycentric coordinates are computed for all candidates at once from the
precomputed inverse edge matrices and the first candidate containing the point wins.  Points with
no containing candidate are retried with a larger ``k``; the remaining ones lie (just) outside the
mesh and use the candidate tet closest to them, with *extrapolated* (affine) coordinates when the
point is within about one tet size of it, otherwise *clamped* coordinates (projected onto the tet)
so far-away points do not amplify the tet deformation.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


@dataclass
class Embedding:
    """Barycentric embedding of ``n`` points in a tet mesh with ``N`` vertices."""

    tet_index: np.ndarray  # (n,) int64: containing / nearest tet
    bary: np.ndarray  # (n, 4) float64, rows sum to 1
    inside: np.ndarray  # (n,) bool: point lies in its tet (up to tolerance)
    clamped: np.ndarray  # (n,) bool: coordinates were clamped (point far outside)
    n_tet_points: int

    def matrix(self, tets: np.ndarray) -> sp.csr_matrix:
        """Sparse (n, N) matrix ``B`` with ``B @ tet_points`` = embedded positions."""
        n = self.tet_index.shape[0]
        rows = np.repeat(np.arange(n), 4)
        cols = np.asarray(tets)[self.tet_index].ravel()
        return sp.csr_matrix((self.bary.ravel(), (rows, cols)), shape=(n, self.n_tet_points))

    def apply(self, tet_points: np.ndarray, tets: np.ndarray) -> np.ndarray:
        """Embedded positions ``sum_j b_j x_{tet[j]}`` for tet vertex positions ``tet_points``."""
        corners = tet_points[np.asarray(tets)[self.tet_index]]  # (n, 4, 3)
        return np.einsum("nk,nkd->nd", self.bary, corners)


def _inverse_edge_matrices(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    P = points[tets]
    D = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0], P[:, 3] - P[:, 0]], axis=2)  # columns
    return np.linalg.inv(D)


def _bary_candidates(q, cand, origin, Minv):
    """Barycentric coordinates of points ``q`` (n,3) in candidate tets ``cand`` (n,k) -> (n,k,4)."""
    rel = q[:, None, :] - origin[cand]  # (n,k,3)
    b123 = np.einsum("nkij,nkj->nki", Minv[cand], rel)
    b0 = 1.0 - b123.sum(axis=2, keepdims=True)
    return np.concatenate([b0, b123], axis=2)


def _clamp_bary(b: np.ndarray) -> np.ndarray:
    c = np.clip(b, 0.0, None)
    s = c.sum(axis=-1, keepdims=True)
    return c / np.where(s > 0, s, 1.0)


#: Points searched at a time by :func:`embed_points`.
CHUNK = 8192


@dataclass
class _Search:
    """The candidate search of :func:`embed_points` for a set of points, filling the shared result
    arrays (containing tet and coordinates, or the nearest candidate so far)."""

    q: np.ndarray
    P: np.ndarray
    T: np.ndarray
    origin: np.ndarray
    Minv: np.ndarray
    tree: cKDTree
    inside_tol: float
    tet_index: np.ndarray
    bary: np.ndarray
    best_cand: np.ndarray
    best_b: np.ndarray
    best_dist: np.ndarray

    def run(self, pending: np.ndarray, kk: int, widest: int) -> np.ndarray:
        """Search ``pending`` with ``kk`` candidates, then 4x as many up to ``widest``; returns the
        points found in no candidate."""
        q, P, T = self.q, self.P, self.T
        while pending.size:
            _, cand = self.tree.query(q[pending], k=kk)
            cand = np.asarray(cand).reshape(pending.size, kk)
            B = _bary_candidates(q[pending], cand, self.origin, self.Minv)  # (p,kk,4)
            minb = B.min(axis=2)
            ok = minb >= -self.inside_tol
            has = ok.any(axis=1)
            first = np.argmax(ok, axis=1)
            sel = pending[has]
            rows = np.flatnonzero(has)
            self.tet_index[sel] = cand[rows, first[rows]]
            self.bary[sel] = B[rows, first[rows]]
            # nearest candidate for the rest, by distance to the clamped (projected) point
            rest = np.flatnonzero(~has)
            if rest.size:
                Bc = _clamp_bary(B[rest])
                proj = np.einsum("pkc,pkcd->pkd", Bc, P[T[cand[rest]]])
                dist = np.linalg.norm(proj - q[pending[rest]][:, None, :], axis=2)
                j = np.argmin(dist, axis=1)
                better = dist[np.arange(rest.size), j] < self.best_dist[pending[rest]]
                idx = pending[rest][better]
                self.best_dist[idx] = dist[np.arange(rest.size), j][better]
                self.best_cand[idx] = cand[rest, j][better]
                self.best_b[idx] = B[rest, j][better]
            pending = pending[~has]
            if kk >= widest or not pending.size:
                break
            kk = min(widest, kk * 4)
        return pending


def embed_points(
    query,
    points,
    tets,
    *,
    k: int = 8,
    max_k: int = 32,
    inside_tol: float = 1e-9,
    extrapolate_limit: float = 1.0,
) -> Embedding:
    """Embed ``query`` points (n, 3) in the tet mesh ``(points (N, 3), tets (M, 4))``.

    ``k`` candidates (nearest tet centroids) are tried first, then up to ``max_k`` for the points
    not found inside.  ``inside_tol`` is the tolerance on barycentric coordinates for "inside";
    ``extrapolate_limit``: outside points whose most negative coordinate in the chosen tet is
    ``>= -extrapolate_limit`` keep extrapolated coordinates, others are clamped.
    """
    q = np.asarray(query, dtype=np.float64)
    P = np.asarray(points, dtype=np.float64)
    T = np.asarray(tets, dtype=np.int64)
    n, M = q.shape[0], T.shape[0]
    if M == 0:
        raise ValueError("cannot embed points in an empty tet mesh")
    Minv = _inverse_edge_matrices(P, T)
    origin = P[T[:, 0]]
    centroids = P[T].mean(axis=1)
    tree = cKDTree(centroids)

    tet_index = np.full(n, -1, dtype=np.int64)
    bary = np.zeros((n, 4))
    best_cand = np.zeros(n, dtype=np.int64)
    best_b = np.zeros((n, 4))
    best_dist = np.full(n, np.inf)
    search = _Search(q, P, T, origin, Minv, tree, inside_tol, tet_index, bary, best_cand, best_b, best_dist)
    # points in chunks: the candidates' temporaries (up to max_k inverse matrices and projected
    # corners per point, ~1.5 KB) stay bounded; every point is searched on its own, so the result
    # is the same as for all points at once
    left = [search.run(np.arange(i, min(i + CHUNK, n)), min(k, M), min(M, max_k)) for i in range(0, n, CHUNK)]
    pending = np.concatenate(left) if left else np.zeros(0, dtype=np.int64)

    inside = tet_index >= 0
    clamped = np.zeros(n, dtype=bool)
    if pending.size:
        b = best_b[pending]
        far = b.min(axis=1) < -extrapolate_limit
        b[far] = _clamp_bary(b[far])
        tet_index[pending] = best_cand[pending]
        bary[pending] = b
        clamped[pending[far]] = True
    return Embedding(tet_index, bary, inside, clamped, P.shape[0])
