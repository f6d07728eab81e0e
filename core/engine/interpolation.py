"""As-rigid-as-possible interpolation of compatible simplicial complexes (paper §2).

For every simplex f the linear map A_f source -> target (eq. 1) is factored as
A_f = R_f S_f (eq. 3) and interpolated as A_f(t) = R_f(t) ((1 - t) I + t S_f)
(eq. 5). The vertex positions V(t) minimise

    E(t) = sum_f w_f || A_f(t) - B_f(t) ||_F^2                    (eq. 8)

where B_f(t) is the linear part of the map source simplex -> simplex of V(t)
(eq. 7). E is quadratic in V; its matrix H (eq. 9) does not depend on t, so it
is factored once and every t costs one right-hand side G(t) and a
back-substitution for all coordinates together (eqs. 10, 11).

Written as least squares: B_f(t)^T = G_f^T V_f, with V_f the (d+1, d) vertex
positions of f and G_f = C E_P^{-1} its constant (d+1, d) gradient operator, so
E(t) = || W^{1/2} (K V - M(t)) ||^2 with a sparse (m d, n) matrix K,
H = K^T W K (a cotangent-type Laplacian) and G(t) = -K^T W M(t).
"""
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from .affine import affine_maps, batched_inv, edge_matrices, polar_decomposition, proper_svd, rotation_2d
from .linear_solve import SPDFactor
from .quality import count_flipped, rigidity_error, signed_volumes
from .rotations import (
    consistent_branches,
    rodrigues_terms,
    rotation_angle_2d,
    rotation_from_vector,
    rotation_vector,
)
from .topology import simplex_adjacency
from .validation import first_indices, validate_simplicial_pair

__all__ = ["ARAPInterpolator"]

_ROTATIONS = ("polar", "svd", "linear")
_WEIGHTINGS = ("area", "uniform")


class _MapInterpolation:
    """A_f(t) for all simplices of one direction (source -> target), as rows of M(t).

    polar (eq. 5): 2D in closed form from the angle gamma and S; 3D (Rodrigues)
    exp(t r) = I + sin(t theta) K + (1 - cos(t theta)) K^2 = sum_k alpha_k(t) B_k with
    per-simplex scalars alpha_k, so A(t) = sum_k alpha_k(t) ((1 - t) B_k + t B_k S)
    costs one batched product per frame.
    svd (eq. 4): A(t) = R_{t alpha} ((1 - t) I + t D) R_{t beta}.
    """

    def __init__(self, a, adjacency, rotation):
        self.dim = a.shape[-1]
        self.rotation = rotation
        m, d = len(a), self.dim
        if rotation == "polar":
            r, s = polar_decomposition(a)
            self.stretch = s
            if d == 2:  # closed form per frame: the angle and the 3 entries of S
                self.angle = consistent_branches(rotation_angle_2d(r), adjacency)
                self._s2 = (s[:, 0, 0].copy(), s[:, 0, 1].copy(), s[:, 1, 1].copy())
                return
            self.rotvec = consistent_branches(rotation_vector(r), adjacency)
            self.angle, k, k2 = rodrigues_terms(self.rotvec)
            # M(t) holds A_f(t)^T = sum_k alpha_k(t) ((1 - t) B_k^T + t S B_k^T) with
            # B = (I, K, K^2), K^T = -K, (K^2)^T = K^2: store the 2K transposed terms per
            # simplex, (m, 2K, 9), so a frame is one batched product
            terms = np.empty((m, 6, 9))
            terms[:, 0] = np.eye(3).ravel()
            terms[:, 3] = s.reshape(m, 9)
            for j, bt in enumerate((-k, k2), start=1):
                terms[:, j] = bt.reshape(m, 9)
                terms[:, 3 + j] = (s @ bt).reshape(m, 9)
            self._terms = terms
        else:  # svd
            u, sig, vt = proper_svd(a)
            self.sigma = sig
            if d == 2:
                self.alpha = rotation_angle_2d(u)
                self.beta = rotation_angle_2d(vt)
            else:
                self.alpha = rotation_vector(u)
                self.beta = rotation_vector(vt)

    def _coefficients(self, t):
        """alpha_k(t) of R(t) = I + sin(t theta) K + (1 - cos(t theta)) K^2, shape (3, m)."""
        ang = t * self.angle
        return np.stack([np.ones_like(ang), np.sin(ang), 1.0 - np.cos(ang)])

    def maps(self, t):
        """A_f(t), shape (m, d, d)."""
        return np.swapaxes(self.maps_transposed(t), -1, -2)

    def maps_transposed(self, t):
        """A_f(t)^T, shape (m, d, d) -- the rows of M(t)."""
        if self.rotation == "polar" and self.dim == 2:
            ang = t * self.angle
            c, sn = np.cos(ang), np.sin(ang)
            s00, s01, s11 = self._s2
            t00, t01, t11 = (1.0 - t) + t * s00, t * s01, (1.0 - t) + t * s11  # (1 - t) I + t S
            out = np.empty((len(ang), 2, 2))  # A = R_{t gamma} T, stored transposed
            out[:, 0, 0] = c * t00 - sn * t01
            out[:, 0, 1] = sn * t00 + c * t01
            out[:, 1, 0] = c * t01 - sn * t11
            out[:, 1, 1] = sn * t01 + c * t11
            return out
        if self.rotation == "polar":
            c = self._coefficients(t)  # (K, m)
            w = np.concatenate([(1.0 - t) * c, t * c]).T  # (m, 2K)
            m, d = len(w), self.dim
            return np.einsum("mj,mjq->mq", w, self._terms).reshape(m, d, d)
        d = self.dim
        mid = np.zeros((len(self.sigma), d, d))
        idx = np.arange(d)
        mid[:, idx, idx] = (1.0 - t) + t * self.sigma
        if d == 2:
            ra, rb = rotation_2d(t * self.alpha), rotation_2d(t * self.beta)
        else:
            ra, rb = rotation_from_vector(t * self.alpha), rotation_from_vector(t * self.beta)
        return np.swapaxes(ra @ mid @ rb, -1, -2)


class _Energy:
    """The quadratic form of eq. 8 for one reference shape: K^T W and H = K^T W K (eq. 9)."""

    def __init__(self, reference, simplices, weighting):
        n, d = reference.shape
        m = len(simplices)
        e = edge_matrices(reference, simplices)
        c = np.vstack([-np.ones((1, d)), np.eye(d)])  # (d+1, d): E = V_f^T C
        grad = c[None] @ batched_inv(e)  # G_f, (m, d+1, d)
        self.volumes = np.abs(signed_volumes(reference, simplices))
        self.weights = self.volumes if weighting == "area" else np.ones(m)
        rows = np.repeat(np.arange(m * d).reshape(m, 1, d), d + 1, axis=1)  # row f*d + j
        cols = np.repeat(simplices[:, :, None], d, axis=2)
        vals = grad * self.weights[:, None, None]
        # K^T W as an (n, m d) CSR matrix: the right-hand side is K^T W M(t)
        self.ktw = sp.csr_matrix((vals.ravel(), (cols.ravel(), rows.ravel())), shape=(n, m * d))
        # H = K^T W K assembled from the element matrices w_f G_f G_f^T, (m, d+1, d+1)
        local = np.einsum("mij,mkj->mik", vals, grad)
        hr = np.repeat(simplices, d + 1, axis=1).ravel()
        hc = np.tile(simplices, (1, d + 1)).ravel()
        self.h = sp.csc_matrix((local.ravel(), (hr, hc)), shape=(n, n))
        # lumped vertex masses for the centroid gauge
        self.masses = np.bincount(simplices.ravel(), np.repeat(self.volumes, d + 1), minlength=n) / (d + 1)

    def rhs(self, mt):
        """K^T W M(t) for M(t) given as (m, d, d) stacked A_f(t)^T."""
        m, d, _ = mt.shape
        return self.ktw @ mt.reshape(m * d, d)


class ARAPInterpolator:
    """As-rigid-as-possible shape interpolation between two compatible simplicial complexes.

    Parameters
    ----------
    source, target : (n, 2) or (n, 3) array_like
        Vertex positions of the two shapes; vertex i corresponds to vertex i.
    simplices : (m, 3) triangles (2D) or (m, 4) tetrahedra (3D), int
    symmetric : bool
        Blend the energies of both directions, E = (1 - t) E-> + t E<- (§2.3,
        eqs. 12-14); then morph(P -> Q)(t) == morph(Q -> P)(1 - t), at the price of
        one factorisation per t. Outside [0, 1] the energy weights are clamped to
        [0, 1] so that the blended energy stays positive definite.
    weighting : "area" (default) or "uniform"
        w_f = source area/volume (resolution independent) or 1 (the paper's sum).
    anchor : "centroid" (default) or int
        Translation gauge. "centroid": the area-weighted centroid of each connected
        component moves linearly source -> target, independent of the vertex
        numbering. int: that vertex moves linearly (the paper's choice, §2.2); other
        connected components still use their centroid.
    rotation : "polar" (default, eq. 5), "svd" (eq. 4) or "linear"
        "linear" is plain vertex blending (1 - t) P + t Q -- the minimiser of eq. 8
        for A(t) = (1 - t) I + t A -- kept for comparison.
    allow_flipped : bool
        A target simplex whose map has det A <= 0 is a flipped input and raises
        ValueError by default. With allow_flipped=True it is factored with a proper
        rotation and an indefinite S (never a reflection) and listed in
        `flipped_input`.
    solver : "auto" (default), "cholesky" or "superlu"
        Sparse factorisation backend (see linear_solve.SPDFactor).

    Examples
    --------
    >>> morph = ARAPInterpolator(P, Q, triangles)
    >>> V = morph(0.5)                 # (n, d) float64
    >>> Vs = morph.frames([0, .5, 1])  # (3, n, d)
    """

    def __init__(
        self,
        source,
        target,
        simplices,
        *,
        symmetric=False,
        weighting="area",
        anchor="centroid",
        rotation="polar",
        allow_flipped=False,
        solver="auto",
    ):
        if rotation not in _ROTATIONS:
            raise ValueError(f"rotation must be one of {_ROTATIONS}, got {rotation!r}")
        if weighting not in _WEIGHTINGS:
            raise ValueError(f"weighting must be one of {_WEIGHTINGS}, got {weighting!r}")
        p, q, s = validate_simplicial_pair(source, target, simplices)
        n, d = p.shape
        if not (isinstance(anchor, str) and anchor == "centroid"):
            if isinstance(anchor, (bool, np.bool_)) or not isinstance(anchor, (int, np.integer)):
                raise ValueError(f"anchor must be 'centroid' or a vertex index, got {anchor!r}")
            if not 0 <= int(anchor) < n:
                raise ValueError(f"anchor vertex {anchor} is out of range [0, {n})")
            anchor = int(anchor)
        self.source, self.target, self.simplices = p, q, s
        self.dim = d
        self.symmetric = bool(symmetric)
        self.weighting, self.anchor, self.rotation = weighting, anchor, rotation
        self.solver = solver

        diag = float(np.linalg.norm(np.ptp(np.vstack([p, q]), axis=0)))
        scale = max(diag, np.finfo(float).tiny)
        vol_p = signed_volumes(p, s)
        tiny = 1e-12 * scale**d
        degenerate = np.flatnonzero(np.abs(vol_p) <= tiny)
        if len(degenerate):
            kind = "area" if d == 2 else "volume"
            raise ValueError(
                f"source simplices {first_indices(degenerate)} have zero {kind} "
                f"(first: vertices {s[degenerate[0]].tolist()}); remove or repair them"
            )
        vol_q = signed_volumes(q, s)
        self.flipped_input = np.flatnonzero(vol_q * np.sign(vol_p) <= tiny)
        if len(self.flipped_input) and not allow_flipped:
            raise ValueError(
                f"target simplices {first_indices(self.flipped_input)} are flipped or degenerate "
                "relative to the source (det A <= 0): the target is inverted there. Repair the "
                "target, or pass allow_flipped=True to morph anyway without reflections"
            )
        self._source_sign = np.sign(vol_p)
        self._scale = scale
        if rotation == "linear":
            return

        adjacency = simplex_adjacency(s, n)
        self._fwd_energy = _Energy(p, s, weighting)
        self._fwd = _MapInterpolation(affine_maps(p, q, s), adjacency, rotation)
        self._setup_gauge(self._fwd_energy.h)
        if self.symmetric:
            if np.any(np.abs(vol_q) <= tiny):
                raise ValueError(
                    f"target simplices {first_indices(np.flatnonzero(np.abs(vol_q) <= tiny))} have "
                    "zero size: the symmetric variant needs non-degenerate target simplices"
                )
            self._bwd_energy = _Energy(q, s, weighting)
            self._bwd = _MapInterpolation(affine_maps(q, p, s), adjacency, rotation)
        else:
            self._factor = SPDFactor(self._fwd_energy.h[self._free_idx][:, self._free_idx], backend=solver)

    # ------------------------------------------------------------------ gauge
    def _setup_gauge(self, h):
        n = len(self.source)
        ncomp, labels = connected_components(h, directed=False)
        # pinned vertex per component: the anchor in its component, else its last vertex, so
        # that for one component the free unknowns are the prefix 0..n-2 (slices, no gathers)
        last = np.full(ncomp, -1)
        np.maximum.at(last, labels, np.arange(n))
        if isinstance(self.anchor, int):
            last[labels[self.anchor]] = self.anchor
        self._labels, self._ncomp, self._pinned = labels, ncomp, last
        free = np.ones(n, bool)
        free[last] = False
        self._free_idx = np.flatnonzero(free)
        if np.array_equal(self._free_idx, np.arange(len(self._free_idx))):
            self._free_idx = slice(0, len(self._free_idx))
        m0 = self._fwd_energy.masses
        self._ends = (self._centroids(self.source, m0), self._centroids(self.target, m0))

    def _expand(self, x_free):
        """Full (n, d) solution from the free unknowns, pinned vertices at 0."""
        x = np.zeros((len(self.source), x_free.shape[1]))
        x[self._free_idx] = x_free
        return x

    def _centroids(self, x, masses):
        """Mass-weighted centroid of every connected component, (ncomp, d)."""
        if self._ncomp == 1:
            return (masses @ x)[None] / masses.sum()
        tot = np.bincount(self._labels, masses, minlength=self._ncomp)
        return np.stack(
            [np.bincount(self._labels, masses * x[:, j], minlength=self._ncomp) for j in range(x.shape[1])],
            axis=1,
        ) / tot[:, None]

    def _apply_gauge(self, x, t, masses, ends=None):
        """Translate each component of a solution (pinned vertex at 0) to its place at t, in place.

        ends: precomputed centroids (source, target) for these masses.
        """
        if ends is None:
            ends = (self._centroids(self.source, masses), self._centroids(self.target, masses))
        c_p, c_q = ends
        shift = (1.0 - t) * c_p + t * c_q - self._centroids(x, masses)
        if isinstance(self.anchor, int):
            a = self.anchor
            shift[self._labels[a]] = (1.0 - t) * self.source[a] + t * self.target[a] - x[a]
        x += shift[0] if self._ncomp == 1 else shift[self._labels]
        return x

    # ---------------------------------------------------------------- solving
    def _rhs_forward(self, t):
        return self._fwd_energy.rhs(self._fwd.maps_transposed(t))

    def _solve_symmetric(self, t):
        lam = float(np.clip(t, 0.0, 1.0))
        h = (1.0 - lam) * self._fwd_energy.h + lam * self._bwd_energy.h
        b = (1.0 - lam) * self._rhs_forward(t) + lam * self._bwd_energy.rhs(self._bwd.maps_transposed(1.0 - t))
        x = self._expand(SPDFactor(h[self._free_idx][:, self._free_idx], backend=self.solver).solve(b[self._free_idx]))
        masses = (1.0 - lam) * self._fwd_energy.masses + lam * self._bwd_energy.masses
        return self._apply_gauge(x, t, masses)

    def __call__(self, t):
        """Vertex positions V(t), (n, d) float64, for any real t (eq. 11)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite number, got {t}")
        if self.rotation == "linear":
            return (1.0 - t) * self.source + t * self.target
        if self.symmetric:
            return self._solve_symmetric(t)
        x = self._expand(self._factor.solve(self._rhs_forward(t)[self._free_idx]))
        return self._apply_gauge(x, t, self._fwd_energy.masses, self._ends)

    def frames(self, ts):
        """V(t) for every t in ts, (k, n, d).

        Non-symmetric morphs back-substitute several frames per solver call (the
        factor's preferred block of right-hand-side columns), which is cheaper than
        one call per frame with the Cholesky backend.
        """
        ts = np.asarray(ts, dtype=np.float64).ravel()
        n, d = self.source.shape
        if not np.all(np.isfinite(ts)):
            raise ValueError("every t must be a finite number")
        if self.rotation == "linear" or self.symmetric or len(ts) == 0:
            return np.array([self(t) for t in ts]).reshape(len(ts), n, d)
        out = np.empty((len(ts), n, d))
        block = max(1, self._factor.preferred_columns // d)
        for start in range(0, len(ts), block):
            chunk = ts[start : start + block]
            b = np.concatenate([self._rhs_forward(t)[self._free_idx] for t in chunk], axis=1)
            sol = self._factor.solve(b)
            for i, t in enumerate(chunk):
                x = self._expand(sol[:, i * d : (i + 1) * d])
                out[start + i] = self._apply_gauge(x, t, self._fwd_energy.masses, self._ends)
        return out

    # ----------------------------------------------------------- diagnostics
    @property
    def rotations(self):
        """Per-simplex rotation of the polar factor after branch selection.

        (m,) angles in radians (2D) or (m, 3) rotation vectors (3D); None unless rotation="polar".
        """
        if self.rotation != "polar":
            return None
        return self._fwd.angle if self.dim == 2 else self._fwd.rotvec

    def target_maps(self, t):
        """The ideal per-simplex maps A_f(t) of the source -> target direction, (m, d, d)."""
        if self.rotation == "linear":
            a = affine_maps(self.source, self.target, self.simplices)
            return (1.0 - t) * np.eye(self.dim) + t * a
        return self._fwd.maps(t)

    def flipped(self, t_or_points):
        """Number of simplices flipped relative to the source at t (or for given points)."""
        v = self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points
        return count_flipped(v, self.simplices, self._source_sign)

    def rigidity(self, t_or_points):
        """Rigidity error (quality.rigidity_error) of V(t) (or of given points) w.r.t. the source."""
        v = self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points
        return rigidity_error(self.source, v, self.simplices)
