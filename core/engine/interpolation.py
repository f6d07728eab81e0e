"""As-rigid-as-possible interpolation of compatible simplicial complexes (paper §2).

For every simplex f the linear map A_f source -> target (eq. 1) is factored as
A_f = R_f S_f (eq. 3) and interpolated as A_f(t) = R_f(t) ((1 - t) I + t S_f)
(eq. 5). The vertex positions V(t) minimise

    E(t) = sum_f w_f || A_f(t) - B_f(t) ||_F^2                    (eq. 8)

where B_f(t) is the linear part of the map source simplex -> simplex of V(t)
(eq. 7). E is quadratic in V; its matrix H (eq. 9) does not depend on t, so it
is factored once and every t costs one right-hand side G(t) and a
back-substitution for all coordinates together (eqs. 10, 11).

Written as least squares, E(t) = || W^{1/2} (K V - M(t)) ||^2 with H = K^T W K and
G(t) = -K^T W M(t): the energy, its factor and the translation gauge of the source shape are
core.engine.reference_system (shared with the pose sequence, core.engine.sequence).

A frame is three steps, kept apart so that other callers (e.g. several key shapes) can feed
their own rotations and stretches into steps 2 and 3:
1. per-simplex factors R_f(t), S_f(t) (_MapInterpolation; the stretch path may also be
   exp(t log S), core.engine.stretch);
2. the right-hand side K^T W M(t): one compiled pass from t (core.engine.fused_rhs), or the numpy
   path (maps, then a sparse product), or ReferenceEnergy.rhs_from_factors for given factors;
3. back-substitution and the translation gauge (ReferenceSystem.positions).
"""
import math
import threading

import numpy as np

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
from .blended_factor import BlendedFactor, blended_backend
from .frame_blocks import FrameSchedule, frames_in_blocks
from .quality import count_flipped, rigidity_error
from .reference_system import WEIGHTINGS, Placement, ReferenceEnergy, ReferenceSystem
from .rotations import consistent_branches, rotation_angle_2d, rotation_from_vector, rotation_vector
from .stretch import eigen_powers, eigen_stretch, stretch_at, uses_log
from .topology import simplex_adjacency
from .validation import first_indices, validate_paths, validate_simplicial_pair, validated_anchor

__all__ = ["ARAPInterpolator"]

_ROTATIONS = ("polar", "svd", "linear")


class _MapInterpolation:
    """A_f(t) = R_f(t) S_f(t) for all simplices of one direction (source -> target), eq. 5.

    Step 1 of a frame ("per-simplex maps"): the per-simplex factors at t, from which the
    right-hand side is built (step 2, ReferenceEnergy / core.engine.fused_rhs) and back-substituted
    (step 3, ReferenceSystem.positions). Callers with their own rotation and stretch paths
    feed them to ReferenceEnergy.rhs_from_factors.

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


def _fused_rhs(maps, simplices, wg, t, out, col):
    """out[:, col:col+d] = K^T W M(t) in one compiled pass from t (polar rotations); wg = w_f G_f."""
    log = uses_log(maps.stretch_mode, t)
    k = jit.kernels()
    if maps.dim == 2:
        eig = maps.eigen()[0] if log else _NO_EIG_2D
        k.rhs_polar_2d(t, log, simplices, wg, maps.angle, maps.sym, eig, out, col)
    else:
        lam, vec = maps.eigen() if log else _NO_EIG_3D
        k.rhs_polar_3d(t, log, simplices, wg, maps.theta, maps.axis, maps.sym, lam, vec, out, col)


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
    solver : "auto" (default), "supernodal", "cholesky" or "superlu" (core.engine.linear_solve)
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
        validate_paths(stretch, kernel)
        if rotation not in _ROTATIONS:
            raise ValueError(f"rotation must be one of {_ROTATIONS}, got {rotation!r}")
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
        p, q, s = validate_simplicial_pair(source, target, simplices)
        n, d = p.shape
        anchor = validated_anchor(anchor, n)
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
        self._schedule = None  # compiled: how frames() computes its frames, measured there (FrameSchedule)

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
        self._fwd_energy = ReferenceEnergy(inv_p, np.abs(vol_p), s, weighting)
        self._fwd = _MapInterpolation(e_q @ inv_p, adjacency, rotation, stretch)  # eq. 1: A = E_Q E_P^-1
        self._system = ReferenceSystem(self._fwd_energy, anchor=None if anchor == "centroid" else anchor,
                                       solver=solver, factor=not self.symmetric, coords=p)
        self._ends = (self._system.centroids(p), self._system.centroids(q))
        if not self.symmetric:
            self._fwd_energy.h = None  # factored: only the symmetric variant re-blends H per frame
        if self.symmetric:
            if np.any(np.abs(vol_q) <= tiny):
                raise ValueError(
                    f"target simplices {first_indices(np.flatnonzero(np.abs(vol_q) <= tiny))} have "
                    "zero size: the symmetric variant needs non-degenerate target simplices"
                )
            inv_q = batched_inv(e_q)
            self._bwd_energy = ReferenceEnergy(inv_q, np.abs(vol_q), s, weighting)
            self._bwd = _MapInterpolation(e_p @ inv_q, adjacency, rotation, stretch)
            free = self._system.free
            self._blended = BlendedFactor(self._fwd_energy.h, self._bwd_energy.h, self._system.free_block,
                                          p[free], blended_backend(len(p[free]), d, solver))
        if self.kernel == "compiled":
            self._warm_up()

    def _warm_up(self):
        """Compile the fused pass now (on one simplex), not in the first frame."""
        e, f = self._fwd_energy, self._fwd
        head = _MapInterpolation.__new__(_MapInterpolation)
        head.dim, head.stretch_mode = f.dim, "linear"
        head.sym = f.sym[:1]
        if f.dim == 2:
            head.angle = f.angle[:1]
        else:
            head.theta, head.axis = f.theta[:1], f.axis[:1]
        _fused_rhs(head, e.simplices[:1], e.weighted_gradients[:1], 0.0, np.zeros((len(self.source), f.dim)), 0)

    # ------------------------------------------------------------------ gauge
    def _placement(self, t, masses=None):
        """Where the solution at t goes: each component's centroid (by masses, default the source's
        lumped masses) and the anchor vertex move linearly from source to target."""
        system = self._system
        c_p, c_q = self._ends if masses is None else (system.centroids(self.source, masses),
                                                       system.centroids(self.target, masses))
        anchor = None
        if isinstance(self.anchor, int):
            anchor = (1.0 - t) * self.source[self.anchor] + t * self.target[self.anchor]
        return Placement((1.0 - t) * c_p + t * c_q, anchor)

    # ---------------------------------------------------------------- solving
    def _rhs_into(self, maps, energy, t, out, col=0):
        """Step 2: out[:, col:col+d] = K^T W M(t), (n, ...) C-contiguous, by the compiled or numpy path."""
        if self.kernel == "compiled":
            _fused_rhs(maps, energy.simplices, energy.weighted_gradients, t, out, col)
        else:
            out[:, col : col + self.dim] = energy.rhs(maps.maps_transposed(t))

    def _rhs_forward(self, t):
        out = np.empty((len(self.source), self.dim))
        self._rhs_into(self._fwd, self._fwd_energy, t, out)
        return out

    def _back_substitute(self, b_free, ts, out=None):
        """Step 3: positions (k, n, d) from free right-hand sides (n_free, k d), one solver call
        (into `out` if given)."""
        return self._system.positions(b_free, [self._placement(t) for t in ts], out)

    def _solve_symmetric(self, t):
        lam = float(np.clip(t, 0.0, 1.0))
        b_bwd = np.empty_like(self.source)
        self._rhs_into(self._bwd, self._bwd_energy, 1.0 - t, b_bwd)
        b = (1.0 - lam) * self._rhs_forward(t) + lam * b_bwd
        system = self._system
        x = system.expand(self._blended(lam).solve(b[system.free]))
        masses = (1.0 - lam) * self._fwd_energy.masses + lam * self._bwd_energy.masses
        return system.place(x, self._placement(t, masses), masses)

    def __call__(self, t):
        """Vertex positions V(t), (n, d) float64, for any real t (eq. 11)."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite number, got {t}")
        if self.rotation == "linear":
            return (1.0 - t) * self.source + t * self.target
        if self.symmetric:
            return self._solve_symmetric(t)
        return self._back_substitute(self._rhs_forward(t)[self._system.free], [t])[0]

    morph = __call__  # morph.morph(t) == morph(t), the name ARAPSequence shares

    def _solve_block(self, ts):
        """Positions (k, n, d) for times ts: k right-hand sides side by side, one solver call."""
        d = self.dim
        b = np.empty((len(self.source), len(ts) * d))
        for i, t in enumerate(ts):
            self._rhs_into(self._fwd, self._fwd_energy, float(t), b, i * d)
        return self._back_substitute(np.ascontiguousarray(b[self._system.free]), ts)

    def frames(self, ts, rows=None):
        """V(t) for every t in ts, (k, n, d); rows: only the first `rows` vertices of each frame,
        (k, rows, d) (e.g. the surface of a Surface-mode tet mesh, without its apexes).

        With the compiled pass, the first frames measure how to compute the rest
        (core.engine.frame_blocks.FrameSchedule): a loop, the next right-hand side built on a
        second core during each solve, pairs of frames per solve, or two frames or pairs at
        once. Otherwise
        non-symmetric morphs may back-substitute several frames per solver call: the first long
        enough call measures whether that pays (core.engine.frame_blocks), later calls use the
        width found (1: a loop of morph(t)).
        """
        ts = np.asarray(ts, dtype=np.float64).ravel()
        n, d = self.source.shape
        rows = n if rows is None else int(rows)
        if not 0 < rows <= n:
            raise ValueError(f"rows must be between 1 and the {n} vertices, got {rows}")
        if not np.all(np.isfinite(ts)):
            raise ValueError("every t must be a finite number")
        if self.rotation == "linear" or self.symmetric or len(ts) == 0:
            return np.array([self(t)[:rows] for t in ts]).reshape(len(ts), rows, d)
        out = np.empty((len(ts), rows, d))
        if self.kernel == "compiled":
            free = self._system.free
            scratch = threading.local()  # one chunk's scratch per thread when rows are cut

            def finish(b, chunk, place):
                if rows == n:
                    self._back_substitute(b, chunk, place)
                    return
                whole = scratch.__dict__.get("whole")
                if whole is None or len(whole) != len(chunk):
                    whole = scratch.whole = np.empty((len(chunk), n, d))
                self._back_substitute(b, chunk, whole)
                place[:] = whole[:, :rows]

            if self._schedule is None:
                self._schedule = FrameSchedule(self._system.factor.releases_gil)
            self._schedule.run(ts, lambda t: self._rhs_forward(t)[free], finish, out)
            self._block_frames = self._schedule.width
            return out
        widest = max(1, self._system.block_columns // d)
        solve_block = self._solve_block if rows == n else lambda chunk: self._solve_block(chunk)[:, :rows]
        self._block_frames = frames_in_blocks(ts, solve_block, out, widest, self._block_frames)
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

    def fit_maps(self, maps, t):
        """Positions (n, d) minimising eq. 8 for given per-simplex maps A_f (m, d, d) in place of
        A_f(t), placed as the frame at t (steps 2 and 3 with the caller's maps; one-directional
        morphs only: the symmetric variant factors a blended matrix per t)."""
        if self.symmetric or self.rotation == "linear":
            raise ValueError("fit_maps needs a one-directional morph with rotation 'polar' or 'svd'")
        b = self._fwd_energy.rhs(np.ascontiguousarray(np.swapaxes(maps, -1, -2)))
        return self._back_substitute(b[self._system.free], [float(t)])[0]

    def flipped(self, t_or_points):
        """Number of simplices flipped relative to the source at t (or for given points)."""
        v = self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points
        return count_flipped(v, self.simplices, self._source_sign)

    def rigidity(self, t_or_points):
        """Rigidity error (quality.rigidity_error) of V(t) (or of given points) w.r.t. the source."""
        v = self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points
        return rigidity_error(self.source, v, self.simplices)
