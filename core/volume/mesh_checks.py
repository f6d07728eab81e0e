"""Input validation and topology diagnostics for the 3D pipeline (paper §3.2).

The paper assumes "the correspondence of the boundaries has been established, i.e. a bijective map
between boundary vertices is given" (§3): here, two triangle meshes with identical connectivity,
vertex i of the source corresponding to vertex i of the target.

Hard errors (``ValueError``): mismatched vertex counts or face arrays, empty meshes, non-finite
coordinates, faces that index missing vertices, malformed arrays.

Soft findings (warnings, the pipeline proceeds): open surfaces (boundary edges), non-manifold
edges, several connected components, inconsistently oriented faces, degenerate (zero-area) faces,
duplicate faces and unreferenced vertices.  Real assets have these; fTetWild is built for them.
Self-intersections (pairs of faces that cross, :func:`self_intersections`) are counted for
meshes up to :data:`AUTO_INTERSECTION_FACES` faces unless asked explicitly; fTetWild's
winding-number filtering copes with them, and in the target they explain inverted tets.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components


@dataclass
class MorphReport:
    """What the 3D pipeline found and did; ``warnings`` are human-readable strings for the UI."""

    warnings: list = field(default_factory=list)
    mode: str = "volume"
    n_vertices: int = 0
    n_faces: int = 0
    n_tet_vertices: int = 0
    n_tets: int = 0
    dropped_tets: int = 0
    inverted_target_tets: int = 0
    outside_points: int = 0
    max_embedding_residual: float = 0.0
    target_fit_error: float = 0.0
    deform_iterations: int = 0
    timings: dict = field(default_factory=dict)
    topology: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "warnings": list(self.warnings),
            "mode": self.mode,
            "n_vertices": self.n_vertices,
            "n_faces": self.n_faces,
            "n_tet_vertices": self.n_tet_vertices,
            "n_tets": self.n_tets,
            "dropped_tets": self.dropped_tets,
            "inverted_target_tets": self.inverted_target_tets,
            "outside_points": self.outside_points,
            "max_embedding_residual": self.max_embedding_residual,
            "target_fit_error": self.target_fit_error,
            "deform_iterations": self.deform_iterations,
            "timings": dict(self.timings),
            "topology": dict(self.topology),
        }

    @classmethod
    def from_dict(cls, d: dict) -> "MorphReport":
        r = cls()
        for k, v in d.items():
            if hasattr(r, k):
                setattr(r, k, v)
        return r

    def summary(self) -> str:
        lines = [
            f"mode={self.mode} vertices={self.n_vertices} faces={self.n_faces} "
            f"tet_vertices={self.n_tet_vertices} tets={self.n_tets} "
            f"inverted_target_tets={self.inverted_target_tets}"
        ]
        lines += [f"warning: {w}" for w in self.warnings]
        return "\n".join(lines)


def _as_points(name: str, a) -> np.ndarray:
    try:
        arr = np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} vertices must be a numeric (n, 3) array") from exc
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} vertices must have shape (n, 3), got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} mesh is empty (0 vertices)")
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{name} vertices contain NaN or inf: {int(bad.sum())} vertices, first is vertex {i} = "
            f"{arr[i].tolist()}"
        )
    return arr


def _as_faces(name: str, f, n: int) -> np.ndarray:
    arr = np.asarray(f)
    if arr.size == 0:
        raise ValueError(f"{name} mesh has no faces")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} faces must be triangles of shape (m, 3), got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.integer):
        if not np.issubdtype(arr.dtype, np.number) or not np.all(np.isfinite(arr)) or np.any(
            arr != np.round(arr)
        ):
            raise ValueError(f"{name} faces must contain integer vertex indices")
    arr = arr.astype(np.int64)
    bad = (arr < 0) | (arr >= n)
    if bad.any():
        fi = int(np.flatnonzero(bad.any(axis=1))[0])
        vi = int(arr[fi][bad[fi]][0])
        raise ValueError(
            f"{name} face {fi} = {arr[fi].tolist()} indexes missing vertex {vi} "
            f"(mesh has {n} vertices, valid indices 0..{n - 1}); "
            f"{int(bad.any(axis=1).sum())} faces are affected"
        )
    return arr


def validate_pair(source, target, faces, target_faces=None):
    """Validate a source/target pair with shared connectivity.

    Returns ``(source (n,3) float64, target (n,3) float64, faces (m,3) int64)``.
    ``target_faces``, when given, must equal ``faces`` exactly (same count, same order).
    """
    S = _as_points("source", source)
    T = _as_points("target", target)
    if S.shape[0] != T.shape[0]:
        raise ValueError(
            f"source and target must have the same vertex count (identical connectivity): "
            f"source has {S.shape[0]} vertices, target has {T.shape[0]}"
        )
    F = _as_faces("source", faces, S.shape[0])
    if target_faces is not None:
        G = _as_faces("target", target_faces, T.shape[0])
        if G.shape[0] != F.shape[0]:
            raise ValueError(
                f"source and target face arrays differ: source has {F.shape[0]} faces, "
                f"target has {G.shape[0]}"
            )
        diff = np.flatnonzero((F != G).any(axis=1))
        if diff.size:
            i = int(diff[0])
            raise ValueError(
                f"source and target face arrays differ (identical connectivity required): "
                f"first differing face is {i}: source {F[i].tolist()} vs target {G[i].tolist()} "
                f"({diff.size} faces differ)"
            )
    return S, T, F


def edge_topology(faces: np.ndarray, n_vertices: int) -> dict:
    """Edge-based topology of a triangle mesh (vectorised).

    Returns counts of boundary edges (one face), non-manifold edges (> 2 faces), edges used twice
    in the same direction (inconsistent orientation), connected components (over faces, isolated
    vertices excluded), unreferenced vertices, duplicate faces and degenerate index triples.
    """
    F = np.asarray(faces, dtype=np.int64)
    m = F.shape[0]
    directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    und = np.sort(directed, axis=1)
    key = und[:, 0] * n_vertices + und[:, 1]
    uniq, inv, counts = np.unique(key, return_inverse=True, return_counts=True)
    per_edge = counts
    boundary = int(np.sum(per_edge == 1))
    nonmanifold = int(np.sum(per_edge > 2))
    dkey = directed[:, 0] * n_vertices + directed[:, 1]
    _, dcounts = np.unique(dkey, return_counts=True)
    same_direction = int(np.sum(dcounts > 1))
    used = np.zeros(n_vertices, dtype=bool)
    used[F.ravel()] = True
    degenerate_idx = int(np.sum((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])))
    fkey = np.sort(F, axis=1)
    n_dup = m - np.unique(fkey, axis=0).shape[0]
    rows = np.repeat(np.arange(m), 3)
    adj = sp.coo_matrix((np.ones(3 * m), (F.ravel(), rows)), shape=(n_vertices, m)).tocsr()
    vv = (adj @ adj.T).tocsr()
    ncomp, labels = connected_components(vv, directed=False)
    ncomp_used = int(np.unique(labels[used]).size)
    return {
        "edges": int(uniq.size),
        "boundary_edges": boundary,
        "nonmanifold_edges": nonmanifold,
        "inconsistent_orientation_edges": same_direction,
        "components": ncomp_used,
        "unreferenced_vertices": int(n_vertices - used.sum()),
        "duplicate_faces": int(n_dup),
        "degenerate_index_faces": degenerate_idx,
    }


def face_areas(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Triangle areas (vectorised)."""
    P = points[faces]
    return 0.5 * np.linalg.norm(np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), axis=1)


#: ``check_self_intersections=None`` (auto) checks meshes up to this many faces (~0.2 s for the
#: 17k-face horse, ~1 s per mesh for the 85k-face elephant).
AUTO_INTERSECTION_FACES = 50_000


def mesh_warnings(source: np.ndarray, target: np.ndarray, faces: np.ndarray,
                  check_self_intersections: bool | None = None) -> tuple[list, dict]:
    """Human-readable warnings for soft problems of the (validated) pair, plus the raw numbers.

    ``check_self_intersections``: True / False, or None = only for meshes of at most
    :data:`AUTO_INTERSECTION_FACES` faces.
    """
    n = source.shape[0]
    topo = edge_topology(faces, n)
    warnings = []
    check = (faces.shape[0] <= AUTO_INTERSECTION_FACES if check_self_intersections is None
             else bool(check_self_intersections))
    if check:
        for name, P in (("source", source), ("target", target)):
            k = int(self_intersections(P, faces).shape[0])
            topo[f"{name}_self_intersections"] = k
            if k:
                warnings.append(f"{name} surface self-intersects: {k} intersecting face pairs")
    if topo["boundary_edges"]:
        warnings.append(
            f"open surface: {topo['boundary_edges']} boundary edges (the interior is closed by "
            f"the tetrahedraliser's winding-number filter)"
        )
    if topo["nonmanifold_edges"]:
        warnings.append(f"non-manifold surface: {topo['nonmanifold_edges']} edges shared by more than two faces")
    if topo["inconsistent_orientation_edges"]:
        warnings.append(
            f"inconsistent face orientation: {topo['inconsistent_orientation_edges']} edges are used "
            f"twice in the same direction"
        )
    if topo["components"] > 1:
        warnings.append(f"surface has {topo['components']} connected components")
    if topo["unreferenced_vertices"]:
        warnings.append(f"{topo['unreferenced_vertices']} vertices are not used by any face")
    if topo["duplicate_faces"]:
        warnings.append(f"{topo['duplicate_faces']} duplicate faces")
    diag = float(np.linalg.norm(source.max(axis=0) - source.min(axis=0)))
    tol = (1e-12 * max(diag, 1e-300)) ** 2
    for name, P in (("source", source), ("target", target)):
        deg = int(np.sum(face_areas(P, faces) <= tol))
        if deg:
            warnings.append(f"{name} has {deg} degenerate (zero-area) faces")
    if diag == 0.0:
        warnings.append("source mesh has zero extent (all vertices coincide)")
    return warnings, topo


def _orient(a, b, c, d):
    """Signed volume (x6) of (a, b, c, d), vectorised over the leading axis."""
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a)


def _edges_pierce(P, Q, E0, E1):
    """Does the segment E0[k]-E1[k] cross the triangle P[k] (k, 3, 3)?  Ignores coplanar cases.
    (Computed for the 3 edges of Q against P by the caller.)"""
    a, b, c = P[:, 0], P[:, 1], P[:, 2]
    s1 = _orient(a, b, c, E0)
    s2 = _orient(a, b, c, E1)
    cross = s1 * s2 < 0
    t1 = _orient(E0, E1, a, b)
    t2 = _orient(E0, E1, b, c)
    t3 = _orient(E0, E1, c, a)
    same = ((t1 > 0) & (t2 > 0) & (t3 > 0)) | ((t1 < 0) & (t2 < 0) & (t3 < 0))
    return cross & same


def _candidate_pairs(lo, hi, max_cells=64):
    """Face pairs whose bounding boxes share a cell of a uniform grid (vectorised hashing)."""
    m = lo.shape[0]
    ext = (hi - lo).max(axis=1)
    h = 1.5 * float(np.median(ext)) if m else 1.0
    if not h > 0:
        h = float(ext.max()) or 1.0
    origin = lo.min(axis=0)
    c0 = np.floor((lo - origin) / h).astype(np.int64)
    c1 = np.floor((hi - origin) / h).astype(np.int64)
    span = c1 - c0 + 1
    # huge faces would be hashed into very many cells: clip their span (they are rare; their
    # intersections with far-apart faces may then be missed)
    span = np.minimum(span, max_cells)
    counts = span.prod(axis=1)
    tri = np.repeat(np.arange(m), counts)
    start = np.repeat(np.cumsum(counts) - counts, counts)
    local = np.arange(tri.size) - start
    sx, sy = span[tri, 0], span[tri, 1]
    dx = local % sx
    dy = (local // sx) % sy
    dz = local // (sx * sy)
    cx, cy, cz = c0[tri, 0] + dx, c0[tri, 1] + dy, c0[tri, 2] + dz
    nx, ny = int(cx.max()) + 1, int(cy.max()) + 1
    key = cx + nx * (cy + ny * cz)
    order = np.argsort(key, kind="stable")
    key, tri = key[order], tri[order]
    # all pairs inside each group of equal keys
    bounds = np.flatnonzero(np.diff(key)) + 1
    gstart = np.concatenate([[0], bounds])
    gsize = np.diff(np.concatenate([gstart, [key.size]]))
    gs = np.repeat(gstart, gsize)
    gsz = np.repeat(gsize, gsize)
    rank = np.arange(key.size) - gs
    npart = gsz - 1 - rank
    first = np.repeat(np.arange(key.size), npart)
    offs = np.arange(first.size) - np.repeat(np.cumsum(npart) - npart, npart)
    second = first + 1 + offs
    a, b = tri[first], tri[second]
    lo_ab, hi_ab = np.minimum(a, b), np.maximum(a, b)
    pairs = np.unique(lo_ab * m + hi_ab)
    return pairs // m, pairs % m


def self_intersections(points, faces, *, chunk: int = 200_000) -> np.ndarray:
    """Pairs of faces (k, 2) that intersect each other, excluding pairs sharing a vertex.

    Candidate pairs come from a uniform grid over the face bounding boxes; each candidate is
    tested exactly (an edge of one triangle piercing the other, orientation predicates in floating
    point).  Coplanar overlaps and faces sharing a vertex are not reported.
    """
    P = np.asarray(points, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    if F.shape[0] < 2:
        return np.zeros((0, 2), dtype=np.int64)
    T = P[F]
    lo, hi = T.min(axis=1), T.max(axis=1)
    a, b = _candidate_pairs(lo, hi)
    keep = np.all((lo[a] <= hi[b]) & (lo[b] <= hi[a]), axis=1)
    a, b = a[keep], b[keep]
    share = (F[a][:, :, None] == F[b][:, None, :]).any(axis=(1, 2))
    a, b = a[~share], b[~share]
    hits = []
    for s in range(0, a.size, chunk):
        ia, ib = a[s:s + chunk], b[s:s + chunk]
        A, B = T[ia], T[ib]
        hit = np.zeros(ia.size, dtype=bool)
        for X, Y in ((A, B), (B, A)):
            for i, j in ((0, 1), (1, 2), (2, 0)):
                hit |= _edges_pierce(X, None, Y[:, i], Y[:, j])
        hits.append(np.stack([ia[hit], ib[hit]], axis=1))
    return np.concatenate(hits) if hits else np.zeros((0, 2), dtype=np.int64)
