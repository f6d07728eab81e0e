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

A frame is three steps, kept apart so that other callers (e.g. several key shapes) can feed
their own rotations and stretches into steps 2 and 3:
1. per-simplex factors R_f(t), S_f(t) (_MapInterpolation; the stretch path may also be
   exp(t log S), core.engine.stretch);
2. the right-hand side K^T W M(t): one compiled pass from t (core.engine.fused_rhs), or the numpy
   path (maps, then a sparse product), or _Energy.rhs_from_factors for given factors;
3. back-substitution and the translation gauge (ARAPInterpolator._back_substitute).
"""
import math
import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from . import jit
from .affine import (
    affine_maps,
    batched_det,
    batched_inv,
    edge_matrices,
    polar_decomposition,
    proper_svd,
    rotation_2d,
)
from .linear_solve import SPDFactor
from .quality import count_flipped, rigidity_error
from .rotations import consistent_branches, rotation_angle_2d, rotation_from_vector, rotation_vector
from .stretch import STRETCH_MODES, eigen_powers, eigen_stretch, stretch_at, uses_log
from .topology import simplex_adjacency
from .validation import first_indices, validate_simplicial_pair

__all__ = ["ARAPInterpolator"]

_ROTATIONS = ("polar", "svd", "linear")
_WEIGHTINGS = ("area", "uniform")
_KERNELS = ("auto", "compiled", "numpy")


class _MapInterpolation:
    """A_f(t) = R_f(t) S_f(t) for all simplices of one direction (source -> target), eq. 5.

    Step 1 of a frame ("per-simplex maps"): the per-simplex factors at t, from which the
    right-hand side is built (step 2, _Energy / core.engine.fused_rhs) and back-substituted
    (step 3, ARAPInterpolator._back_substitute). Callers that interpolate several keys can
    produce their own rotations_at / stretches_at and feed them to _Energy.rhs_from_factors.

    polar (eq. 5): R(t) = R_{t gamma} (2D) or exp(t r) (3D, Rodrigues), S(t) by the stretch
    mode (core.engine.stretch). svd (eq. 4): A(t) = R_{t alpha} D(t) R_{t beta}.
    Packed, contiguous arrays for the compiled pass: `sym` (the distinct entries of S),
    `angle` (2D) or `theta` and unit `axis` (3D), and the lazily computed `eigen()` of S.
    """

    def __init__(self, a, adjacency, rotation, stretch):
        self.dim = a.shape[-1]
        self.rotation, self.stretch_mode = rotation, stretch
        d = self.dim
        self._eig = None
        if rotation == "polar":
            r, s = polar_decomposition(a)
            self.stretch = s
            if d == 2:
                self.angle = np.ascontiguousarray(consistent_branches(rotation_angle_2d(r), adjacency))
                self.sym = np.ascontiguousarray(np.stack([s[:, 0, 0], s[:, 0, 1], s[:, 1, 1]], axis=1))
                return
            self.rotvec = consistent_branches(rotation_vector(r), adjacency)
            self.theta = np.ascontiguousarray(np.linalg.norm(self.rotvec, axis=1))
            axis = np.zeros_like(self.rotvec)
            nz = self.theta > 0
            axis[nz] = self.rotvec[nz] / self.theta[nz, None]
            self.axis = np.ascontiguousarray(axis)
            iu = np.triu_indices(3)
            self.sym = np.ascontiguousarray(s[:, iu[0], iu[1]])  # s00 s01 s02 s11 s12 s22
        else:  # svd
            u, sig, vt = proper_svd(a)
            self.sigma = sig
            if d == 2:
                self.alpha = rotation_angle_2d(u)
                self.beta = rotation_angle_2d(vt)
            else:
                self.alpha = rotation_vector(u)
                self.beta = rotation_vector(vt)

    def eigen(self):
        """eigen_stretch(S), contiguous, computed on the first use of the log path."""
        if self._eig is None:
            eig = eigen_stretch(self.stretch)
            self._eig = (np.ascontiguousarray(eig),) if self.dim == 2 else tuple(map(np.ascontiguousarray, eig))
        return self._eig

    def rotations_at(self, t):
        """R_f(t) (polar) as angles t gamma_f (2D, (m,)) or rotation vectors t r_f (3D, (m, 3))."""
        return t * (self.angle if self.dim == 2 else self.rotvec)

    def stretches_at(self, t):
        """S_f(t) (polar), (m, d, d), by the stretch mode."""
        log = uses_log(self.stretch_mode, t)
        eig = None
        if log:
            eig = self.eigen()[0] if self.dim == 2 else self.eigen()
        return stretch_at(self.stretch, t, "log" if log else "linear", eig)

    def maps(self, t):
        """A_f(t), shape (m, d, d)."""
        return np.swapaxes(self.maps_transposed(t), -1, -2)

    def maps_transposed(self, t):
        """A_f(t)^T, shape (m, d, d) -- the rows of M(t) (numpy path)."""
        d = self.dim
        if self.rotation == "polar" and d == 2:  # closed form: R_{t gamma} and the 3 entries of S(t)
            st = self.stretches_at(t)
            t00, t01, t11 = st[:, 0, 0], st[:, 0, 1], st[:, 1, 1]
            ang = t * self.angle
            c, sn = np.cos(ang), np.sin(ang)
            out = np.empty((len(ang), 2, 2))  # A = R_{t gamma} S(t), stored transposed
            out[:, 0, 0] = c * t00 - sn * t01
            out[:, 0, 1] = sn * t00 + c * t01
            out[:, 1, 0] = c * t01 - sn * t11
            out[:, 1, 1] = sn * t01 + c * t11
            return out
        if self.rotation == "polar":  # R(t)^T = c I - s [n]x + (1 - c) n n^T (Rodrigues)
            ang = t * self.theta
            c, sn = np.cos(ang), np.sin(ang)
            n = self.axis
            rt = (1.0 - c)[:, None, None] * n[:, :, None] * n[:, None, :]
            rt[:, [0, 1, 2], [0, 1, 2]] += c[:, None]
            k = sn[:, None] * n
            rt[:, 0, 1] += k[:, 2]
            rt[:, 1, 0] -= k[:, 2]
            rt[:, 0, 2] -= k[:, 1]
            rt[:, 2, 0] += k[:, 1]
            rt[:, 1, 2] += k[:, 0]
            rt[:, 2, 1] -= k[:, 0]
            return self.stretches_at(t) @ rt  # (R S)^T = S R^T
        mid = np.zeros((len(self.sigma), d, d))
        idx = np.arange(d)
        mid[:, idx, idx] = eigen_powers(self.sigma, t, uses_log(self.stretch_mode, t))
        if d == 2:
            ra, rb = rotation_2d(t * self.alpha), rotation_2d(t * self.beta)
        else:
            ra, rb = rotation_from_vector(t * self.alpha), rotation_from_vector(t * self.beta)
        return np.swapaxes(ra @ mid @ rb, -1, -2)


def maps_from_factors(rotations, stretches):
    """A_f = R_f S_f from angles (m,) (2D) or rotation vectors (m, 3) (3D) and stretches (m, d, d)."""
    r = rotation_2d(rotations) if np.ndim(rotations) == 1 else rotation_from_vector(rotations)
    return r @ stretches


class _Energy:
    """The quadratic form of eq. 8 for one reference shape: K^T W and H = K^T W K (eq. 9).

    Step 2 of a frame: the right-hand side K^T W M (eq. 10) from per-simplex maps, by the
    numpy path (rhs: a sparse product) or the compiled pass (rhs_from_factors, and
    ARAPInterpolator's fused pass from t).
    """

    def __init__(self, inv_edges, volumes, simplices, weighting):
        """inv_edges: E_f^{-1} of the reference simplices (m, d, d); volumes: their sizes (m,)."""
        m, d, _ = inv_edges.shape
        n = int(simplices.max()) + 1
        c = np.vstack([-np.ones((1, d)), np.eye(d)])  # (d+1, d): E = V_f^T C
        grad = c[None] @ inv_edges  # G_f, (m, d+1, d)
        self.volumes = volumes
        self.weights = self.volumes if weighting == "area" else np.ones(m)
        self.simplices = np.ascontiguousarray(simplices)
        self.n = n
        vals = grad * self.weights[:, None, None]
        self.wg = np.ascontiguousarray(vals)  # w_f G_f, (m, d+1, d), for the compiled pass
        self._ktw = None
        # H = K^T W K assembled from the element matrices w_f G_f G_f^T, (m, d+1, d+1)
        local = np.einsum("mij,mkj->mik", vals, grad)
        hr = np.repeat(simplices, d + 1, axis=1).ravel()
        hc = np.tile(simplices, (1, d + 1)).ravel()
        self.h = sp.csc_matrix((local.ravel(), (hr, hc)), shape=(n, n))
        # lumped vertex masses for the centroid gauge
        self.masses = np.bincount(simplices.ravel(), np.repeat(self.volumes, d + 1), minlength=n) / (d + 1)

    @property
    def ktw(self):
        """K^T W as an (n, m d) CSR matrix (numpy path; built on first use): rhs = K^T W M(t)."""
        if self._ktw is None:
            m, k, d = self.wg.shape
            rows = np.repeat(np.arange(m * d).reshape(m, 1, d), k, axis=1)  # row f*d + j
            cols = np.repeat(self.simplices[:, :, None], d, axis=2)
            self._ktw = sp.csr_matrix((self.wg.ravel(), (cols.ravel(), rows.ravel())), shape=(self.n, m * d))
        return self._ktw

    def rhs(self, mt):
        """K^T W M(t) for M(t) given as (m, d, d) stacked A_f(t)^T (numpy path)."""
        m, d, _ = mt.shape
        return self.ktw @ mt.reshape(m * d, d)

    def rhs_from_factors(self, rotations, stretches, compiled=True):
        """K^T W M for A_f = R_f S_f given per simplex: angles (m,) / rotation vectors (m, 3), S (m, d, d).

        The seam for callers with their own rotation and stretch paths; (n, d). compiled=False
        (or no numba) runs the numpy path.
        """
        if not (compiled and jit.available()):
            return self.rhs(np.swapaxes(maps_from_factors(rotations, stretches), -1, -2))
        d = self.wg.shape[-1]
        out = np.empty((self.n, d))
        k = jit.kernels()
        fn = k.rhs_factors_2d if d == 2 else k.rhs_factors_3d
        fn(np.ascontiguousarray(rotations, dtype=np.float64), np.ascontiguousarray(stretches, dtype=np.float64),
           self.simplices, self.wg, out, 0)
        return out


def _fused_rhs(maps, energy, t, out, col):
    """out[:, col:col+d] = K^T W M(t) in one compiled pass from t (polar rotations)."""
    log = uses_log(maps.stretch_mode, t)
    k = jit.kernels()
    if maps.dim == 2:
        eig = maps.eigen()[0] if log else _NO_EIG_2D
        k.rhs_polar_2d(t, log, energy.simplices, energy.wg, maps.angle, maps.sym, eig, out, col)
    else:
        lam, vec = maps.eigen() if log else _NO_EIG_3D
        k.rhs_polar_3d(t, log, energy.simplices, energy.wg, maps.theta, maps.axis, maps.sym, lam, vec, out, col)


_NO_EIG_2D = np.empty((0, 4))
_NO_EIG_3D = (np.empty((0, 3)), np.empty((0, 3, 3)))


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
    stretch : "auto" (default), "linear" or "log"
        Path of the stretch factor (core.engine.stretch): "linear" (1 - t) I + t S (eq. 5),
        "log" exp(t log S) (positive definite for every t), "auto" linear for t in [0, 1] and
        log outside, so that extrapolated frames do not fold.
    kernel : "auto" (default), "compiled" or "numpy"
        Per-frame right-hand side by one compiled pass (numba, core.engine.fused_rhs) or by
        the numpy path (maps, then a sparse product). "auto": compiled when numba is installed
        and either a disk cache is configured (core.engine.jit.configure) or there are at least
        jit.COMPILE_THRESHOLD simplices (compiling costs 1-3 s once per process). Compilation
        happens here, in the constructor, never in the first frame.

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
        stretch="auto",
        kernel="auto",
    ):
        if stretch not in STRETCH_MODES:
            raise ValueError(f"stretch must be one of {STRETCH_MODES}, got {stretch!r}")
        if kernel not in _KERNELS:
            raise ValueError(f"kernel must be one of {_KERNELS}, got {kernel!r}")
        if kernel == "compiled" and not jit.available():
            raise ValueError("kernel='compiled' needs numba, which is not installed here; use kernel='auto'")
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
        self.stretch = stretch
        # the fused pass covers the default polar rotations; svd and linear use numpy
        compiled = kernel == "compiled" or (kernel == "auto" and jit.worth_compiling(len(s)))
        self.kernel = "compiled" if compiled and rotation == "polar" else "numpy"
        self._block_frames = None  # frames per solve() call, measured by frames()

        diag = float(np.linalg.norm(np.ptp(np.vstack([p, q]), axis=0)))
        scale = max(diag, np.finfo(float).tiny)
        e_p, e_q = edge_matrices(p, s), edge_matrices(q, s)  # shared by volumes, maps and energies
        vol_p, vol_q = batched_det(e_p) / math.factorial(d), batched_det(e_q) / math.factorial(d)
        tiny = 1e-12 * scale**d
        degenerate = np.flatnonzero(np.abs(vol_p) <= tiny)
        if len(degenerate):
            kind = "area" if d == 2 else "volume"
            raise ValueError(
                f"source simplices {first_indices(degenerate)} have zero {kind} "
                f"(first: vertices {s[degenerate[0]].tolist()}); remove or repair them"
            )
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
        inv_p = batched_inv(e_p)
        self._fwd_energy = _Energy(inv_p, np.abs(vol_p), s, weighting)
        self._fwd = _MapInterpolation(e_q @ inv_p, adjacency, rotation, stretch)  # eq. 1: A = E_Q E_P^-1
        self._setup_gauge(self._fwd_energy.h)
        if self.symmetric:
            if np.any(np.abs(vol_q) <= tiny):
                raise ValueError(
                    f"target simplices {first_indices(np.flatnonzero(np.abs(vol_q) <= tiny))} have "
                    "zero size: the symmetric variant needs non-degenerate target simplices"
                )
            inv_q = batched_inv(e_q)
            self._bwd_energy = _Energy(inv_q, np.abs(vol_q), s, weighting)
            self._bwd = _MapInterpolation(e_p @ inv_q, adjacency, rotation, stretch)
        else:
            self._factor = SPDFactor(self._fwd_energy.h[self._free_idx][:, self._free_idx], backend=solver)
            self._fwd_energy.h = None  # factored: only the symmetric variant re-blends H per frame
        if self.kernel == "compiled":
            self._warm_up()

    def _warm_up(self):
        """Compile the fused pass now (on one simplex), not in the first frame."""
        e, f = self._fwd_energy, self._fwd
        one = _Energy.__new__(_Energy)
        one.simplices, one.wg = e.simplices[:1], e.wg[:1]
        head = _MapInterpolation.__new__(_MapInterpolation)
        head.dim, head.stretch_mode = f.dim, "linear"
        head.sym = f.sym[:1]
        if f.dim == 2:
            head.angle = f.angle[:1]
        else:
            head.theta, head.axis = f.theta[:1], f.axis[:1]
        _fused_rhs(head, one, 0.0, np.zeros((len(self.source), f.dim)), 0)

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
        x = np.empty((len(self.source), x_free.shape[1]))
        x[self._pinned] = 0.0
        x[self._free_idx] = x_free
        return x

    def _centroids(self, x, masses):
        """Mass-weighted centroid of every connected component, (ncomp, d)."""
        if self._ncomp == 1:
            # einsum, not BLAS: a threaded gemv costs milliseconds of thread wake-up per frame
            return np.einsum("i,ij->j", masses, x)[None] / masses.sum()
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
    def _rhs_into(self, maps, energy, t, out, col=0):
        """Step 2: out[:, col:col+d] = K^T W M(t), (n, ...) C-contiguous, by the compiled or numpy path."""
        if self.kernel == "compiled":
            _fused_rhs(maps, energy, t, out, col)
        else:
            out[:, col : col + self.dim] = energy.rhs(maps.maps_transposed(t))

    def _rhs_forward(self, t):
        out = np.empty((len(self.source), self.dim))
        self._rhs_into(self._fwd, self._fwd_energy, t, out)
        return out

    def _back_substitute(self, b_free, ts):
        """Step 3: positions (k, n, d) from free right-hand sides (n_free, k d), one solver call."""
        sol = self._factor.solve(b_free)
        d = self.dim
        out = np.empty((len(ts), len(self.source), d))
        for i, t in enumerate(ts):
            x = self._expand(sol[:, i * d : (i + 1) * d])
            out[i] = self._apply_gauge(x, t, self._fwd_energy.masses, self._ends)
        return out

    def _solve_symmetric(self, t):
        lam = float(np.clip(t, 0.0, 1.0))
        h = (1.0 - lam) * self._fwd_energy.h + lam * self._bwd_energy.h
        b_bwd = np.empty_like(self.source)
        self._rhs_into(self._bwd, self._bwd_energy, 1.0 - t, b_bwd)
        b = (1.0 - lam) * self._rhs_forward(t) + lam * b_bwd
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
        return self._back_substitute(self._rhs_forward(t)[self._free_idx], [t])[0]

    morph = __call__  # morph.morph(t) == morph(t), the name ARAPSequence shares

    def _solve_block(self, ts):
        """Positions (k, n, d) for times ts: k right-hand sides side by side, one solver call."""
        d = self.dim
        b = np.empty((len(self.source), len(ts) * d))
        for i, t in enumerate(ts):
            self._rhs_into(self._fwd, self._fwd_energy, float(t), b, i * d)
        return self._back_substitute(np.ascontiguousarray(b[self._free_idx]), ts)

    def frames(self, ts):
        """V(t) for every t in ts, (k, n, d).

        Non-symmetric morphs may back-substitute several frames per solver call. Whether that
        pays depends on the factorisation and the machine, so the first long enough call
        measures it on its own frames: two frames alone, then blocks of 2, 4, ... frames (up to
        the factor's preferred width) for as long as each is clearly (>= 20%) cheaper per frame
        than the best so far. Later calls use the width found (1: a loop of morph(t)). A block
        that loses costs at most as much as the frames it holds.
        """
        ts = np.asarray(ts, dtype=np.float64).ravel()
        n, d = self.source.shape
        if not np.all(np.isfinite(ts)):
            raise ValueError("every t must be a finite number")
        if self.rotation == "linear" or self.symmetric or len(ts) == 0:
            return np.array([self(t) for t in ts]).reshape(len(ts), n, d)
        out = np.empty((len(ts), n, d))
        widest = max(1, self._factor.preferred_columns // d)
        if widest == 1:
            self._block_frames = 1
        trial = [1, 1, 2] if self._block_frames is None else []  # the measurement, extended while blocks win
        start, best, best_width = 0, np.inf, 1
        while start < len(ts):
            width = trial.pop(0) if trial else (self._block_frames or best_width)
            chunk = ts[start : start + width]
            t0 = time.perf_counter()
            out[start : start + len(chunk)] = self._solve_block(chunk)
            per_frame = (time.perf_counter() - t0) / len(chunk)
            if self._block_frames is None and len(chunk) == width:
                if width == 1:
                    best = min(best, per_frame)
                elif per_frame < 0.8 * best:  # a block must win clearly: noise must not pick it
                    best, best_width = per_frame, width
                    if 2 * width <= widest:
                        trial = [2 * width]
                if not trial:
                    self._block_frames = best_width
            start += len(chunk)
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
