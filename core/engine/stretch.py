"""Paths of the symmetric stretch factor S_f of A_f = R_f S_f (paper §2.1, eq. 5).

The paper interpolates the stretch linearly, S(t) = (1 - t) I + t S. Inside [0, 1] that is
positive definite whenever S is; outside it is not: at t = 1.5 an eigenvalue of S below 1/3,
at t = -0.5 one above 3, gives (1 - t) + t lambda <= 0 and the simplex folds.

The log path S(t) = exp(t log S) = Q diag(lambda^t) Q^T (S = Q diag(lambda) Q^T) agrees with
the linear one at t = 0 and t = 1 and is positive definite for every real t. An eigenvalue
lambda <= 0 (a flipped input simplex, allowed by ``allow_flipped``) has no logarithm: that
eigenvalue keeps the linear path (1 - t) + t lambda, so its simplex still passes through zero
size as it must.

Modes: "linear", "log", and "auto" (linear for t in [0, 1], log outside).

For several key shapes (core.engine.sequence) the log path splines L = log S over the key times
and takes S(t) = exp(L(t)) (log_stretch, exp_stretch); for two keys that is exp(t log S) again.
2x2: eigen-decomposition in closed form; 3x3: batched symmetric eigensolver.
"""
import numpy as np

__all__ = ["STRETCH_MODES", "uses_log", "eigen_stretch", "eigen_powers", "stretch_at", "log_stretch", "exp_stretch"]

STRETCH_MODES = ("auto", "linear", "log")


def uses_log(mode, t):
    """Does stretch mode `mode` take the log path at time t?"""
    return mode == "log" or (mode == "auto" and not 0.0 <= t <= 1.0)


def eigen_stretch(s):
    """Eigen-decomposition of symmetric stretches, in the form the log path uses.

    2D: (m, 4) rows (lambda_1, lambda_2, cos 2 phi, sin 2 phi) with S = R_phi diag(lambda) R_phi^T
    (closed form). 3D: (lambda (m, 3), Q (m, 3, 3)) with S = Q diag(lambda) Q^T.
    """
    s = np.asarray(s, dtype=np.float64)
    if s.shape[-1] == 2:
        a, b, c = s[:, 0, 0], 0.5 * (s[:, 0, 1] + s[:, 1, 0]), s[:, 1, 1]
        mean, half = 0.5 * (a + c), 0.5 * (a - c)
        r = np.hypot(half, b)
        two_phi = np.arctan2(b, half)  # atan2(0, 0) = 0: any axes for a multiple of I
        return np.stack([mean + r, mean - r, np.cos(two_phi), np.sin(two_phi)], axis=1)
    lam, q = np.linalg.eigh(s)
    return lam, q


def eigen_powers(lam, t, log):
    """g(lambda, t): lambda^t on the log path (lambda > 0), else (1 - t) + t lambda."""
    lin = (1.0 - t) + t * lam
    if not log:
        return lin
    pos = lam > 0
    return np.where(pos, np.exp(t * np.log(np.where(pos, lam, 1.0))), lin)


def stretch_at(s, t, mode, eig=None):
    """S(t) for stretches s (m, d, d) at time t in stretch mode `mode`, shape (m, d, d).

    eig: the precomputed eigen_stretch(s) (used on the log path only).
    """
    if not uses_log(mode, t):
        d = s.shape[-1]
        return (1.0 - t) * np.eye(d) + t * s
    eig = eigen_stretch(s) if eig is None else eig
    if s.shape[-1] == 2:
        return _compose_2d(eigen_powers(eig[:, 0], t, True), eigen_powers(eig[:, 1], t, True), eig)
    lam, q = eig
    return _compose_3d(eigen_powers(lam, t, True), q)


def _compose_2d(g1, g2, eig):
    """R_phi diag(g1, g2) R_phi^T with the axes of eigen_stretch rows eig, (m, 2, 2)."""
    mean, half = 0.5 * (g1 + g2), 0.5 * (g1 - g2)
    out = np.empty((len(g1), 2, 2))
    out[:, 0, 0] = mean + half * eig[:, 2]
    out[:, 1, 1] = mean - half * eig[:, 2]
    out[:, 0, 1] = out[:, 1, 0] = half * eig[:, 3]
    return out


def _compose_3d(g, q):
    """Q diag(g) Q^T, (m, 3, 3)."""
    return np.einsum("mij,mj,mkj->mik", q, g, q)


def _symmetric_function(s, fn):
    """fn applied to the eigenvalues of symmetric matrices s (m, d, d)."""
    eig = eigen_stretch(s)
    if s.shape[-1] == 2:
        return _compose_2d(fn(eig[:, 0]), fn(eig[:, 1]), eig)
    return _compose_3d(fn(eig[0]), eig[1])


def log_stretch(s):
    """Matrix logarithm of positive definite symmetric stretches s (m, d, d)."""
    return _symmetric_function(s, np.log)


def exp_stretch(log_s):
    """Matrix exponential of symmetric matrices (m, d, d): positive definite stretches."""
    return _symmetric_function(log_s, np.exp)
