"""Volumetric as-rigid-as-possible deformation of a tet mesh towards surface targets.

Builds the *target* tetrahedralisation of the pipeline (paper §3.2 needs compatible source and
target dissections; we obtain the target one by deforming the source one).  The energy is the
per-tetrahedron ARAP energy (Sorkine & Alexa, "As-Rigid-As-Possible Surface Modeling", SGP 2007,
in its volumetric, deformation-gradient form) plus soft positional constraints on the embedded
surface points:

    E(X, R) = sum_t vol_t || F_t(X) - R_t ||_F^2  +  w * || B X - Q ||^2,

with ``F_t(X) = D_s(X) D_m^{-1}`` the deformation gradient of tet ``t``, ``R_t`` a rotation,
``B`` the barycentric embedding matrix (:mod:`core.embedding`) and ``Q`` the target surface
positions.  ``w = constraint_weight * mean(diag(H))`` with ``H = G^T W G`` the (volume-weighted
cotangent) Laplacian; weights of 10-100 were found good, 1e4 leaves inverted tets.

Local/global iterations: the global step solves ``(H + w B^T B) X = G^T W R + w B^T Q`` with one
sparse LU factorisation (``splu`` with ``MMD_AT_PLUS_A`` ordering in symmetric mode — COLAMD, the
default, is very slow on 3D meshes) reused by every iteration; the local step takes the polar
rotation of each ``F_t`` (batched SVD, reflection-corrected).  The first iterate is the harmonic
solution (``R_t = I``), which already interpolates the prescribed surface.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

DEFAULT_CONSTRAINT_WEIGHT = 30.0


def gradient_operator(points: np.ndarray, tets: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Sparse ``G`` (3M, N) with ``(G X)[3t:3t+3] = F_t^T`` and the tet volumes (M,).

    ``F_t = [x1-x0, x2-x0, x3-x0] D_m^{-1}``, so ``F_t^T = D_m^{-T} [x1-x0; x2-x0; x3-x0]``.
    """
    P = points[tets]
    Dm = np.stack([P[:, 1] - P[:, 0], P[:, 2] - P[:, 0], P[:, 3] - P[:, 0]], axis=2)
    vol = np.linalg.det(Dm) / 6.0
    MinvT = np.transpose(np.linalg.inv(Dm), (0, 2, 1))  # (M,3,3): rows a, columns edge j
    M = tets.shape[0]
    # coefficient of vertex j (0..3) for output row a: C[t, a, j]
    C = np.empty((M, 3, 4))
    C[:, :, 1:] = MinvT
    C[:, :, 0] = -MinvT.sum(axis=2)
    rows = np.repeat(np.arange(3 * M), 4)
    cols = np.repeat(tets[:, None, :], 3, axis=1).ravel()
    G = sp.csr_matrix((C.ravel(), (rows, cols)), shape=(3 * M, points.shape[0]))
    return G, vol


def polar_rotations(F: np.ndarray) -> np.ndarray:
    """Closest proper rotations to a batch of 3x3 matrices (SVD, det-corrected)."""
    U, _, Vt = np.linalg.svd(F)
    d = np.sign(np.linalg.det(U @ Vt))
    d[d == 0] = 1.0
    U[:, :, 2] *= d[:, None]
    return U @ Vt


def factorize_spd(A: sp.spmatrix):
    """Sparse LU of a symmetric positive definite matrix, symmetric-mode settings."""
    return spla.splu(
        sp.csc_matrix(A),
        permc_spec="MMD_AT_PLUS_A",
        diag_pivot_thresh=0.0,
        options={"SymmetricMode": True},
    )


@dataclass
class DeformResult:
    points: np.ndarray  # (N, 3) deformed tet vertices
    iterations: int
    energy: list = field(default_factory=list)
    fit_rms: float = 0.0  # RMS of B X - Q
    inverted: int = 0
    timings: dict = field(default_factory=dict)
    relaxed_points: int = 0


def _local_global(lu, G, GtW, vol, Bc, Q, w_rows, rhs_c, X, iterations, tol, progress, energies,
                  it_offset, it_total):
    M = vol.shape[0]
    prev = np.inf
    it = 0
    for it in range(1, iterations + 1):
        Ft = (G @ X).reshape(M, 3, 3)  # F_t^T
        R = polar_rotations(np.transpose(Ft, (0, 2, 1)))
        RT = np.transpose(R, (0, 2, 1))
        fit = Bc @ X - Q
        e = float(np.sum(vol[:, None, None] * (Ft - RT) ** 2) + np.sum(w_rows[:, None] * fit**2))
        energies.append(e)
        X = lu.solve(GtW @ RT.reshape(3 * M, 3) + rhs_c)
        if progress:
            progress(min(1.0, (it_offset + it) / it_total),
                     f"target deformation: iteration {it_offset + it}, energy {e:.4g}")
        if prev < np.inf and abs(prev - e) <= tol * max(prev, 1e-300):
            break
        prev = e
    return X, it


def _inverted(X, T):
    P = X[T]
    return np.einsum(
        "ij,ij->i", np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0]), P[:, 3] - P[:, 0]
    ) <= 0


def arap_deform(
    points,
    tets,
    B: sp.spmatrix,
    targets,
    *,
    constraint_weight: float = DEFAULT_CONSTRAINT_WEIGHT,
    iterations: int = 30,
    tol: float = 1e-5,
    relax_rounds: int = 3,
    relax_factor: float = 0.1,
    point_weights=None,
    progress=None,
) -> DeformResult:
    """Deform the tet mesh ``(points, tets)`` so that ``B @ X`` approaches ``targets``, ARAP-style.

    ``constraint_weight`` is relative to ``mean(diag(H))``.  Iterates at most ``iterations``
    local/global steps, stopping when the relative energy decrease is below ``tol``.

    Inversion relaxation: where the target surface folds (e.g. the collapsed inside of a
    linear-blend-skinned joint) hard-ish constraints force tets to invert.  After convergence,
    the weights of the constraint points embedded in tets that share a vertex with an inverted tet
    are multiplied by ``relax_factor`` and the iterations continue (re-factorising), for at most
    ``relax_rounds`` rounds.  ``point_weights`` (n,) are optional relative multipliers of the
    constraint weight per point (e.g. small for points embedded far outside the mesh).  What the
    constraints then do not reach is left to the embedding
    residual of the morph (:mod:`core.volume_morph`), which keeps the endpoints exact.
    """
    X0 = np.asarray(points, dtype=np.float64)
    T = np.asarray(tets, dtype=np.int64)
    Q = np.asarray(targets, dtype=np.float64)
    timings = {"factorize": 0.0}
    t0 = time.perf_counter()
    G, vol = gradient_operator(X0, T)
    if np.any(vol <= 0):
        raise ValueError(f"{int(np.sum(vol <= 0))} source tets are not positively oriented")
    M, N = T.shape[0], X0.shape[0]
    Wv = np.repeat(vol, 3)
    GtW = (G.T.multiply(Wv[None, :])).tocsr()
    H = (GtW @ G).tocsr()
    w = float(constraint_weight) * float(H.diagonal().mean())
    Bc = sp.csr_matrix(B)
    n = Bc.shape[0]
    w_rows = np.full(n, w)
    if point_weights is not None:
        w_rows = w_rows * np.asarray(point_weights, dtype=np.float64)
    timings["assemble"] = time.perf_counter() - t0
    energies: list = []
    X = None
    it_total = iterations * (1 + relax_rounds)
    iters = 0
    relaxed_points = 0
    t_iter = 0.0
    for round_ in range(relax_rounds + 1):
        t0 = time.perf_counter()
        A = (H + Bc.T @ sp.diags(w_rows) @ Bc).tocsc()
        lu = factorize_spd(A)
        timings["factorize"] += time.perf_counter() - t0
        t0 = time.perf_counter()
        rhs_c = Bc.T @ (w_rows[:, None] * Q)
        if X is None:  # harmonic start: R_t = I
            X = lu.solve(GtW @ np.tile(np.eye(3), (M, 1)) + rhs_c)
        X, it = _local_global(lu, G, GtW, vol, Bc, Q, w_rows, rhs_c, X, iterations, tol,
                              progress, energies, iters, it_total)
        iters += it
        t_iter += time.perf_counter() - t0
        inv = _inverted(X, T)
        if not inv.any() or round_ == relax_rounds:
            break
        near = np.zeros(N, dtype=bool)
        near[T[inv].ravel()] = True
        tet_near = near[T].any(axis=1)
        # points whose embedding row touches a vertex of a tet next to an inverted one
        touch = (Bc @ tet_near_vertices(T, tet_near, N).astype(float)) > 0
        if not touch.any():
            break
        w_rows[touch] *= relax_factor
        relaxed_points += int(np.sum(touch))
    timings["iterate"] = t_iter
    fit = Bc @ X - Q
    return DeformResult(
        points=X,
        iterations=iters,
        energy=energies,
        fit_rms=float(np.sqrt(np.mean(np.sum(fit**2, axis=1)))),
        inverted=int(np.sum(_inverted(X, T))),
        timings=timings,
        relaxed_points=relaxed_points,
    )


def tet_near_vertices(T: np.ndarray, tet_mask: np.ndarray, N: int) -> np.ndarray:
    """Boolean (N,) mask of the vertices of the tets selected by ``tet_mask``."""
    v = np.zeros(N, dtype=bool)
    v[T[tet_mask].ravel()] = True
    return v
