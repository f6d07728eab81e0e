"""The factor-once least-squares system of one reference shape (paper §2.2, eqs. 8-11), with its gauge.

E(V) = sum_f w_f || A_f - B_f(V) ||_F^2 (eq. 8) for given per-simplex maps A_f, written as
|| W^{1/2} (K V - M) ||^2 with the rows of M = stacked A_f^T, so H = K^T W K (eq. 9) and the
right-hand side is K^T W M (eqs. 10, 11). H depends only on the reference shape, hence one
factorisation serves every frame, whatever maps the frames ask for.

H is singular by the translations of each connected component: one vertex per component is
pinned at 0 in the factorisation and the solution is translated afterwards, either so that the
component's mass-weighted centroid (lumped reference volumes) or a chosen anchor vertex lands
where the caller wants it.

This is the engine's pair solver (ARAPInterpolator's energy assembly and gauge) as a building
block of its own, so that a pose sequence can share it; it does the same arithmetic.
"""
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .affine import batched_inv, edge_matrices
from .linear_solve import SPDFactor
from .quality import signed_volumes

__all__ = ["ReferenceSystem", "WEIGHTINGS"]

WEIGHTINGS = ("area", "uniform")


class ReferenceSystem:
    """K^T W, the factor of H (eq. 9) and the translation gauge for one reference shape.

    reference: (n, d) points; simplices (m, d+1) with non-zero reference volumes.
    weighting: "area" (w_f = reference area/volume) or "uniform" (w_f = 1).
    anchor: None (every component is placed by its centroid) or a vertex index (its
    component is placed by that vertex, the others by their centroids).
    """

    def __init__(self, reference, simplices, *, weighting="area", anchor=None, solver="auto"):
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
        n, d = reference.shape
        m = len(simplices)
        self.n, self.dim, self.anchor = n, d, anchor
        grad = np.vstack([-np.ones((1, d)), np.eye(d)])[None] @ batched_inv(edge_matrices(reference, simplices))
        volumes = np.abs(signed_volumes(reference, simplices))
        weights = volumes if weighting == "area" else np.ones(m)
        rows = np.repeat(np.arange(m * d).reshape(m, 1, d), d + 1, axis=1)  # row f*d + j
        cols = np.repeat(simplices[:, :, None], d, axis=2)
        vals = grad * weights[:, None, None]
        self.weighted_gradients = vals  # w_f G_f, (m, d+1, d): what a compiled pass scatters
        self.ktw = sp.csr_matrix((vals.ravel(), (cols.ravel(), rows.ravel())), shape=(n, m * d))
        local = np.einsum("mij,mkj->mik", vals, grad)  # element matrices w_f G_f G_f^T
        hr = np.repeat(simplices, d + 1, axis=1).ravel()
        hc = np.tile(simplices, (1, d + 1)).ravel()
        h = sp.csc_matrix((local.ravel(), (hr, hc)), shape=(n, n))
        self.masses = np.bincount(simplices.ravel(), np.repeat(volumes, d + 1), minlength=n) / (d + 1)

        self.ncomp, self.labels = connected_components(h, directed=False)
        # pinned vertex per component: the anchor in its component, else its last vertex, so
        # that for one component the free unknowns are the prefix 0..n-2 (slices, no gathers)
        pinned = np.full(self.ncomp, -1)
        np.maximum.at(pinned, self.labels, np.arange(n))
        if anchor is not None:
            pinned[self.labels[anchor]] = anchor
        free = np.ones(n, bool)
        free[pinned] = False
        self.free = np.flatnonzero(free)
        if np.array_equal(self.free, np.arange(len(self.free))):
            self.free = slice(0, len(self.free))
        self.factor = SPDFactor(h[self.free][:, self.free], backend=solver)

    @property
    def block_columns(self):
        """Right-hand-side columns per factor call that amortise best."""
        return self.factor.preferred_columns

    def rhs(self, maps_transposed):
        """K^T W M for M given as (m, d, d) stacked A_f^T, free rows only: (n_free, d)."""
        m, d, _ = maps_transposed.shape
        return (self.ktw @ maps_transposed.reshape(m * d, d))[self.free]

    def solve(self, b):
        """Full (n, c) solution of H x = b (b on the free rows, (n_free, c)), pinned vertices at 0."""
        x = np.zeros((self.n, b.shape[1]))
        x[self.free] = self.factor.solve(b)
        return x

    def centroids(self, x):
        """Mass-weighted centroid of every connected component of points x (n, d): (ncomp, d)."""
        if self.ncomp == 1:
            return (self.masses @ x)[None] / self.masses.sum()
        tot = np.bincount(self.labels, self.masses, minlength=self.ncomp)
        return np.stack(
            [np.bincount(self.labels, self.masses * x[:, j], minlength=self.ncomp) for j in range(x.shape[1])],
            axis=1,
        ) / tot[:, None]

    def place(self, x, centroids, anchor_position=None):
        """Translate each component of x (n, d) in place so that its centroid is at centroids
        (ncomp, d) -- or, for the anchor's component, the anchor vertex at anchor_position."""
        shift = centroids - self.centroids(x)
        if self.anchor is not None:
            shift[self.labels[self.anchor]] = anchor_position - x[self.anchor]
        x += shift[0] if self.ncomp == 1 else shift[self.labels]
        return x
