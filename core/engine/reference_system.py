"""The factor-once least-squares system of one reference shape (paper §2.2, eqs. 8-11), with its gauge.

E(V) = sum_f w_f || A_f - B_f(V) ||_F^2 (eq. 8) for given per-simplex maps A_f. With V_f the
(d+1, d) vertex positions of f and G_f = C E_f^{-1} its constant (d+1, d) gradient operator,
B_f^T = G_f^T V_f, so E(V) = || W^{1/2} (K V - M) ||^2 with a sparse (m d, n) matrix K and the rows
of M = stacked A_f^T. Hence H = K^T W K (eq. 9, a cotangent-type Laplacian) and the right-hand
side is K^T W M (eqs. 10, 11). H depends only on the reference shape, so one factorisation serves
every frame, whatever maps the frames ask for: the pair morph (ARAPInterpolator, maps from
source to target) and the pose sequence (ARAPSequence, maps from the first key) both use it.

* ReferenceEnergy: w_f G_f, H and the lumped vertex masses of one reference shape, and the
  right-hand side K^T W M from maps (numpy: a sparse product) or from rotation and stretch factors
  (one compiled pass, core.engine.fused_rhs).
* ReferenceSystem: the translation gauge and the factor of H (of its Schur complement when many
  unknowns belong to one simplex only, core.engine.condensation). H is singular by the translations
  of each connected component: one vertex per component is pinned at 0 in the factorisation and
  each solution is translated afterwards (place), so that the component's mass-weighted centroid,
  or a chosen anchor vertex, lands where the caller wants it.
"""
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from . import jit
from .affine import batched_inv, edge_matrices, rotation_2d
from .condensation import Condensation
from .linear_solve import SPDFactor
from .quality import signed_volumes
from .rotations import rotation_from_vector

__all__ = ["ReferenceEnergy", "ReferenceSystem", "Placement", "WEIGHTINGS", "maps_from_factors"]

WEIGHTINGS = ("area", "uniform")


def maps_from_factors(rotations, stretches):
    """A_f = R_f S_f (eq. 3) from angles (m,) (2D) or rotation vectors (m, 3) (3D) and stretches (m, d, d)."""
    r = rotation_2d(rotations) if np.ndim(rotations) == 1 else rotation_from_vector(rotations)
    return r @ stretches


class ReferenceEnergy:
    """The quadratic form of eq. 8 for one reference shape: w_f G_f, H = K^T W K (eq. 9), masses.

    inv_edges: E_f^{-1} of the reference simplices (m, d, d); volumes: their unsigned sizes (m,);
    weighting: "area" (w_f = reference area/volume) or "uniform" (w_f = 1, the paper's sum).
    """

    def __init__(self, inv_edges, volumes, simplices, weighting="area"):
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
        m, d, _ = inv_edges.shape
        n = int(simplices.max()) + 1
        grad = np.vstack([-np.ones((1, d)), np.eye(d)])[None] @ inv_edges  # G_f, (m, d+1, d): E = V_f^T C
        self.n, self.dim = n, d
        self.simplices = np.ascontiguousarray(simplices)
        self.volumes = volumes
        self.weights = volumes if weighting == "area" else np.ones(m)
        vals = grad * self.weights[:, None, None]
        self.weighted_gradients = np.ascontiguousarray(vals)  # w_f G_f, (m, d+1, d): what a compiled pass scatters
        self._ktw = None
        local = np.einsum("mij,mkj->mik", vals, grad)  # element matrices w_f G_f G_f^T, (m, d+1, d+1)
        if jit.worth_compiling(m):
            indptr, indices, data = jit.kernels("engine.assembly_kernels").assemble(
                self.simplices.astype(np.int64), local, n)
            index = np.int32 if indptr[-1] < 2**31 else np.int64  # as scipy would store them
            self.h = sp.csc_matrix((data, indices.astype(index), indptr.astype(index)), shape=(n, n))
        else:
            hr = np.repeat(simplices, d + 1, axis=1).ravel()
            hc = np.tile(simplices, (1, d + 1)).ravel()
            self.h = sp.csc_matrix((local.ravel(), (hr, hc)), shape=(n, n))
        # lumped vertex masses for the centroid gauge
        self.masses = np.bincount(simplices.ravel(), np.repeat(volumes, d + 1), minlength=n) / (d + 1)

    @classmethod
    def from_shape(cls, reference, simplices, weighting="area"):
        """The energy of reference points (n, d) with simplices (m, d+1) of non-zero size."""
        inv_edges = batched_inv(edge_matrices(reference, simplices))
        return cls(inv_edges, np.abs(signed_volumes(reference, simplices)), simplices, weighting)

    @property
    def ktw(self):
        """K^T W as an (n, m d) CSR matrix (numpy path; built on first use): rhs = K^T W M."""
        if self._ktw is None:
            m, k, d = self.weighted_gradients.shape
            rows = np.repeat(np.arange(m * d).reshape(m, 1, d), k, axis=1)  # row f*d + j
            cols = np.repeat(self.simplices[:, :, None], d, axis=2)
            vals = self.weighted_gradients.ravel()
            self._ktw = sp.csr_matrix((vals, (cols.ravel(), rows.ravel())), shape=(self.n, m * d))
        return self._ktw

    def rhs(self, maps_transposed):
        """K^T W M (eq. 10) for M given as (m, d, d) stacked A_f^T (numpy path), (n, d)."""
        m, d, _ = maps_transposed.shape
        return self.ktw @ maps_transposed.reshape(m * d, d)

    def rhs_from_factors(self, rotations, stretches, compiled=True):
        """K^T W M for A_f = R_f S_f given per simplex: angles (m,) / rotation vectors (m, 3), S (m, d, d).

        The seam for callers with their own rotation and stretch paths; (n, d). compiled=False
        (or no numba) runs the numpy path.
        """
        if not (compiled and jit.available()):
            return self.rhs(np.swapaxes(maps_from_factors(rotations, stretches), -1, -2))
        out = np.empty((self.n, self.dim))
        k = jit.kernels()
        fn = k.rhs_factors_2d if self.dim == 2 else k.rhs_factors_3d
        fn(np.ascontiguousarray(rotations, dtype=np.float64), np.ascontiguousarray(stretches, dtype=np.float64),
           self.simplices, self.weighted_gradients, out, 0)
        return out


class _ComponentGauge:
    """Centroids and shifts of the connected components of a mesh, by the energy's masses: compiled
    passes (core.engine.gauge_kernels) on large meshes, else numpy (several components only)."""

    def __init__(self, labels, ncomp, masses):
        self.labels, self.ncomp = labels.astype(np.int64), ncomp
        totals = np.bincount(labels, masses, minlength=ncomp)
        self.weights = np.ascontiguousarray(masses / totals[labels])
        self.compiled = jit.worth_compiling(len(labels))
        if self.compiled:
            k = jit.kernels("engine.gauge_kernels")
            x = np.zeros((1, 1))
            k.shift_components(x, np.zeros(1, np.int64), k.component_centroids(x, np.zeros(1, np.int64),
                                                                               np.ones(1), 1))

    def centroids(self, x):
        if self.compiled:
            return jit.kernels("engine.gauge_kernels").component_centroids(
                np.ascontiguousarray(x), self.labels, self.weights, self.ncomp)
        return np.stack([np.bincount(self.labels, self.weights * x[:, j], minlength=self.ncomp)
                         for j in range(x.shape[1])], axis=1)

    def shift(self, x, shift):
        jit.kernels("engine.gauge_kernels").shift_components(x, self.labels, np.ascontiguousarray(shift))


@dataclass
class Placement:
    """Where one solution goes (ReferenceSystem.place): each component's centroid (ncomp, d) and,
    with an anchor, the anchor vertex's position (d,)."""

    centroids: np.ndarray
    anchor: np.ndarray = None


class ReferenceSystem:
    """The factor of H (eq. 9) of a ReferenceEnergy and the translation gauge.

    anchor: None (every component is placed by its centroid) or a vertex index (its component is
    placed by that vertex, the others by their centroids). solver: SPDFactor backend.
    coords: the reference positions (n, d), which guide the factor's ordering (optional).
    """

    def __init__(self, energy, *, anchor=None, solver="auto", factor=True, coords=None):
        """factor=False: the gauge only (callers that factor blended matrices themselves)."""
        self.energy, self.anchor, self.solver = energy, anchor, solver
        n = self.n = energy.n
        self.ncomp, self.labels = connected_components(energy.h, directed=False)
        # pinned vertex per component: the anchor in its component, else its last vertex, so
        # that for one component the free unknowns are the prefix 0..n-2 (slices, no gathers)
        pinned = np.full(self.ncomp, -1)
        np.maximum.at(pinned, self.labels, np.arange(n))
        if anchor is not None:
            pinned[self.labels[anchor]] = anchor
        self.pinned = pinned
        free = np.ones(n, bool)
        free[pinned] = False
        self.free = np.flatnonzero(free)
        free_positions = np.cumsum(free) - 1
        free_positions[~free] = -1
        if np.array_equal(self.free, np.arange(len(self.free))):
            self.free = slice(0, len(self.free))
        # several components, or one on a mesh large enough for the compiled passes (einsum otherwise)
        use_gauge = self.ncomp > 1 or jit.worth_compiling(n)
        self._gauge = _ComponentGauge(self.labels, self.ncomp, energy.masses) if use_gauge else None
        self.condensation, self.factor = None, None
        if factor:
            h_free = self.free_block(energy.h)
            self.condensation = Condensation.find(h_free, energy.simplices, free_positions, n)
            coords = None if coords is None else np.asarray(coords)[self.free]
            if self.condensation is not None:
                h_free = self.condensation.reduced(h_free)
                coords = None if coords is None else coords[self.condensation.kept]
            # a volume's or a planar mesh's matrix, not a Surface-mode (condensed) surface's
            self.factor = SPDFactor(h_free, backend=solver, coords=coords,
                                    surface=self.condensation is not None)

    def free_block(self, h):
        """The rows and columns of the free unknowns of an (n, n) matrix, for SPDFactor."""
        return h[self.free][:, self.free]

    @property
    def block_columns(self):
        """Right-hand-side columns per factor call that amortise best."""
        return self.factor.preferred_columns

    def expand(self, x_free):
        """Full (n, c) solution from the free unknowns (n_free, c), pinned vertices at 0."""
        x = np.empty((self.n, x_free.shape[1]))
        x[self.pinned] = 0.0
        x[self.free] = x_free
        return x

    def solve_free(self, b_free, out=None):
        """The free unknowns (n_free, c) of H x = b from its free rows b_free (n_free, c): one factor
        call, with the condensed unknowns eliminated before and recovered after
        (core.engine.condensation); into `out` (n_free, c, C-contiguous) if given."""
        c = self.condensation
        if c is None:
            return self.factor.solve(b_free, out)
        kept = out[c.kept] if out is not None and isinstance(c.kept, slice) else None  # a view: solved in place
        return c.recover(self.factor.solve(c.reduce(b_free), kept), b_free, out)

    def solve(self, b_free):
        """Full (n, c) solution of H x = b (b on the free rows, (n_free, c)), pinned vertices at 0."""
        return self.expand(self.solve_free(b_free))

    def centroids(self, x, masses=None):
        """Mass-weighted centroid of every connected component of points x (n, d): (ncomp, d).

        masses: (n,), default the energy's lumped masses.
        """
        if masses is None and self._gauge is not None:
            return self._gauge.centroids(x)
        masses = self.energy.masses if masses is None else masses
        if self.ncomp == 1:
            # einsum, not BLAS: a threaded gemv costs milliseconds of thread wake-up per frame
            return np.einsum("i,ij->j", masses, x)[None] / masses.sum()
        tot = np.bincount(self.labels, masses, minlength=self.ncomp)
        return np.stack(
            [np.bincount(self.labels, masses * x[:, j], minlength=self.ncomp) for j in range(x.shape[1])],
            axis=1,
        ) / tot[:, None]

    def place(self, x, placement, masses=None):
        """Translate each component of x (n, d) in place to its Placement: its centroid (by masses,
        default the energy's) to placement.centroids -- or, for the anchor's component, the anchor
        vertex to placement.anchor."""
        shift = placement.centroids - self.centroids(x, masses)
        if self.anchor is not None:
            shift[self.labels[self.anchor]] = placement.anchor - x[self.anchor]
        if self._gauge is not None and self._gauge.compiled:
            self._gauge.shift(x, shift)
        elif self.ncomp == 1:
            x += shift[0]
        else:
            x += shift[self.labels]
        return x

    def positions(self, b_free, placements, out=None):
        """Step 3 of a frame: positions (k, n, d) from k right-hand sides side by side (n_free, k d),
        one factor call, each frame translated to its Placement; into `out` (k, n, d) if given."""
        d = b_free.shape[1] // len(placements)
        out = np.empty((len(placements), self.n, d)) if out is None else out
        # one frame: solved straight into its free rows; several: one solve, then each copied out
        direct = len(placements) == 1 and isinstance(self.free, slice) and out[0].flags.c_contiguous
        sol = None if direct else self.solve_free(b_free)
        for i, placement in enumerate(placements):
            x = out[i]  # expanded in place: the pinned vertices at 0, the free ones solved
            x[self.pinned] = 0.0
            if direct:
                self.solve_free(b_free, x[self.free])
            else:
                x[self.free] = sol[:, i * d : (i + 1) * d]
            self.place(x, placement)
        return out
