"""Tetrahedralisation of the source shape (paper §3.2) with fTetWild, plus orientation and caching.

The paper dissects the interior of the source polyhedron into tetrahedra ("tetrahedralized ...
using common techniques, e.g. Barry Joe's Geompack") and morphs the dissection.  Here the
dissection is computed by fTetWild (Hu, Schneider, Wang, Zorin, Panozzo, "Fast Tetrahedral Meshing
in the Wild", SIGGRAPH 2020) through pytetwild's compiled binding (see :mod:`core.tetwild_import`).
fTetWild tolerates open, non-manifold and self-intersecting input: it fits a new surface within an
envelope of the input and keeps the cells whose winding number says "inside".  It does **not**
keep the input vertices; :mod:`core.embedding` ties the input surface to the tet mesh.

Post-processing makes the result acceptable to :class:`core.ARAPInterpolator`: tetrahedra are
re-oriented to positive signed volume (fTetWild emits them negatively oriented), near-zero-volume
slivers are dropped, and vertices no longer used by any tetrahedron are removed.

Results vary from run to run (fTetWild is multi-threaded), so never rely on exact counts.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
import threading
import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .mode_choice import VolumeUnsuitable
from .tetwild_import import load_ftetwild

#: Default ideal edge length as a fraction of the source bounding-box diagonal.  Coarser than
#: fTetWild's own default (1/20) because the morph only needs the interior to carry rotations; the
#: surface detail lives in the embedding.  The tet count then does not grow with surface density.
DEFAULT_EDGE_LENGTH = 0.05
#: Default envelope (max distance of fTetWild's surface from the input) / bbox diagonal.
DEFAULT_ENVELOPE = 2e-3

_chdir_lock = threading.Lock()


@dataclass
class TetMesh:
    """A positively oriented tetrahedral mesh: ``points`` (N, 3) float64, ``tets`` (M, 4) int64."""

    points: np.ndarray
    tets: np.ndarray
    info: dict = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_tets(self) -> int:
        return int(self.tets.shape[0])

    def volumes(self, points: np.ndarray | None = None) -> np.ndarray:
        return tet_volumes(self.points if points is None else points, self.tets)

    def save(self, path) -> None:
        save_tetmesh(path, self)

    @classmethod
    def load(cls, path) -> "TetMesh":
        return load_tetmesh(path)


def tet_volumes(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Signed tetrahedron volumes ``det(b-a, c-a, d-a) / 6`` (vectorised)."""
    P = points[tets]
    a = P[:, 0]
    return np.einsum("ij,ij->i", np.cross(P[:, 1] - a, P[:, 2] - a), P[:, 3] - a) / 6.0


def orient_positive(points: np.ndarray, tets: np.ndarray) -> np.ndarray:
    """Return ``tets`` with the last two corners swapped wherever the signed volume is negative."""
    T = np.array(tets, dtype=np.int64, copy=True)
    neg = tet_volumes(points, T) < 0
    T[neg, 2], T[neg, 3] = T[neg, 3], T[neg, 2].copy()
    return T


def clean_tets(points: np.ndarray, tets: np.ndarray, rel_volume_tol: float = 1e-9):
    """Orient positively, drop slivers and unused vertices.

    A tet is dropped when ``|volume| <= rel_volume_tol * mean_edge_length**3`` (zero-volume
    tetrahedra make :class:`core.ARAPInterpolator` raise).  Returns ``(points, tets, n_dropped)``
    with the points compacted to those still in use (order preserved).
    """
    P = np.asarray(points, dtype=np.float64)
    T = orient_positive(P, tets)
    vol = tet_volumes(P, T)
    E = P[T[:, [1, 2, 3, 2, 3, 3]]] - P[T[:, [0, 0, 0, 1, 1, 2]]]
    mean_edge = float(np.mean(np.linalg.norm(E, axis=2))) if T.size else 1.0
    keep = vol > rel_volume_tol * mean_edge**3
    n_dropped = int(np.sum(~keep))
    T = T[keep]
    used = np.zeros(P.shape[0], dtype=bool)
    used[T.ravel()] = True
    remap = np.cumsum(used) - 1
    return P[used].copy(), remap[T], n_dropped


def tet_components(n_points: int, tets: np.ndarray) -> np.ndarray:
    """Connected-component label of every tetrahedron, (m,): tets sharing a vertex are connected."""
    m = tets.shape[0]
    inc = sp.coo_matrix(
        (np.ones(4 * m), (np.repeat(np.arange(m), 4), tets.ravel())), shape=(m, n_points)
    ).tocsr()
    _, labels = connected_components(inc @ inc.T, directed=False)
    return labels


@contextlib.contextmanager
def _in_temporary_directory():
    """chdir into a fresh temporary directory (fTetWild writes ``__tracked_surface.stl`` into the
    CWD) and always restore the previous CWD.  Serialised by a lock because the CWD is global."""
    with _chdir_lock:
        old = os.getcwd()
        with tempfile.TemporaryDirectory(prefix="arap_ftetwild_") as tmp:
            os.chdir(tmp)
            try:
                yield tmp
            finally:
                os.chdir(old)


def tetrahedralize(
    vertices,
    faces,
    *,
    edge_length: float | None = None,
    edge_length_abs: float | None = None,
    envelope: float | None = None,
    coarsen: bool = False,
    optimize: bool = True,
    stop_energy: float = 10.0,
    num_opt_iter: int = 80,
    threads: int = 0,
    simplify: bool = True,
    progress=None,
    quiet: bool = True,
) -> TetMesh:
    """Tetrahedralise the interior of a triangle surface with fTetWild.

    Parameters
    ----------
    vertices, faces : (n, 3) float and (m, 3) int surface.
    edge_length : ideal tet edge length relative to the bounding-box diagonal
        (default :data:`DEFAULT_EDGE_LENGTH`).  Larger is faster and coarser.
    edge_length_abs : absolute ideal edge length; overrides ``edge_length``.
    envelope : envelope size relative to the bounding-box diagonal (fTetWild's epsilon; default
        :data:`DEFAULT_ENVELOPE`).  Larger is faster; the surface is fitted less tightly.
    coarsen : let fTetWild coarsen the output as much as quality allows (about halves the time).
    threads : worker threads, 0 = all cores.
    progress : optional ``progress(fraction, message)`` callback.  fTetWild is one blocking call,
        so only stage boundaries (0, 0.05, 0.9, 1.0) are reported.

    Returns a positively oriented, cleaned :class:`TetMesh`; raises
    :class:`~core.volume.mode_choice.VolumeUnsuitable` when fTetWild finds no interior.  ``info`` holds the options, raw
    counts, the number of dropped slivers and the elapsed time.
    """
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.uint32)
    if V.ndim != 2 or V.shape[1] != 3 or V.shape[0] == 0:
        raise ValueError(f"vertices must be a non-empty (n, 3) array, got {V.shape}")
    if F.ndim != 2 or F.shape[1] != 3 or F.shape[0] == 0:
        raise ValueError(f"faces must be a non-empty (m, 3) array, got {F.shape}")
    el = DEFAULT_EDGE_LENGTH if edge_length is None else float(edge_length)
    if not (1e-6 <= el <= 1.0):
        raise ValueError(f"edge_length is relative to the bounding-box diagonal: 1e-6..1, got {el}")
    eps = DEFAULT_ENVELOPE if envelope is None else float(envelope)
    if not (0.0 < eps < 1.0):
        raise ValueError(f"envelope is relative to the bounding-box diagonal: (0, 1), got {eps}")
    if progress:
        progress(0.0, "tetrahedralising (fTetWild)")
    wrapper = load_ftetwild()
    # fTetWild's own tolerances are partly absolute: give it the surface centred and scaled to a unit
    # bounding-box diagonal (a micrometre-sized mesh took 70x longer), and scale its points back
    centre = 0.5 * (V.min(axis=0) + V.max(axis=0))
    size = float(np.linalg.norm(V.max(axis=0) - V.min(axis=0))) or 1.0
    t0 = time.perf_counter()
    with _in_temporary_directory():
        if progress:
            progress(0.05, "fTetWild running")
        pts, tets = wrapper.tetrahedralize_mesh(
            (V - centre) / size,
            F,
            bool(optimize),
            not simplify,
            el,
            0.0 if edge_length_abs is None else float(edge_length_abs) / size,
            eps,
            float(stop_energy),
            bool(coarsen),
            int(threads),
            int(num_opt_iter),
            6,
            bool(quiet),
            False,
            False,
            np.empty((0, 3), dtype=np.float64),
            np.empty((0, 4), dtype=np.int32),
            np.empty(0, dtype=np.float64),
        )
    elapsed = time.perf_counter() - t0
    pts = np.asarray(pts, dtype=np.float64) * size + centre
    tets = np.asarray(tets, dtype=np.int64)
    if tets.shape[0] == 0:
        raise VolumeUnsuitable(
            "the tetrahedraliser (fTetWild) found no interior: the surface is not closed enough to have "
            "an inside (an open sheet?); use Surface or Auto mode"
        )
    if progress:
        progress(0.9, "orienting and cleaning tetrahedra")
    raw_points, raw_tets = pts.shape[0], tets.shape[0]
    P, T, dropped = clean_tets(pts, tets)
    info = {
        "edge_length": el,
        "edge_length_abs": edge_length_abs,
        "envelope": eps,
        "coarsen": bool(coarsen),
        "raw_points": int(raw_points),
        "raw_tets": int(raw_tets),
        "dropped_tets": int(dropped),
        "seconds": elapsed,
    }
    if progress:
        progress(1.0, f"tetrahedralised: {T.shape[0]} tets, {P.shape[0]} vertices")
    return TetMesh(P, T, info)


def save_tetmesh(path, mesh: TetMesh) -> None:
    """Save a :class:`TetMesh` as ``.npz`` (points, tets and scalar info entries)."""
    info = {f"info_{k}": np.asarray(v if v is not None else np.nan) for k, v in mesh.info.items()}
    np.savez_compressed(path, points=mesh.points, tets=mesh.tets, **info)


def load_tetmesh(path) -> TetMesh:
    """Load a :class:`TetMesh` written by :func:`save_tetmesh` (orientation is re-checked)."""
    with np.load(path, allow_pickle=False) as data:
        points = np.asarray(data["points"], dtype=np.float64)
        tets = np.asarray(data["tets"], dtype=np.int64)
        info = {k[5:]: data[k].item() for k in data.files if k.startswith("info_")}
    if tets.size and (tets.min() < 0 or tets.max() >= points.shape[0]):
        raise ValueError(f"{path}: tets index missing points")
    return TetMesh(points, orient_positive(points, tets), info)
