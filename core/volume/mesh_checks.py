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

from ..engine import jit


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


def _sorted_counts(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(distinct keys, how often each occurs) of an int array: np.unique's counts by one sort."""
    keys = np.sort(keys)
    starts = np.flatnonzero(np.diff(keys, prepend=keys[:1] - 1)) if keys.size else np.zeros(0, np.int64)
    return keys[starts], np.diff(np.append(starts, keys.size))


def edge_topology(faces: np.ndarray, n_vertices: int) -> dict:
    """Edge-based topology of a triangle mesh (vectorised).

    Returns counts of boundary edges (one face), non-manifold edges (> 2 faces), edges used twice
    in the same direction (inconsistent orientation), connected components (over faces, isolated
    vertices excluded), unreferenced vertices, duplicate faces and degenerate index triples.
    """
    F = np.asarray(faces, dtype=np.int64)
    directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    same_direction = int(np.sum(_sorted_counts(directed[:, 0] * n_vertices + directed[:, 1])[1] > 1))
    und = np.sort(directed, axis=1)
    key = und[:, 0] * n_vertices + und[:, 1]
    uniq, counts = _sorted_counts(key)
    boundary = int(np.sum(counts == 1))
    nonmanifold = int(np.sum(counts > 2))
    used = np.zeros(n_vertices, dtype=bool)
    used[F.ravel()] = True
    degenerate_idx = int(np.sum((F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 0] == F[:, 2])))
    fkey = np.sort(F, axis=1)
    order = np.lexsort(fkey.T[::-1])  # rows in lexicographic order: duplicates become neighbours
    fkey = fkey[order]
    n_dup = int(np.sum(np.all(fkey[1:] == fkey[:-1], axis=1)))
    # components over faces = vertex components of the edge graph (isolated vertices excluded below)
    graph = sp.coo_matrix((np.ones(uniq.size, dtype=np.int8), (uniq // n_vertices, uniq % n_vertices)),
                          shape=(n_vertices, n_vertices))
    ncomp, labels = connected_components(graph, directed=False)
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


#: ``check_self_intersections=None`` (auto) checks meshes up to this many faces.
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
            info = {}
            k = int(self_intersections(P, faces, report=info).shape[0])
            topo[f"{name}_self_intersections"] = k
            if k:
                warnings.append(f"{name} surface self-intersects: {k} intersecting face pairs")
            if info["skipped_faces"]:
                warnings.append(f"{name} surface: the self-intersection check skipped {info['skipped_faces']} "
                                f"faces in crowded regions (many long faces through one spot)")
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


def _segment_crosses_triangle(T, E0, E1, tol):
    """Does segment E0[k]-E1[k] cross triangle T[k] (k, 3, 3) properly?

    Proper: the endpoints lie strictly on both sides of the triangle's plane and the segment
    passes strictly inside its three edges, each beyond the signed-volume tolerance tol[k].
    Touching, grazing and coplanar configurations (which floating-point noise turns either
    way, e.g. neighbouring faces of a flat strip after a 90-degree rotation) are not crossings.
    """
    a, b, c = T[:, 0], T[:, 1], T[:, 2]
    s1 = _orient(a, b, c, E0)
    s2 = _orient(a, b, c, E1)
    cross = ((s1 > tol) & (s2 < -tol)) | ((s1 < -tol) & (s2 > tol))
    t1 = _orient(E0, E1, a, b)
    t2 = _orient(E0, E1, b, c)
    t3 = _orient(E0, E1, c, a)
    inside = ((t1 > tol) & (t2 > tol) & (t3 > tol)) | ((t1 < -tol) & (t2 < -tol) & (t3 < -tol))
    return cross & inside


def _faces_cross(A, B, tol):
    """Do triangles A[k] and B[k] (k, 3, 3) cross (an edge of one properly through the other)?

    Pairs with one triangle's corners all on one side of the other's plane are rejected first.
    """
    hit = np.zeros(A.shape[0], dtype=bool)
    maybe = np.ones(A.shape[0], dtype=bool)
    for X, Y in ((A, B), (B, A)):
        side = np.stack([_orient(X[:, 0], X[:, 1], X[:, 2], Y[:, i]) for i in range(3)], axis=1)
        maybe &= ~(np.all(side > tol[:, None], axis=1) | np.all(side < -tol[:, None], axis=1))
    idx = np.flatnonzero(maybe)
    A, B, tol = A[idx], B[idx], tol[idx]
    for X, Y in ((A, B), (B, A)):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            hit[idx] |= _segment_crosses_triangle(X, Y[:, i], Y[:, j], tol)
    return hit


def _welded_ids(P, tol):
    """Vertex ids with coincident positions (within tol) merged, so that faces touching at a
    duplicated vertex count as neighbours."""
    q = np.floor((P - P.min(axis=0)) / tol).astype(np.int64)
    _, ids = np.unique(q, axis=0, return_inverse=True)
    return ids.ravel()


#: Faces of one size level per grid cell above which that cell's pairs are not checked (bounds
#: the work: a fan of thousands of long slivers through one point must not make it quadratic).
MAX_FACES_PER_CELL = 512

#: Without a disk cache for compiled kernels, the compiled pair test is used from this many faces.
COMPILE_FACES = 100_000

#: Ratio of cell sizes between consecutive face size levels.
_LEVEL_RATIO = 2.0


def _cells(lo, hi, origin, h):
    """Grid cells (keys) that the boxes lo..hi overlap in a grid of cell size h: (owner, key)."""
    c0 = np.floor((lo - origin) / h).astype(np.int64)
    c1 = np.floor((hi - origin) / h).astype(np.int64)
    span = c1 - c0 + 1
    counts = span.prod(axis=1)
    owner = np.repeat(np.arange(lo.shape[0]), counts)
    local = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
    sx, sy = span[owner, 0], span[owner, 1]
    cx = c0[owner, 0] + local % sx
    cy = c0[owner, 1] + (local // sx) % sy
    cz = c0[owner, 2] + local // (sx * sy)
    return owner, _key(cx, cy, cz)


def _key(cx, cy, cz):
    """One int64 per cell (coordinates are small and non-negative: 21 bits each)."""
    return cx + (cy << 21) + (cz << 42)


def _grid_lookups(lo, hi):
    """Candidate look-ups of the self-intersection check: a grid per size level (linear work).

    A face of box extent e has level L = ceil(log_2(e / h0)) (h0: the median extent; L >= -8),
    so its box meets at most 2 x 2 x 2 cells of size h0 2^L. At every level L the faces of
    level L are binned; each face of level <= L looks up the cells its box meets, and pairs with
    the level-L faces binned there. An overlapping pair is taken once: in the cell of the larger
    face's level that holds the lower corner of the two boxes' overlap.

    Returns a dict of arrays: per look-up entry the face, cell key, level, cell size and the
    range (start, count) of its cell's faces in ``o_face``; plus ``level`` per face, ``origin``
    and ``skipped``: faces in cells of more than :data:`MAX_FACES_PER_CELL` same-level faces,
    whose pairs there are not looked up.
    """
    origin = lo.min(axis=0)
    ext = (hi - lo).max(axis=1)
    h0 = float(np.median(ext))
    if not h0 > 0:
        h0 = float(ext.max()) or 1.0
    # cells per axis stay < 2^21 (the key packing) at every level, the finest included
    h0 = max(h0, float((hi.max(axis=0) - origin).max()) / 2.0**20)
    finest = max(-8, int(np.ceil(np.log(float((hi.max(axis=0) - origin).max()) / 2.0**20 / h0) / np.log(_LEVEL_RATIO))))
    level = np.ceil(np.log(np.maximum(ext, 1e-300) / h0) / np.log(_LEVEL_RATIO))
    level = np.clip(level, finest, None).astype(np.int64)
    parts, skipped, offset = [], 0, 0
    for lev in np.unique(level):
        h = h0 * _LEVEL_RATIO**lev
        own = np.flatnonzero(level == lev)
        o_face, o_key = _cells(lo[own], hi[own], origin, h)
        o_face = own[o_face]
        order = np.argsort(o_key, kind="stable")
        o_face, o_key = o_face[order], o_key[order]
        ukey, ustart, ucount = np.unique(o_key, return_index=True, return_counts=True)
        crowded = ucount > MAX_FACES_PER_CELL
        if crowded.any():
            skipped += int(np.unique(o_face[np.repeat(crowded, ucount)]).size)
            ucount = np.where(crowded, 0, ucount)
        qry = np.flatnonzero(level <= lev)
        q_face, q_key = _cells(lo[qry], hi[qry], origin, h)
        q_face = qry[q_face]
        pos = np.clip(np.searchsorted(ukey, q_key), 0, len(ukey) - 1)
        count = np.where(ukey[pos] == q_key, ucount[pos], 0)
        hit = count > 0
        parts.append((q_face[hit], q_key[hit], np.full(hit.sum(), lev), np.full(hit.sum(), h),
                      ustart[pos][hit] + offset, count[hit], o_face))
        offset += o_face.size
    names = ("q_face", "q_key", "q_level", "q_h", "start", "count", "o_face")
    out = {k: np.concatenate([p[i] for p in parts]) for i, k in enumerate(names)}
    out.update(level=level, origin=origin, skipped=skipped)
    return out


def _candidate_pairs(g, lo, hi):
    """All pairs (a, b) of the look-ups g (numpy path): boxes overlap, each pair once, a < b."""
    n = g["count"]
    entry = np.repeat(np.arange(n.size, dtype=np.int32), n)  # int32: half the memory traffic
    a = g["q_face"].astype(np.int32)[entry]
    first = (g["start"] - (np.cumsum(n) - n)).astype(np.int32)
    b = g["o_face"].astype(np.int32)[first[entry] + np.arange(a.size, dtype=np.int32)]
    for k in range(3):  # boxes overlap: axis by axis on the survivors (1D gathers are cheap)
        lk, hk = np.ascontiguousarray(lo[:, k]), np.ascontiguousarray(hi[:, k])
        keep = (lk[a] <= hk[b]) & (lk[b] <= hk[a])
        a, b, entry = a[keep], b[keep], entry[keep]
    # same-level pairs are seen from both faces: keep a < b; a face never pairs with itself
    keep = (g["level"][a] < g["q_level"][entry]) | (a < b)
    a, b, entry = a[keep], b[keep], entry[keep]
    c = np.floor((np.maximum(lo[a], lo[b]) - g["origin"]) / g["q_h"][entry, None]).astype(np.int64)
    keep = _key(c[:, 0], c[:, 1], c[:, 2]) == g["q_key"][entry]
    a, b = a[keep].astype(np.int64), b[keep].astype(np.int64)
    return np.minimum(a, b), np.maximum(a, b)


def self_intersections(points, faces, *, chunk: int = 200_000, report=None, compiled=None) -> np.ndarray:
    """Pairs of faces (k, 2), sorted, that cross each other; neighbours are never reported.

    Neighbours: faces sharing a vertex, or a vertex position (duplicated vertices are welded
    within 1e-9 of the bounding-box diagonal). Candidates come from a grid per face size level
    (:func:`_grid_lookups`, linear in the number of faces); each is tested with orientation
    predicates whose tolerance is relative to the pair's own size (1e-10 of its longest edge,
    cubed, plus the round-off of the mesh's coordinates), so a clean mesh reports none in any
    orientation. Coplanar overlaps and touching faces are not reported. ``compiled``: test the
    candidates in one compiled pass (numba) instead of numpy batches, both give the same pairs;
    None = when core.engine.jit.worth_compiling says so for this many faces. ``report``: optional
    dict that receives ``skipped_faces`` (faces in over-crowded grid cells whose pairs were not
    checked).
    """
    P = np.asarray(points, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    if report is not None:
        report["skipped_faces"] = 0
    if F.shape[0] < 2 or not np.ptp(P, axis=0).any():  # one face, or all points at one spot: nothing crosses
        return np.zeros((0, 2), dtype=np.int64)
    P = P - 0.5 * (P.min(axis=0) + P.max(axis=0))  # centred: smaller round-off
    diag = float(np.linalg.norm(P.max(axis=0) - P.min(axis=0))) or 1.0
    W = np.ascontiguousarray(_welded_ids(P, 1e-9 * diag)[F])
    T = np.ascontiguousarray(P[F])
    lo, hi = T.min(axis=1), T.max(axis=1)
    g = _grid_lookups(lo, hi)
    if report is not None:
        report["skipped_faces"] = g["skipped"]
    edge = np.linalg.norm(T[:, [1, 2, 0]] - T, axis=2).max(axis=1)
    if compiled is None:  # compiling costs ~3 s once per process; numpy tests ~20k faces per 0.2 s
        compiled = jit.worth_compiling(F.shape[0], threshold=COMPILE_FACES)
    if compiled and jit.available():
        k = jit.kernels("volume.face_crossings")
        out = k.crossing_pairs(g["q_face"], g["q_key"], g["q_level"], g["q_h"], g["start"], g["count"],
                               g["o_face"], g["level"], lo, hi, g["origin"], T, W, edge, diag)
    else:
        a, b = _candidate_pairs(g, lo, hi)
        share = (W[a][:, :, None] == W[b][:, None, :]).any(axis=(1, 2))
        a, b = a[~share], b[~share]
        hits = [np.zeros((0, 2), dtype=np.int64)]
        for s in range(0, a.size, chunk):
            ia, ib = a[s:s + chunk], b[s:s + chunk]
            size = np.maximum(edge[ia], edge[ib])
            tol = size**2 * (1e-10 * size + 1e-14 * diag)
            hit = _faces_cross(T[ia], T[ib], tol)
            hits.append(np.stack([ia[hit], ib[hit]], axis=1))
        out = np.concatenate(hits)
    return out[np.lexsort((out[:, 1], out[:, 0]))]
