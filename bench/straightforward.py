"""A straightforward implementation of as-rigid-as-possible interpolation, independent of the
engine: the yardstick that bench_core.py measures the engine against, run beside it.

What one writes from the paper with numpy and SciPy and no further tuning: per simplex the
affine map's linear part A = M_Q M_P^-1 (eq. 1), its polar decomposition A = R S by SVD (eq. 3),
A(t) = R(t) ((1 - t) I + t S) with R(t) the rotation by t times its angle (2D) or rotation vector
(3D, SciPy's Rotation) (eq. 5); positions minimise sum_f area_f ||B_f(V) - A_f(t)||^2 (eq. 9)
with vertex 0 pinned at its linear path; H = G^T W G is assembled by SciPy and factored once by
SuperLU (default options); each frame is a sparse product for the right-hand side and one solve.
"""
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial.transform import Rotation

__all__ = ["StraightforwardARAP"]


class StraightforwardARAP:
    """Morph from source p (n, d) to target q over simplices (m, d + 1), d = 2 or 3."""

    def __init__(self, p, q, simplices):
        p, q = np.asarray(p, float), np.asarray(q, float)
        s = np.asarray(simplices)
        n, d = p.shape
        m = len(s)
        self.p, self.q, self.d = p, q, d
        ep = np.stack([p[s[:, k + 1]] - p[s[:, 0]] for k in range(d)], axis=2)  # (m, d, d) columns
        eq = np.stack([q[s[:, k + 1]] - q[s[:, 0]] for k in range(d)], axis=2)
        inv = np.linalg.inv(ep)
        a = eq @ inv  # eq. 1
        u, sig, vt = np.linalg.svd(a)
        r = u @ vt
        flip = np.linalg.det(r) < 0
        u[flip, :, -1] *= -1
        sig[flip, -1] *= -1
        r = u @ vt
        self.stretch = np.einsum("fji,fj,fjk->fik", vt, sig, vt)  # S = V Sigma V^T
        if d == 2:
            self.angle = np.arctan2(r[:, 1, 0], r[:, 0, 0])
        else:
            self.rotvec = Rotation.from_matrix(r).as_rotvec()
        # G: rows (f, i) give row i of B_f = [v_1 - v_0, ...] M_P^-1 as a combination of vertices
        grad = np.concatenate([-inv.sum(axis=1, keepdims=True), inv], axis=1)  # (m, d + 1, d)
        rows = (np.arange(m)[:, None, None] * d + np.arange(d)[None, :, None]).repeat(d + 1, axis=2)
        cols = np.broadcast_to(s[:, None, :], (m, d, d + 1))
        vals = grad.transpose(0, 2, 1)  # vals[f, i, k] = d(barycentric k)/dx_i
        g = sp.csr_matrix((vals.ravel(), (rows.ravel(), cols.ravel())), shape=(m * d, n))
        area = np.abs(np.linalg.det(ep)) / (2.0 if d == 2 else 6.0)
        w = sp.diags(np.repeat(area, d))
        self.gtw = (g.T @ w).tocsr()
        h = (self.gtw @ g).tocsc()
        self.free = np.arange(1, n)
        self.h_pinned = h[:, [0]][self.free]
        self.lu = spla.splu(h[self.free][:, self.free].tocsc())

    def maps(self, t):
        """A_f(t) (m, d, d), eq. 5."""
        d = self.d
        st = (1.0 - t) * np.eye(d) + t * self.stretch
        if d == 2:
            c, s = np.cos(t * self.angle), np.sin(t * self.angle)
            r = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
        else:
            r = Rotation.from_rotvec(t * self.rotvec).as_matrix()
        return r @ st

    def rhs(self, t):
        """G^T W vec(A(t)^T): the right-hand side of eq. 10 for all vertices (n, d)."""
        a = self.maps(t)  # a[f, k, i]: row k of A_f, column i
        return self.gtw @ a.transpose(0, 2, 1).reshape(-1, self.d)

    def solve(self, b, t):
        """Vertex positions (n, d) from the right-hand side b, vertex 0 pinned on its linear path."""
        v0 = (1.0 - t) * self.p[0] + t * self.q[0]
        out = np.empty((len(self.p), self.d))
        out[0] = v0
        out[1:] = self.lu.solve(b[1:] - self.h_pinned @ v0[None, :])
        return out

    def __call__(self, t):
        return self.solve(self.rhs(t), t)
