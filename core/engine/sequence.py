"""As-rigid-as-possible interpolation through a sequence of key shapes (beyond the paper's pair).

Key shapes K_0, ..., K_m (same simplicial complex) at key times t_0 < ... < t_m. Every
per-simplex map is taken from the first shape, A_{f,i} = E_{K_i} E_{K_0}^{-1} (eq. 1), and
factored A_{f,i} = R_{f,i} S_{f,i} (eq. 3). The rotations are parameterised as for a pair
(2D: angle gamma, 3D: rotation vector r = log R) with their 2 pi branches chosen

* across keys: each key's branch nearest to the previous key's, simplex by simplex (the first
  key after K_0: the principal value, as for a pair);
* across simplices, as for a pair (rotations.consistent_branches): neighbours within half a turn,
  breadth-first from the simplex with the smallest rotation. Where the previous step already
  gives that (every part turns by less than half a turn between two keys) nothing changes.

Then gamma (or r) and S move along a spline through their key values (key_splines.KeySpline:
natural cubic by default, C2, so no velocity jump at a key), K_0 contributing gamma = 0, S = I:

    A_f(t) = R(gamma_f(t)) S_f(t)      (eq. 5 with t gamma, (1 - t) I + t S replaced by splines)

and V(t) minimises eq. 8 for these A_f(t). The least-squares matrix (eq. 9) depends only on
K_0, so the whole sequence is factored once and each frame costs one right-hand side and one
back-substitution, as for a pair. At a key time the spline returns the key's own parameters,
the maps are exact and V(t_i) = K_i. For two keys (any interpolation: a cubic spline through two
points is a line) the path equals the pair morph ARAPInterpolator(K_0, K_1) on [t_0, t_1].

Translation gauge as for a pair: the mass-weighted centroid of each connected component
(or the anchor vertex) follows the same spline through its key positions. Outside
[t_0, t_m] every parameter continues linearly along its slope at the end key -- except the
stretch, which by default (stretch="auto", as for a pair, core.engine.stretch) continues in
log space there: the spline of L_i = log S_i continued linearly and S(t) = exp(L(t)), positive
definite for every t, so extrapolated frames do not fold. For two keys that is the pair's
exp(t log S) outside [0, 1], and the sequence equals the pair morph for every t.
Consecutive keys should turn every part by less than half a turn relative to each other;
where one step turns more, neighbour consistency decides the branch as for a pair. In 3D the rotation vectors are
splined component by component (as t r is for a pair), which is ill-conditioned where a
sheared simplex has turned by nearly a whole turn (|r| near 2 pi, where a small change of the
rotation moves its logarithm's axis far): where a part twists through about 360 degrees from
K_0, simplices may fold between the keys around that turn. Splitting the run there (a new
sequence starting at the key before the full turn) keeps the rotations small.
"""
import numpy as np

from . import jit
from .affine import batched_det, batched_inv, edge_matrices, polar_decomposition
from .frame_blocks import FrameSchedule, frames_in_blocks
from .key_splines import KeySpline
from .quality import count_flipped, rigidity_error, signed_volumes
from .reference_system import Placement, ReferenceEnergy, ReferenceSystem
from .rotations import consistent_branches, nearest_branch, rotation_angle_2d, rotation_vector
from .stretch import exp_stretch, log_stretch
from .topology import simplex_adjacency
from .validation import first_indices, validate_paths, validate_simplicial_pair, validated_anchor

__all__ = ["ARAPSequence"]



def key_maps(keys, simplices):
    """Linear parts A_{f,i} of the maps K_0 -> K_i (eq. 1) for the keys i >= 1, (k - 1, m, d, d).

    E_{K_0}^{-1} is computed once for all keys.
    """
    inv0 = batched_inv(edge_matrices(keys[0], simplices))
    return np.stack([edge_matrices(x, simplices) @ inv0 for x in keys[1:]])


def key_parameters(maps, adjacency):
    """Per-key rotation and stretch parameters of every simplex, component-major: (k, p, m).

    maps: (k - 1, m, d, d) from key_maps. Components: 2D (gamma, s00, s01, s11); 3D (r_x, r_y,
    r_z, s00, s01, s02, s11, s12, s22) -- the rotation parameter and the upper triangle of the
    symmetric S. Key 0 is the identity (gamma = 0, S = I).
    """
    k, m, d = len(maps) + 1, maps.shape[1], maps.shape[-1]
    upper = np.triu_indices(d)
    diagonal = np.flatnonzero(upper[0] == upper[1])
    rdim = 1 if d == 2 else 3
    out = np.zeros((k, rdim + len(upper[0]), m))
    out[0, rdim + diagonal] = 1.0
    previous = None
    for i in range(1, k):  # a handful of keys; all work inside is vectorised over simplices
        r, s = polar_decomposition(maps[i - 1])
        rot = rotation_angle_2d(r) if d == 2 else rotation_vector(r)
        if previous is not None:  # each simplex nearest to its rotation at the previous key, ...
            rot = nearest_branch(rot, previous)
        # ... then neighbours within half a turn (a no-op where the key step is below half a turn
        # everywhere; where it is not, the side of the simplex with the smallest rotation wins)
        rot = consistent_branches(rot, adjacency)
        previous = rot
        out[i, :rdim] = rot.reshape(m, rdim).T
        out[i, rdim:] = s[:, upper[0], upper[1]].T
    return out


#: simplices per block of maps_transposed: the ~80 elementwise passes of a block stay in cache
MAPS_BLOCK = 8192


def maps_transposed(params):
    """A_f^T = (R S)^T = S R^T from component-major parameters (p, m) (see key_parameters), (m, d, d).

    2D: R = R_gamma. 3D: Rodrigues' formula R^T = cos(theta) I - sinc(theta) [r]x
    + (1 - cos(theta)) / theta^2 r r^T, theta = |r| (eq. 5's exp(t log R) for a general r),
    written out entry by entry over contiguous rows, in blocks of MAPS_BLOCK simplices (cache
    blocking: about twice as fast as whole-array passes on large meshes).
    """
    m = params.shape[1]
    if len(params) == 4:
        c, sn = np.cos(params[0]), np.sin(params[0])
        s00, s01, s11 = params[1], params[2], params[3]
        out = np.empty((m, 2, 2))
        out[:, 0, 0] = c * s00 - sn * s01
        out[:, 0, 1] = sn * s00 + c * s01
        out[:, 1, 0] = c * s01 - sn * s11
        out[:, 1, 1] = sn * s01 + c * s11
        return out
    out = np.empty((m, 3, 3))
    for start in range(0, m, MAPS_BLOCK):
        stop = min(m, start + MAPS_BLOCK)
        _maps_transposed_3d(params[:, start:stop], out[start:stop])
    return out


def _maps_transposed_3d(params, out):
    """One block of maps_transposed in 3D, written into out (b, 3, 3).

    Half-angle form, accurate down to theta = 0: with h = sin(theta / 2) / theta,
    cos(theta) = 1 - 2 sin^2(theta / 2), sinc(theta) = 2 h cos(theta / 2), (1 - cos(theta)) / theta^2 = 2 h^2
    (at theta = 0, r = 0 and the last two terms vanish whatever their factors). The entries are
    computed component-major, in place, and transposed into out once at the end.
    """
    b = params.shape[1]
    r = params[:3]
    theta = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    half = 0.5 * theta
    sh, ch = np.sin(half), np.cos(half)
    h = sh / np.maximum(theta, 1e-150)
    cos = 1.0 - 2.0 * sh * sh
    vr, sr = (2.0 * h * h) * r, (2.0 * h * ch) * r
    rt = np.empty((3, 3, b))  # R^T = cos I - sinc [r]x + vers r r^T, entry (a, c) as a row
    for a in range(3):
        np.multiply(vr[a], r[a], out=rt[a, a])
        rt[a, a] += cos
    for a, c, e in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # -sinc [r]x: (a, c) gets +sinc r_e
        np.multiply(vr[a], r[c], out=rt[a, c])
        np.subtract(rt[a, c], sr[e], out=rt[c, a])
        rt[a, c] += sr[e]
    s00, s01, s02, s11, s12, s22 = params[3:]
    rows = ((s00, s01, s02), (s01, s11, s12), (s02, s12, s22))
    at = np.empty((3, 3, b))  # A^T = S R^T
    tmp = np.empty(b)
    for a, (sa0, sa1, sa2) in enumerate(rows):
        for c in range(3):
            entry = at[a, c]
            np.multiply(sa0, rt[0, c], out=entry)
            np.multiply(sa1, rt[1, c], out=tmp)
            entry += tmp
            np.multiply(sa2, rt[2, c], out=tmp)
            entry += tmp
    out[...] = np.transpose(at, (2, 0, 1))


def _checked_key_maps(keys, simplices, allow_flipped):
    """key_maps, the sign of every simplex of K_0 and the simplices of each key flipped relative to K_0.

    Raises ValueError for degenerate simplices of K_0, and for flipped key simplices unless
    allow_flipped. Sizes below 1e-12 diag^d (diag of all keys' points) count as degenerate.
    """
    k, _, d = keys.shape
    diag = float(np.linalg.norm(np.ptp(keys.reshape(-1, d), axis=0)))
    tiny = 1e-12 * max(diag, np.finfo(float).tiny) ** d
    vol0 = signed_volumes(keys[0], simplices)
    degenerate = np.flatnonzero(np.abs(vol0) <= tiny)
    if len(degenerate):
        kind = "area" if d == 2 else "volume"
        raise ValueError(
            f"key shape 0: simplices {first_indices(degenerate)} have zero {kind} "
            f"(first: vertices {simplices[degenerate[0]].tolist()}); remove or repair them"
        )
    maps = key_maps(keys, simplices)
    # vol_i sign(vol_0) = det(A_i) |vol_0|
    flipped = [np.zeros(0, np.int64)] + [np.flatnonzero(batched_det(a) * np.abs(vol0) <= tiny) for a in maps]
    bad = [i for i in range(1, k) if len(flipped[i])]
    if bad and not allow_flipped:
        i = bad[0]
        raise ValueError(
            f"key shape {i}: simplices {first_indices(flipped[i])} are flipped or degenerate relative to "
            "key shape 0 (det A <= 0): the key is inverted there. Repair the key, or pass "
            "allow_flipped=True to morph anyway without reflections"
        )
    return maps, np.sign(vol0), flipped


def _key_array(shapes):
    """Stack the key shapes, (k, n, d), naming the first bad key in every error."""
    if isinstance(shapes, np.ndarray) and shapes.ndim == 3:
        shapes = list(shapes)
    shapes = list(shapes)
    if len(shapes) < 2:
        raise ValueError(f"a sequence needs at least 2 key shapes, got {len(shapes)}")
    keys = []
    for i, x in enumerate(shapes):
        a = np.asarray(x, dtype=np.float64)
        if a.ndim != 2 or a.shape[1] not in (2, 3):
            raise ValueError(f"key shape {i} must be an (n, 2) or (n, 3) array of points, got shape {a.shape}")
        if len(a) == 0:
            raise ValueError(f"key shape {i} has no points")
        if keys and a.shape != keys[0].shape:
            raise ValueError(
                f"key shape {i} has shape {a.shape} but key shape 0 has {keys[0].shape}: all keys "
                "need the same vertices (vertex j of every key corresponds to vertex j of the first)"
            )
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        if len(bad):
            raise ValueError(f"key shape {i} has NaN or infinite coordinates at vertices {first_indices(bad)}")
        keys.append(a)
    return np.stack(keys)


class ARAPSequence:
    """As-rigid-as-possible path through key shapes K_0, ..., K_m (see the module docstring).

    Parameters
    ----------
    shapes : sequence of m + 1 >= 2 arrays (n, 2) or (n, 3), or an (m + 1, n, d) array
        The key shapes; vertex j of every key corresponds to vertex j of the first.
    simplices : (s, 3) triangles (2D) or (s, 4) tetrahedra (3D), int
    times : (m + 1,) strictly increasing key times; default 0, 1, ..., m
    interpolation : "cubic" (default, natural cubic spline), "catmull-rom" or "linear"
        How rotations and stretches move between keys (key_splines). "linear" is the
        piecewise path: between two keys exactly the pair morph's rule, with velocity
        jumps at the keys.
    weighting, anchor, allow_flipped, solver : as for ARAPInterpolator. A key simplex
        flipped relative to K_0 raises ValueError unless allow_flipped=True; the flipped
        simplices of key i are listed in flipped_input[i].
    stretch : "auto" (default), "linear" or "log"
        Path of the stretches, as for ARAPInterpolator (core.engine.stretch): "linear" splines
        S itself (eq. 5's (1 - t) I + t S for two keys), "log" splines log S and takes
        S(t) = exp(log S(t)) (positive definite for every t), "auto" linear inside
        [t_0, t_m] and log outside, so that extrapolated frames do not fold. For two keys every
        mode equals the pair morph with the same stretch, inside and outside the keys. A frame
        on the log path costs one symmetric eigen-decomposition per simplex more.
    kernel : "auto" (default), "compiled" or "numpy"
        How a frame builds its right-hand side: "compiled" = one numba pass from the key table
        (core.engine.sequence_rhs; needs numba, compiled in the constructor), "numpy" = the
        vectorised path (same numbers to round-off). "auto" as for ARAPInterpolator: compiled
        when numba is installed and either a disk cache is configured (core.engine.jit.configure)
        or there are at least jit.COMPILE_THRESHOLD simplices.

    Examples
    --------
    >>> seq = ARAPSequence([K0, K1, K2], triangles, times=[0, 10, 30])
    >>> V = seq(15.0)                     # (n, d)
    >>> Vs = seq.frames(range(31))        # (31, n, d)
    """

    def __init__(
        self,
        shapes,
        simplices,
        times=None,
        *,
        interpolation="cubic",
        weighting="area",
        anchor="centroid",
        allow_flipped=False,
        solver="auto",
        stretch="auto",
        kernel="auto",
    ):
        validate_paths(stretch, kernel)
        keys = _key_array(shapes)
        k, n, d = keys.shape
        self.spline = KeySpline(np.arange(k, dtype=np.float64) if times is None else times, interpolation)
        if len(self.spline.times) != k:
            raise ValueError(f"got {k} key shapes but {len(self.spline.times)} key times")
        _, _, s = validate_simplicial_pair(keys[0], keys[0], simplices)
        anchor = validated_anchor(anchor, n)
        self.keys, self.simplices, self.dim = keys, s, d
        self.times, self.interpolation = self.spline.times, interpolation
        self.weighting, self.anchor, self.stretch = weighting, anchor, stretch

        maps, self._source_sign, self.flipped_input = _checked_key_maps(keys, s, allow_flipped)
        self._param_table = self.spline.table(key_parameters(maps, simplex_adjacency(s, n)))
        del maps  # free the key maps before the factorisation (its peak memory)
        self._log_table = None  # the spline of log S, built on the first frame on the log path
        energy = ReferenceEnergy.from_shape(keys[0], s, weighting)
        self._system = ReferenceSystem(energy, anchor=None if anchor == "centroid" else anchor, solver=solver,
                                       coords=keys[0])
        self._centroid_table = self.spline.table([self._system.centroids(x) for x in keys])  # centroids (ncomp, d)
        if isinstance(anchor, int):
            self._anchor_table = self.spline.table(keys[:, anchor])
        self._block_frames = None  # frames per solver call, measured by frames()
        self._schedule = None  # compiled: how frames() computes its frames, measured there (FrameSchedule)
        self._setup_pass(kernel)

    def _setup_pass(self, kernel):
        """Choose the per-frame path (see the kernel parameter) and compile it now, on one simplex."""
        s, n, d = self.simplices, len(self.keys[0]), self.dim
        compiled = kernel == "compiled" or (kernel == "auto" and jit.worth_compiling(len(s)))
        self.kernel = "compiled" if compiled else "numpy"
        self._pass = None
        if compiled:
            k = jit.kernels("engine.sequence_rhs")
            self._pass = k.sequence_rhs_2d if d == 2 else k.sequence_rhs_3d
            start, w = self.spline.weights(float(self.times[0]))
            self._pass(np.ascontiguousarray(self._param_table[:, :, :1]), start, w, s[:1],
                       self._system.energy.weighted_gradients[:1], np.empty((n, d)), 0)

    # ---------------------------------------------------------------- solving
    def _uses_log(self, t):
        """Does the stretch take the log path at t (the stretch parameter)?"""
        inside = self.times[0] <= t <= self.times[-1]
        return self.stretch == "log" or (self.stretch == "auto" and not inside)

    def _log_stretches(self, t):
        """exp(L(t)) for the spline L(t) of log S_i through the keys, upper triangles (q, m).

        Simplices with a non-positive stretch eigenvalue at some key (flipped keys, allow_flipped)
        have no logarithm there and keep the linear spline of S.
        """
        d, rdim = self.dim, 1 if self.dim == 2 else 3
        upper = np.triu_indices(d)
        if self._log_table is None:
            keys = self.spline.key_values(self._param_table)[:, rdim:]  # (k, q, m)
            k, _, m = keys.shape
            full = np.empty((k, m, d, d))
            full[:, :, upper[0], upper[1]] = np.moveaxis(keys, 1, 2)
            full[:, :, upper[1], upper[0]] = np.moveaxis(keys, 1, 2)
            full = full.reshape(k * m, d, d)
            positive = (np.linalg.eigvalsh(full).min(axis=1) > 0).reshape(k, m).all(axis=0)
            logs = np.zeros_like(full)
            ok = np.tile(positive, k)
            logs[ok] = log_stretch(full[ok])
            self._log_table = self.spline.table(np.moveaxis(logs.reshape(k, m, d, d)[:, :, upper[0], upper[1]], 1, 2))
            self._log_positive = positive
        logs = self.spline.evaluate(self._log_table, t)  # (q, m)
        m = logs.shape[1]
        full = np.empty((m, d, d))
        full[:, upper[0], upper[1]] = logs.T
        full[:, upper[1], upper[0]] = logs.T
        return exp_stretch(full)[:, upper[0], upper[1]].T

    def parameters(self, t):
        """Per-simplex rotation and stretch parameters at t, component-major (p, m) as in key_parameters."""
        params = self.spline.evaluate(self._param_table, t)
        if self._uses_log(t):
            rdim = 1 if self.dim == 2 else 3
            logs = self._log_stretches(t)
            ok = self._log_positive
            params[rdim:, ok] = logs[:, ok]
        return params

    def target_maps(self, t):
        """The ideal per-simplex maps A_f(t) from K_0, (m, d, d)."""
        return np.swapaxes(maps_transposed(self.parameters(float(t))), -1, -2)

    def _placement(self, t):
        anchor = self.spline.evaluate(self._anchor_table, t) if isinstance(self.anchor, int) else None
        return Placement(self.spline.evaluate(self._centroid_table, t), anchor)

    def _rhs(self, ts):
        """Right-hand sides of the frames ts side by side, free rows only: (n_free, d len(ts))."""
        system, d = self._system, self.dim
        energy = system.energy
        if self._pass is None:
            return np.concatenate([energy.rhs(maps_transposed(self.parameters(t))) for t in ts], axis=1)[system.free]
        out = np.empty((system.n, d * len(ts)))
        for i, t in enumerate(ts):
            t = float(t)
            if self._uses_log(t):  # the parameters at t as a one-row table
                table, start, w = np.ascontiguousarray(self.parameters(t)[None]), 0, np.ones(1)
            else:
                table, (start, w) = self._param_table, self.spline.weights(t)
            self._pass(table, start, w, self.simplices, energy.weighted_gradients, out, i * d)
        return out[system.free]

    def _solve_block(self, ts):
        return self._system.positions(self._rhs(ts), [self._placement(t) for t in ts])

    def __call__(self, t):
        """Vertex positions V(t), (n, d) float64, for any real t."""
        t = float(t)
        if not np.isfinite(t):
            raise ValueError(f"t must be a finite number, got {t}")
        return self._solve_block([t])[0]

    def frames(self, ts):
        """V(t) for every t in ts, (len(ts), n, d): as a measured FrameSchedule computes them with
        the compiled pass, else several frames may share one solver call (both as for
        ARAPInterpolator.frames)."""
        ts = np.asarray(ts, dtype=np.float64).ravel()
        if not np.all(np.isfinite(ts)):
            raise ValueError("every t must be a finite number")
        n, d = self.keys.shape[1:]
        out = np.empty((len(ts), n, d))
        if self._pass is not None:  # compiled: a measured FrameSchedule
            if self._schedule is None:
                self._schedule = FrameSchedule(self._system.factor.releases_gil)

            def finish(b, chunk, place):
                self._system.positions(b, [self._placement(t) for t in chunk], place)

            self._schedule.run(ts, lambda t: self._rhs([t]), finish, out)
            self._block_frames = self._schedule.width
            return out
        widest = max(1, self._system.block_columns // d)
        self._block_frames = frames_in_blocks(ts, self._solve_block, out, widest, self._block_frames)
        return out

    # ----------------------------------------------------------- diagnostics
    @property
    def rotations(self):
        """Chosen rotation branch of every simplex at every key: (k, m) angles (2D) or (k, m, 3) vectors."""
        params = self.spline.key_values(self._param_table)
        return params[:, 0] if self.dim == 2 else np.swapaxes(params[:, :3], 1, 2)

    def flipped(self, t_or_points):
        """Number of simplices flipped relative to K_0 at t (or for given points)."""
        v = self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points
        return count_flipped(v, self.simplices, self._source_sign)

    def rigidity(self, t_or_points):
        """Rigidity error (quality.rigidity_error) of V(t) (or of given points) w.r.t. K_0."""
        v = self(t_or_points) if np.ndim(t_or_points) == 0 else t_or_points
        return rigidity_error(self.keys[0], v, self.simplices)
