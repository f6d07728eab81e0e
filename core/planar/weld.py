"""Weld compatible triangulations of pieces that share boundary vertices into one mesh.

Pieces of one island share the pre-split points of their cuts (same coordinates in the source
and in the target).  A vertex is identified by its coordinates in BOTH shapes (a point in R^4),
so two vertices are merged only when they coincide in the source and in the target; this does
not rely on the vertex order a piece triangulation returns, and also welds boundary points that
a triangulation inserted on a shared edge, as long as it inserted them identically on both
sides.
"""
from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["weld_pieces"]


def weld_pieces(pieces, rel_tol=1e-9):
    """Merge pieces ``[(source_points, target_points, triangles), ...]`` into one mesh.

    Vertices whose (source, target) coordinates lie within ``rel_tol`` times the bounding-box
    diagonal of each other are merged; welded ids are numbered in order of first appearance, so
    the vertices of the first piece keep their ids when they are all distinct.

    Returns ``(source_points, target_points, triangles, maps)`` where ``maps[k]`` gives the
    welded id of every vertex of piece k.
    """
    sizes = [len(p[0]) for p in pieces]
    offs = np.cumsum([0] + sizes)
    X = np.hstack([np.vstack([p[0] for p in pieces]), np.vstack([p[1] for p in pieces])])
    diag = float(np.linalg.norm(np.ptp(X, axis=0))) or 1.0
    pairs = cKDTree(X).query_pairs(r=rel_tol * diag, output_type="ndarray")
    n = len(X)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    _, first = np.unique(label, return_index=True)
    order = np.argsort(first)                      # components by first appearance
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    new = rank[label]
    rep = first[order]
    T = np.vstack([new[offs[k] + np.asarray(p[2], dtype=np.int64).reshape(-1, 3)] for k, p in enumerate(pieces)])
    maps = [new[offs[k]:offs[k + 1]] for k in range(len(pieces))]
    return X[rep, :2].copy(), X[rep, 2:].copy(), T, maps
