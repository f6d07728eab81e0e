"""3D pipeline: morph two same-connectivity surface meshes through a tetrahedralised interior.

Alexa, Cohen-Or & Levin, "As-Rigid-As-Possible Shape Interpolation" (SIGGRAPH 2000), §3.2: the
paper morphs the *interior* of polyhedra — a compatible tetrahedralisation of source and target is
interpolated with the closed-form vertex paths of §2.2 — and reads the surface off it.  Instead
of the paper's convexification/overlay construction of compatible dissections, we

1. validate the pair and collect topology warnings (:mod:`core.mesh_checks`);
2. tetrahedralise the *source* interior with fTetWild (:mod:`core.tetra`);
3. embed every source surface vertex in that tet mesh with barycentric coordinates
   (:mod:`core.embedding`);
4. obtain the compatible *target* tet mesh by a volumetric as-rigid-as-possible deformation that
   carries the embedded points onto the target surface (:mod:`core.volume_deform`);
5. interpolate the two tet meshes with :class:`core.ARAPInterpolator` (§2.2, optionally §2.3
   symmetric) and map the surface along:

       S(t) = B X(t) + r(t),   r0 = S_source - B X_source,  r1 = S_target - B X_target,

   so ``S(0)`` and ``S(1)`` reproduce the two input meshes exactly (the residuals absorb what the
   embedding and the soft constraints could not represent).  The residual is blended
   linearly, ``r(t) = (1 - t) r0 + t r1``.

``mode="surface"`` (:mod:`core.surface_tets`) skips steps 2-4: one tetrahedron per triangle with
an apex offset along the normal (deformation-transfer style), apexes as extra unknowns.
``mode="auto"`` (:mod:`core.volume.mode_choice`) runs Volume mode where the surface has an interior
that fTetWild fills, Surface mode otherwise, and says which and why in ``mode_choice``.
"""
from __future__ import annotations

import json
import time

import numpy as np

from ..engine.interpolation import ARAPInterpolator
from .embedding import Embedding, embed_points
from .mesh_checks import MorphReport, mesh_warnings, validate_pair
from .mode_choice import (
    ModeChoice,
    VolumeUnsuitable,
    first_choice,
    hole_fraction,
    outside_reason,
    surface_mode_warnings,
)
from .surface_tets import only_kept_tets, surface_tet_mesh
from .tetra import TetMesh, clean_tets, load_tetmesh, tet_components, tet_volumes, tetrahedralize
from .volume_deform import DEFAULT_CONSTRAINT_WEIGHT, arap_deform

_MODES = ("volume", "surface", "auto")


def check_options(mode: str, apex: str, modes: tuple[str, ...] = _MODES) -> None:
    """ValueError unless ``mode`` is one of ``modes`` and ``apex`` (surface tets) is 'edge' or 'area'."""
    if mode not in modes:
        raise ValueError(f"mode must be one of {modes}, got {mode!r}")
    if apex not in ("edge", "area"):
        raise ValueError(f"apex must be 'edge' or 'area', got {apex!r}")
_FORMAT = "arap_morph.volume_morph/1"


class VolumeMorph:
    """As-rigid-as-possible morph of two triangle meshes with identical connectivity.

    Parameters
    ----------
    source_vertices, target_vertices : (n, 3) array_like; vertex i corresponds to vertex i.
    faces : (m, 3) int triangles shared by both meshes.
    mode : "volume" (paper §3.2: tetrahedralised interior), "surface" (one tet per triangle) or
        "auto" (volume where the surface has an interior that the tet mesh fits, surface otherwise;
        :mod:`core.volume.mode_choice`).  ``self.mode`` is the mode used, ``self.mode_choice`` the
        :class:`~core.volume.mode_choice.ModeChoice` of auto mode (None otherwise).
    edge_length : volume mode: ideal tet edge length relative to the source bounding-box
        diagonal (default :data:`core.tetra.DEFAULT_EDGE_LENGTH`).  The tet mesh size then does
        not grow with the surface density.  Surface mode: scale of the apex offset (default 1).
    symmetric : use the symmetric energy of paper §2.3 (one factorisation per frame).
    progress : optional ``progress(fraction, message)`` callback.

    Keyword-only extras: ``target_faces`` (checked equal to ``faces``), ``envelope``, ``coarsen``,
    ``threads`` (fTetWild options, see :func:`core.tetra.tetrahedralize`), ``tetmesh`` (a
    :class:`core.tetra.TetMesh` or a path of a saved one: reuse a cached tetrahedralisation of the
    source), ``constraint_weight`` and ``iterations`` (target deformation, see
    :func:`core.volume_deform.arap_deform`), ``clamped_weight`` (relative constraint weight of
    surface vertices embedded far outside the tet mesh, default 0.1), ``apex`` (surface mode: "edge" = one normal offset
    of ``edge_length`` x the mean edge length for all triangles, default; "area" = the
    deformation-transfer offset ``sqrt(2 area)`` per triangle), ``check_self_intersections``
    (True / False / None = automatic for meshes up to 50k faces; counts go to the warnings).

    Attributes
    ----------
    tet_source, tet_target : (N, 3) tet vertex positions of the two compatible tet meshes.
    tets : (M, 4) positively oriented (in the source) tetrahedra.
    tet_morph : the :class:`core.ARAPInterpolator` on (tet_source, tet_target, tets).
    tetmesh : the source :class:`core.tetra.TetMesh` (volume mode) or ``None``.
    embedding : the :class:`core.embedding.Embedding` (volume mode) or ``None``.
    report : :class:`core.mesh_checks.MorphReport` (warnings, inverted target tets, timings).

    Volume mode raises :class:`~core.volume.mode_choice.VolumeUnsuitable` (a ``ValueError``) when
    fTetWild finds no interior or the tet mesh misses most of the surface.
    """

    def __init__(
        self,
        source_vertices,
        target_vertices,
        faces,
        *,
        mode: str = "volume",
        edge_length: float | None = None,
        symmetric: bool = False,
        progress=None,
        target_faces=None,
        envelope: float | None = None,
        coarsen: bool = False,
        threads: int = 0,
        tetmesh=None,
        constraint_weight: float = DEFAULT_CONSTRAINT_WEIGHT,
        iterations: int = 30,
        apex: str = "edge",
        check_self_intersections: bool | None = None,
        clamped_weight: float = 0.1,
        _state: dict | None = None,
    ):
        check_options(mode, apex)
        self.apex = apex
        self.clamped_weight = float(clamped_weight)
        self._progress = progress
        S, T, F = validate_pair(source_vertices, target_vertices, faces, target_faces)
        diag = float(np.linalg.norm(S.max(axis=0) - S.min(axis=0)))
        if diag == 0.0:
            raise ValueError("source mesh is degenerate: all vertices coincide")
        self.source, self.target, self.faces = S, T, F
        self.n = S.shape[0]
        self.mode = mode
        self.symmetric = bool(symmetric)
        self.edge_length = edge_length
        self.diagonal = diag
        self.options = {
            "edge_length": edge_length,
            "envelope": envelope,
            "coarsen": bool(coarsen),
            "constraint_weight": float(constraint_weight),
            "iterations": int(iterations),
            "apex": apex,
            "clamped_weight": float(clamped_weight),
        }
        warnings, topo = mesh_warnings(S, T, F, check_self_intersections)
        self.report = MorphReport(
            warnings=warnings, mode=mode, n_vertices=self.n, n_faces=F.shape[0], topology=topo
        )
        self._emit(0.0, "validated input")
        self._reset_volume_state()
        self.mode_choice = None
        if _state is not None:
            self._restore(_state)
        elif mode == "auto":
            self._build_auto(tetmesh, envelope, coarsen, threads, constraint_weight, iterations)
        elif mode == "volume":
            self._build_volume(tetmesh, edge_length, envelope, coarsen, threads,
                               constraint_weight, iterations)
        else:
            self._build_surface(edge_length)
        if self.mode == "surface":
            self.report.warnings = surface_mode_warnings(self.report.warnings)
        self.report.mode = self.mode
        self._build_interpolator()
        self._emit(1.0, "ready")

    # ------------------------------------------------------------------ build
    def _emit(self, fraction, message):
        if self._progress:
            self._progress(float(fraction), message)

    def _reset_volume_state(self):
        self.tetmesh = None
        self.embedding = None
        self._B = None
        self.residual_source = self.residual_target = None
        self._linear_vertices = np.zeros(0, dtype=np.int64)

    def _build_auto(self, tetmesh, envelope, coarsen, threads, weight, iterations):
        """Volume mode where it works, Surface mode otherwise (:mod:`core.volume.mode_choice`)."""
        edge_length = self.edge_length
        available, why = True, ""
        if tetmesh is None:
            try:
                from .tetwild_import import load_ftetwild
                load_ftetwild()
            except Exception as exc:  # ImportError, OSError (e.g. a too old macOS)
                available, why = False, str(exc) or type(exc).__name__
        holes = hole_fraction(self.source, self.faces)
        choice = first_choice(self.report.topology, holes, available, why)
        if choice.mode == "volume":
            warnings = list(self.report.warnings)
            try:
                self.mode = "volume"
                self._build_volume(tetmesh, edge_length, envelope, coarsen, threads, weight, iterations,
                                   max_outside=True)
            except VolumeUnsuitable as exc:
                choice = ModeChoice("surface", str(exc))
                self.report.warnings = warnings
                self._reset_volume_state()
        if choice.mode == "surface":
            # the edge length was meant for the tet mesh; Surface mode's apex scale stays at its default
            self.mode, self.edge_length, self.options["edge_length"] = "surface", None, None
            self._build_surface(None)
        self.mode_choice = choice

    def _build_volume(self, tetmesh, edge_length, envelope, coarsen, threads, weight, iterations,
                      max_outside=False):
        """Steps 2-4 of the module docstring.  ``max_outside``: raise VolumeUnsuitable as soon as
        the embedding shows that the tet mesh misses parts of the surface (auto mode), before the
        target deformation is computed."""
        timings = self.report.timings
        t0 = time.perf_counter()
        if tetmesh is None:
            def sub(f, msg):
                self._emit(0.02 + 0.6 * f, msg)

            tetmesh = tetrahedralize(
                self.source, self.faces, edge_length=edge_length, envelope=envelope,
                coarsen=coarsen, threads=threads, progress=sub,
            )
        elif not isinstance(tetmesh, TetMesh):
            tetmesh = load_tetmesh(tetmesh)
        timings["tetrahedralize"] = time.perf_counter() - t0
        self._emit(0.62, "embedding surface vertices")
        t0 = time.perf_counter()
        P, tets = tetmesh.points, tetmesh.tets
        P, tets, dropped = clean_tets(P, tets)
        emb = embed_points(self.source, P, tets)
        # tet components that carry no surface point cannot be constrained: drop them
        labels = tet_components(P.shape[0], tets)
        used = np.unique(labels[emb.tet_index])
        if used.size < np.unique(labels).size:
            keep = np.isin(labels, used)
            n_lost = int(np.sum(~keep))
            self.report.warnings.append(
                f"dropped {n_lost} tets in {np.unique(labels).size - used.size} tet-mesh "
                f"components that contain no surface vertex"
            )
            P, tets, _ = clean_tets(P, tets[keep])
            dropped += n_lost
            emb = embed_points(self.source, P, tets)
        timings["embed"] = time.perf_counter() - t0
        why = outside_reason(int(emb.clamped.sum()), self.n) if max_outside else None
        if why:
            raise VolumeUnsuitable(why)
        if emb.clamped.mean() > 0.5:
            raise ValueError(
                f"the tet mesh does not fit the source surface: {int(emb.clamped.sum())} of "
                f"{self.n} vertices lie far outside it (a cached tet mesh of another object or "
                f"transform?)"
            )
        self.tetmesh = TetMesh(P, tets, dict(tetmesh.info))
        self.embedding = emb
        self._B = emb.matrix(tets)
        self.report.dropped_tets = int(dropped)
        self.report.outside_points = int(np.sum(~emb.inside))
        if emb.clamped.any():
            self.report.warnings.append(
                f"{int(emb.clamped.sum())} surface vertices lie far outside the tet mesh (thin parts "
                f"the tetrahedraliser dropped?): clamped embedding, weak constraints, they follow "
                f"the nearest tet plus a linearly blended residual; Surface mode avoids this"
            )
        self.residual_source = self.source - self._B @ P
        self.report.max_embedding_residual = float(
            np.linalg.norm(self.residual_source, axis=1).max() / self.diagonal
        )
        self._emit(0.65, "deforming tet mesh onto target")

        def sub2(f, msg):
            self._emit(0.65 + 0.25 * f, msg)

        pw = np.where(emb.clamped, self.clamped_weight, 1.0)
        res = arap_deform(P, tets, self._B, self.target, constraint_weight=weight,
                          iterations=iterations, point_weights=pw, progress=sub2)
        timings["target_deform"] = sum(res.timings.values())
        timings["target_deform_factorize"] = res.timings.get("factorize", 0.0)
        self.tet_source, self.tet_target, self.tets = P, res.points, tets
        self.residual_target = self.target - self._B @ res.points
        self.report.target_fit_error = float(res.fit_rms / self.diagonal)
        self.report.inverted_target_tets = int(res.inverted)
        self.report.deform_iterations = res.iterations

    def _build_surface(self, scale):
        t0 = time.perf_counter()
        S, T, F = self.source, self.target, self.faces
        s = 1.0 if scale is None else float(scale)
        if not s > 0:
            raise ValueError(f"surface mode: edge_length (apex scale) must be > 0, got {scale}")
        if self.apex == "area":  # deformation transfer: offset sqrt(2 area) per triangle
            height = None
        else:  # one offset for all triangles: scale x mean edge length of the source
            E = S[F[:, [1, 2, 0]]] - S[F]
            height = s * float(np.mean(np.linalg.norm(E, axis=2)))
        Ps_all, tets_all = surface_tet_mesh(S, F, None, s, height)
        Pt_all, _ = surface_tet_mesh(T, F, None, s, height)
        # the interpolator rejects |vol| <= 1e-12 diag**3 (diag of all its points): give such
        # faces no tetrahedron (10x safety margin)
        D = float(np.linalg.norm(np.ptp(np.vstack([Ps_all, Pt_all]), axis=0)))
        keep = tet_volumes(Ps_all, tets_all) > 1e-11 * D**3
        if not keep.all():
            self.report.warnings.append(
                f"surface mode: {int(np.sum(~keep))} tiny or degenerate source faces get no "
                f"tetrahedron"
            )
        Ps, tets = only_kept_tets(Ps_all, tets_all, keep, self.n)
        Pt, _ = only_kept_tets(Pt_all, tets_all, keep, self.n)
        used = np.zeros(self.n, dtype=bool)
        used[F[keep].ravel()] = True
        if not used.all():
            # vertices in no tetrahedron: move linearly, and drop them from the tet system
            self._linear_vertices = np.flatnonzero(~used)
            self.report.warnings.append(
                f"surface mode: {self._linear_vertices.size} vertices are in no non-degenerate "
                f"face and move linearly"
            )
            alive = np.concatenate([used, np.ones(Ps.shape[0] - self.n, dtype=bool)])
            remap = np.cumsum(alive) - 1
            Ps, Pt, tets = Ps[alive], Pt[alive], remap[tets]
            self._surface_rows = remap[np.flatnonzero(used)]
        else:
            self._surface_rows = None
        self.tet_source, self.tet_target, self.tets = Ps, Pt, tets
        vol_t = tet_volumes(Pt, tets)
        self.report.inverted_target_tets = int(np.sum(vol_t <= 0))
        self.report.timings["surface_tets"] = time.perf_counter() - t0

    def _build_interpolator(self):
        self._emit(0.9, "factorising ARAP interpolation")
        t0 = time.perf_counter()
        self.tet_morph = ARAPInterpolator(
            self.tet_source, self.tet_target, self.tets, symmetric=self.symmetric,
            allow_flipped=True,
        )
        self.report.timings["interpolator"] = time.perf_counter() - t0

        self.report.n_tet_vertices = int(self.tet_source.shape[0])
        self.report.n_tets = int(self.tets.shape[0])
        if self.report.inverted_target_tets:
            self.report.warnings.append(
                f"{self.report.inverted_target_tets} of {self.tets.shape[0]} target tets are "
                f"inverted (the target surface folds or self-overlaps there)"
            )

    # ------------------------------------------------------------------ evaluate
    def tet_points(self, t: float) -> np.ndarray:
        """Tet vertex positions (N, 3) at time ``t``."""
        return self.tet_morph(t)

    def _surface_from_tets(self, X: np.ndarray, ts: np.ndarray) -> np.ndarray:
        """Surface vertices for tet positions ``X`` (k, N, 3) at times ``ts`` (k,)."""
        k = X.shape[0]
        if self.mode == "volume":
            N = X.shape[1]
            Y = self._B @ np.transpose(X, (1, 0, 2)).reshape(N, 3 * k)  # (n, 3k)
            Y = np.transpose(Y.reshape(self.n, k, 3), (1, 0, 2))
            Y += (1.0 - ts)[:, None, None] * self.residual_source[None]
            Y += ts[:, None, None] * self.residual_target[None]
            return Y
        if self._surface_rows is None:
            return X[:, : self.n].copy()
        out = np.empty((k, self.n, 3))
        used = np.ones(self.n, dtype=bool)
        used[self._linear_vertices] = False
        rows = self._surface_rows
        out[:, used] = X if X.shape[1] == len(rows) else X[:, rows]  # only the surface rows, or all tet rows
        L = self._linear_vertices
        out[:, L] = (1.0 - ts)[:, None, None] * self.source[L] + ts[:, None, None] * self.target[L]
        return out

    def __call__(self, t) -> np.ndarray:
        """Surface vertices (n, 3) at time ``t`` (any real number; 0 = source, 1 = target)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite number, got {t}")
        X = self.tet_morph(t)
        return self._surface_from_tets(X[None], np.array([t]))[0]

    def frames(self, ts) -> np.ndarray:
        """Surface vertices (k, n, 3) for every time in ``ts``."""
        ts = np.asarray(ts, dtype=np.float64).ravel()
        if not np.all(np.isfinite(ts)):
            raise ValueError("every t must be a finite number")
        if ts.size == 0:
            return np.zeros((0, self.n, 3))
        if self.mode == "surface":  # the tet mesh's first rows are the surface vertices it keeps, in order
            if self._surface_rows is None:
                return self.tet_morph.frames(ts, rows=self.n)
            return self._surface_from_tets(self.tet_morph.frames(ts, rows=len(self._surface_rows)), ts)
        X = self.tet_morph.frames(ts)
        return self._surface_from_tets(np.asarray(X), ts)

    # ------------------------------------------------------------------ persistence
    def save(self, path) -> None:
        """Save everything needed to rebuild the morph without tetrahedralising or deforming
        again (``.npz``; only the ARAP factorisation is recomputed on load).

        Volume mode stores its tet mesh, compressed (fTetWild and the target deformation are the
        expensive part). Surface mode stores only the two surfaces: its tets (one per triangle) are
        rebuilt on load in a fraction of the time that compressing them took, and the file is
        written uncompressed (its floats hardly compress: at 126k vertices 11.5 MB in 0.05 s, against
        18.6 MB in 3.6 s with the tets, compressed)."""
        data = {
            "format": np.asarray(_FORMAT),
            "mode": np.asarray(self.mode),
            "symmetric": np.asarray(self.symmetric),
            "source": self.source,
            "target": self.target,
            "faces": self.faces,
            "report": np.asarray(json.dumps(self.report.to_dict())),
            "options": np.asarray(json.dumps(self.options)),
            "mode_choice": np.asarray(json.dumps(self.mode_choice.to_dict() if self.mode_choice else None)),
        }
        if self.mode == "volume":
            data.update(
                tet_source=self.tet_source,
                tet_target=self.tet_target,
                tets=self.tets,
                emb_tet_index=self.embedding.tet_index,
                emb_bary=self.embedding.bary,
                emb_inside=self.embedding.inside,
                emb_clamped=self.embedding.clamped,
                residual_target=self.residual_target,
                tetmesh_info=np.asarray(json.dumps(self.tetmesh.info, default=str)),
            )
            np.savez_compressed(path, **data)
        else:
            np.savez(path, **data)

    @classmethod
    def load(cls, path, *, progress=None) -> "VolumeMorph":
        """Load a morph written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
        if str(d.get("format", "")) != _FORMAT:
            raise ValueError(f"{path} is not a saved VolumeMorph ({_FORMAT})")
        opts = json.loads(str(d["options"]))
        return cls(
            d["source"], d["target"], d["faces"], mode=str(d["mode"]),
            edge_length=opts.get("edge_length"), symmetric=bool(d["symmetric"]),
            apex=opts.get("apex", "edge"), check_self_intersections=False,
            progress=progress, _state=d,
        )

    def _restore(self, d: dict) -> None:
        if self.mode == "surface":  # its tets are rebuilt (same numbers); the saved report replaces the new one
            self._build_surface(self.edge_length)
        self.report = MorphReport.from_dict(json.loads(str(d["report"])))
        choice = json.loads(str(d["mode_choice"])) if "mode_choice" in d else None
        self.mode_choice = ModeChoice.from_dict(choice) if choice else None
        self.report.warnings = [w for w in self.report.warnings if "target tets are inverted" not in w]
        if self.mode == "volume":
            self.tet_source = np.asarray(d["tet_source"], dtype=np.float64)
            self.tet_target = np.asarray(d["tet_target"], dtype=np.float64)
            self.tets = np.asarray(d["tets"], dtype=np.int64)
            self.embedding = Embedding(
                np.asarray(d["emb_tet_index"], dtype=np.int64), np.asarray(d["emb_bary"]),
                np.asarray(d["emb_inside"]), np.asarray(d["emb_clamped"]), self.tet_source.shape[0],
            )
            self.tetmesh = TetMesh(self.tet_source, self.tets, json.loads(str(d["tetmesh_info"])))
            self._B = self.embedding.matrix(self.tets)
            self.residual_source = self.source - self._B @ self.tet_source
            self.residual_target = np.asarray(d["residual_target"], dtype=np.float64)

    # ------------------------------------------------------------------ diagnostics
    def tet_volume(self, t: float) -> float:
        """Total signed tet volume at time ``t``."""
        return float(tet_volumes(self.tet_morph(t), self.tets).sum())

    def inverted_tets(self, t: float) -> int:
        """Number of tets with non-positive volume at time ``t``."""
        return int(np.sum(tet_volumes(self.tet_morph(t), self.tets) <= 0))
