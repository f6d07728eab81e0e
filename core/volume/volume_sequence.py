"""3D pipeline for pose sequences: one ARAP path through key surface meshes of one connectivity.

As :class:`core.VolumeMorph` does for a pair (paper §3.2), the surfaces are morphed through tets:

* ``mode="volume"``: the interior of the *first* key is tetrahedralised once, its surface vertices
  are embedded in that tet mesh (barycentric matrix B), and the same tet mesh is deformed onto
  every later key surface by the volumetric as-rigid-as-possible fit (one fit per key);
* ``mode="surface"``: one tetrahedron per triangle with an apex along the normal, per key.

The key tet meshes X_0, ..., X_m then share the connectivity and are interpolated with
:class:`core.ARAPSequence` (one factorisation, one back-substitution per frame). The surface is
read off as

    S(t) = B X(t) + r(t),   r_i = K_i - B X_i,

with the residuals r_i splined over the key times like the rest, so every key is reproduced
exactly. In surface mode B X is the first n rows of X; vertices in no usable triangle follow the
spline through their key positions.
"""
from __future__ import annotations

import json
import os
import tempfile
import time

import numpy as np

from ..engine.sequence import ARAPSequence
from .embedding import Embedding, embed_points
from .mesh_checks import MorphReport, face_areas, mesh_warnings, self_intersections, validate_pair
from .surface_tets import surface_tet_mesh
from .tetra import TetMesh, clean_tets, load_tetmesh, tet_components, tet_volumes, tetrahedralize
from .volume_deform import DEFAULT_CONSTRAINT_WEIGHT, arap_deform
from .volume_morph import check_options

__all__ = ["VolumeSequence"]

_MODES = ("volume", "surface")
_FORMAT = "arap_morph.volume_sequence/1"
_INVERTED = "are inverted (the key surface folds or self-overlaps there)"


def _validate_keys(shapes, faces):
    """(k, n, 3) key vertices and (m, 3) faces; errors name the key."""
    shapes = list(shapes)
    if len(shapes) < 2:
        raise ValueError(f"a sequence needs at least 2 key meshes, got {len(shapes)}")
    keys = []
    for i, x in enumerate(shapes):
        try:
            _, key, f = validate_pair(shapes[0], x, faces)
        except ValueError as err:
            raise ValueError(f"key shape {i}: {err}") from None
        keys.append(key)
    return np.stack(keys), f


def _name_keys(warning):
    """A pair warning about the source / target surface, reworded for key shapes 0 / 1."""
    for word, key in (("source", "key shape 0"), ("target", "key shape 1")):
        if warning.startswith(word):
            return key + warning[len(word):]
    return warning


class VolumeSequence:
    """As-rigid-as-possible path through key triangle meshes with identical connectivity.

    Parameters
    ----------
    shapes : sequence of m + 1 >= 2 (n, 3) vertex arrays; vertex j corresponds in all keys.
    faces : (f, 3) int triangles shared by all keys.
    times : key times (default 0, 1, ..., m); interpolation : as for ARAPSequence.
    mode, edge_length, tetmesh, envelope, coarsen, threads, constraint_weight, iterations, apex,
    clamped_weight, check_self_intersections, progress : as for VolumeMorph (the tet mesh is made
    for, or given for, the first key).

    Attributes
    ----------
    tet_keys : (k, N, 3) key tet meshes; tets : (M, 4); tet_sequence : the ARAPSequence on them.
    inverted_key_tets : (k,) tets with non-positive volume in each key tet mesh.
    report : MorphReport (warnings, timings; inverted_target_tets = the sum over the keys).

    ``save(path)`` / ``VolumeSequence.load(path)`` keep the tet meshes, so a cached sequence is
    rebuilt without tetrahedralising or deforming again.
    """

    def __init__(
        self,
        shapes,
        faces,
        times=None,
        *,
        interpolation: str = "cubic",
        mode: str = "volume",
        edge_length: float | None = None,
        tetmesh=None,
        envelope: float | None = None,
        coarsen: bool = False,
        threads: int = 0,
        constraint_weight: float = DEFAULT_CONSTRAINT_WEIGHT,
        iterations: int = 30,
        apex: str = "edge",
        clamped_weight: float = 0.1,
        check_self_intersections: bool | None = None,
        progress=None,
        _state: dict | None = None,
    ):
        check_options(mode, apex, _MODES)
        self._progress = progress
        keys, F = _validate_keys(shapes, faces)
        self.keys, self.faces, self.mode = keys, F, mode
        self.n = keys.shape[1]
        self.diagonal = float(np.linalg.norm(np.ptp(keys[0], axis=0)))
        if self.diagonal == 0.0:
            raise ValueError("key shape 0 is degenerate: all vertices coincide")
        self.report = MorphReport(mode=mode, n_vertices=self.n, n_faces=F.shape[0])
        self._linear_vertices = np.zeros(0, np.int64)
        self._surface_rows = None
        self._B = self.embedding = None
        if _state is not None:
            self._restore(_state)
        else:
            self._key_warnings(check_self_intersections)
            self._emit(0.0, "validated input")
            if mode == "volume":
                self._build_volume(tetmesh, edge_length, envelope, coarsen, threads, constraint_weight,
                                   iterations, clamped_weight)
            else:
                self._build_surface(edge_length, apex)
        self._emit(0.9, "factorising ARAP interpolation")
        t0 = time.perf_counter()
        self.tet_sequence = ARAPSequence(self.tet_keys, self.tets, times, interpolation=interpolation,
                                         allow_flipped=True)
        self.report.timings["interpolator"] = time.perf_counter() - t0
        spline = self.tet_sequence.spline
        if mode == "volume":
            self._residual_table = spline.table(self.keys - np.stack([self._B @ x for x in self.tet_keys]))
        else:
            self._linear_table = spline.table(self.keys[:, self._linear_vertices])
        self.times = self.tet_sequence.times
        self.report.n_tet_vertices, self.report.n_tets = int(self.tet_keys.shape[1]), int(self.tets.shape[0])
        self.inverted_key_tets = np.array([int(np.sum(tet_volumes(x, self.tets) <= 0)) for x in self.tet_keys])
        self.report.inverted_target_tets = int(self.inverted_key_tets.sum())
        for i in np.flatnonzero(self.inverted_key_tets):
            self.report.warnings.append(
                f"{self.inverted_key_tets[i]} of {self.tets.shape[0]} tets of key shape {i} {_INVERTED}"
            )
        self._emit(1.0, "ready")

    # ------------------------------------------------------------------ build
    def _emit(self, fraction, message):
        if self._progress:
            self._progress(float(fraction), message)

    def _key_warnings(self, check):
        """Topology and self-intersection warnings, as for a pair (key 0 and key 1), then per later key."""
        keys, F = self.keys, self.faces
        warnings, topo = mesh_warnings(keys[0], keys[1], F, check)
        warnings = [_name_keys(w) for w in warnings]
        tol = (1e-12 * self.diagonal) ** 2
        if check is None:
            check = topo.get("target_self_intersections") is not None
        for i in range(2, len(keys)):
            if check:
                k = int(self_intersections(keys[i], F).shape[0])
                if k:
                    warnings.append(f"key shape {i} surface self-intersects: {k} intersecting face pairs")
            deg = int(np.sum(face_areas(keys[i], F) <= tol))
            if deg:
                warnings.append(f"key shape {i} has {deg} degenerate (zero-area) faces")
        self.report.warnings, self.report.topology = warnings, topo

    def _build_volume(self, tetmesh, edge_length, envelope, coarsen, threads, weight, iterations, clamped_weight):
        timings = self.report.timings
        t0 = time.perf_counter()
        if tetmesh is None:
            tetmesh = tetrahedralize(self.keys[0], self.faces, edge_length=edge_length, envelope=envelope,
                                     coarsen=coarsen, threads=threads,
                                     progress=lambda f, msg: self._emit(0.02 + 0.5 * f, msg))
        elif not isinstance(tetmesh, TetMesh):
            tetmesh = load_tetmesh(tetmesh)
        timings["tetrahedralize"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        P, tets, _ = clean_tets(tetmesh.points, tetmesh.tets)
        emb = embed_points(self.keys[0], P, tets)
        labels = tet_components(P.shape[0], tets)
        used = np.unique(labels[emb.tet_index])
        if used.size < np.unique(labels).size:  # tet components without a surface vertex: unconstrained
            P, tets, _ = clean_tets(P, tets[np.isin(labels, used)])
            emb = embed_points(self.keys[0], P, tets)
        if emb.clamped.mean() > 0.5:
            raise ValueError(
                f"the tet mesh does not fit key shape 0: {int(emb.clamped.sum())} of {self.n} vertices "
                "lie far outside it (a cached tet mesh of another object or transform?)"
            )
        self.embedding, self._B = emb, emb.matrix(tets)
        timings["embed"] = time.perf_counter() - t0
        pw = np.where(emb.clamped, clamped_weight, 1.0)
        tet_keys = [P]
        t0 = time.perf_counter()
        for i in range(1, len(self.keys)):  # one volumetric fit per key (each is a sparse solve loop)
            self._emit(0.55 + 0.35 * (i - 1) / (len(self.keys) - 1), f"deforming tet mesh onto key shape {i}")
            res = arap_deform(P, tets, self._B, self.keys[i], constraint_weight=weight, iterations=iterations,
                              point_weights=pw)
            tet_keys.append(res.points)
        timings["key_deform"] = time.perf_counter() - t0
        self.tet_keys, self.tets = np.stack(tet_keys), tets

    def _build_surface(self, scale, apex):
        t0 = time.perf_counter()
        keys, F = self.keys, self.faces
        s = 1.0 if scale is None else float(scale)
        if not s > 0:
            raise ValueError(f"surface mode: edge_length (apex scale) must be > 0, got {scale}")
        height = None
        if apex == "edge":  # one offset for all triangles and keys: scale x mean edge length of key 0
            height = s * float(np.mean(np.linalg.norm(keys[0][F[:, [1, 2, 0]]] - keys[0][F], axis=2)))
        first, tets = surface_tet_mesh(keys[0], F, None, s, height)
        # ARAPSequence rejects |vol| <= 1e-12 diag**3 in key 0: such faces get no tet (10x margin)
        span = np.vstack([first, keys.reshape(-1, 3)])
        keep = tet_volumes(first, tets) > 1e-11 * float(np.linalg.norm(np.ptp(span, axis=0))) ** 3
        if not keep.all():
            self.report.warnings.append(
                f"surface mode: {int(np.sum(~keep))} tiny or degenerate faces of key shape 0 get no tetrahedron"
            )
        tet_keys = []
        for key in keys:
            x, tets = surface_tet_mesh(key, F, keep, s, height)
            tet_keys.append(x)
        tet_keys = np.stack(tet_keys)
        used = np.zeros(self.n, dtype=bool)
        used[F[keep].ravel()] = True
        if not used.all():  # vertices in no tetrahedron follow the spline of their key positions
            self._linear_vertices = np.flatnonzero(~used)
            self.report.warnings.append(
                f"surface mode: {self._linear_vertices.size} vertices are in no non-degenerate face and "
                "move along the spline through their key positions"
            )
            alive = np.concatenate([used, np.ones(tet_keys.shape[1] - self.n, dtype=bool)])
            remap = np.cumsum(alive) - 1
            tet_keys, tets = tet_keys[:, alive], remap[tets]
            self._surface_rows = remap[np.flatnonzero(used)]
        self.tet_keys, self.tets = tet_keys, tets
        self.report.timings["surface_tets"] = time.perf_counter() - t0

    # ------------------------------------------------------------------ evaluate
    def _surface(self, x, t):
        """Surface vertices (n, 3) for tet positions x (N, 3) at time t."""
        spline = self.tet_sequence.spline
        if self.mode == "volume":
            return self._B @ x + spline.evaluate(self._residual_table, t)
        if self._surface_rows is None:
            return x[: self.n].copy()
        out = np.empty((self.n, 3))
        used = np.ones(self.n, dtype=bool)
        used[self._linear_vertices] = False
        out[used] = x[self._surface_rows]
        out[self._linear_vertices] = spline.evaluate(self._linear_table, t)
        return out

    def tet_points(self, t) -> np.ndarray:
        """Tet vertex positions (N, 3) at time t."""
        return self.tet_sequence(t)

    def __call__(self, t) -> np.ndarray:
        """Surface vertices (n, 3) at time t (any real; key i at times[i])."""
        t = float(t)
        return self._surface(self.tet_sequence(t), t)

    def frames(self, ts) -> np.ndarray:
        """Surface vertices (len(ts), n, 3) for every time in ts (frames share solver calls)."""
        ts = np.asarray(ts, dtype=np.float64).ravel()
        x = self.tet_sequence.frames(ts)
        out = np.empty((len(ts), self.n, 3))
        for i, t in enumerate(ts):
            out[i] = self._surface(x[i], t)
        return out

    # ------------------------------------------------------------------ persistence
    def save(self, path) -> None:
        """Save everything needed to rebuild the sequence without tetrahedralising or deforming again
        (``.npz``; only the factorisation is recomputed on load). Written to a temporary file in the
        same folder and renamed on success, so a failed save leaves an existing file untouched."""
        data = {
            "format": np.asarray(_FORMAT),
            "mode": np.asarray(self.mode),
            "interpolation": np.asarray(self.tet_sequence.interpolation),
            "times": self.times,
            "keys": self.keys,
            "faces": self.faces,
            "tet_keys": self.tet_keys,
            "tets": self.tets,
            "report": np.asarray(json.dumps(self.report.to_dict())),
            "linear_vertices": self._linear_vertices,
            "surface_rows": np.zeros(0, np.int64) if self._surface_rows is None else self._surface_rows,
        }
        if self.mode == "volume":
            e = self.embedding
            data.update(emb_tet_index=e.tet_index, emb_bary=e.bary, emb_inside=e.inside, emb_clamped=e.clamped)
        folder = os.path.dirname(os.path.abspath(path))
        fd, tmp = tempfile.mkstemp(suffix=".npz.tmp", dir=folder)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, **data)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise

    @classmethod
    def load(cls, path, *, progress=None) -> "VolumeSequence":
        """Load a sequence written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        if str(d.get("format", "")) != _FORMAT:
            raise ValueError(f"{path} is not a saved VolumeSequence ({_FORMAT})")
        return cls(list(d["keys"]), d["faces"], d["times"], interpolation=str(d["interpolation"]),
                   mode=str(d["mode"]), progress=progress, _state=d)

    def _restore(self, d: dict) -> None:
        self.report = MorphReport.from_dict(json.loads(str(d["report"])))
        self.report.warnings = [w for w in self.report.warnings if _INVERTED not in w]
        self.tet_keys = np.asarray(d["tet_keys"], dtype=np.float64)
        self.tets = np.asarray(d["tets"], dtype=np.int64)
        self._linear_vertices = np.asarray(d["linear_vertices"], dtype=np.int64)
        if self._linear_vertices.size:
            self._surface_rows = np.asarray(d["surface_rows"], dtype=np.int64)
        if self.mode == "volume":
            self.embedding = Embedding(
                np.asarray(d["emb_tet_index"], dtype=np.int64), np.asarray(d["emb_bary"], dtype=np.float64),
                np.asarray(d["emb_inside"]), np.asarray(d["emb_clamped"]), self.tet_keys.shape[1],
            )
            self._B = self.embedding.matrix(self.tets)
