"""Rotation parameters of the per-simplex maps and their interpolation R(t) (paper §2.1, eq. 5).

2D: R_gamma is parameterised by its angle gamma and R(t) = R_{t gamma}.
3D: R is parameterised by its rotation vector r = log R and R(t) = exp(t r).

Beyond the paper: an angle (or rotation vector) is only defined up to 2*pi, and
the paper picks each one independently, which breaks for parts that turn by more
than 180 degrees. consistent_branches() picks the branch of every simplex so that
neighbours differ by less than pi, breadth-first from the simplex whose rotation
is smallest in its connected component.
"""
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components

__all__ = [
    "rotation_angle_2d",
    "rotation_vector",
    "rotation_from_vector",
    "rodrigues_terms",
    "consistent_branches",
    "nearest_branch",
]

TWO_PI = 2.0 * np.pi


def rotation_angle_2d(r):
    """Angle gamma in (-pi, pi] of 2x2 rotations R_gamma, shape (m,)."""
    return np.arctan2(r[..., 1, 0], r[..., 0, 0])


def _vee(w):
    """(m,3,3) skew-symmetric -> (m,3) axial vectors."""
    return np.stack([w[..., 2, 1], w[..., 0, 2], w[..., 1, 0]], axis=-1)


def _skew(v):
    """(m,3) vectors -> (m,3,3) cross-product matrices [v]x."""
    z = np.zeros(v.shape[:-1])
    x, y, w = v[..., 0], v[..., 1], v[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def rotation_vector(r):
    """Principal logarithm of 3x3 rotations: rotation vectors theta * n, theta in [0, pi], shape (m, 3).

    Robust at both ends: near theta = 0 the axial part of (R - R^T)/2 is used
    directly, near theta = pi the axis comes from the symmetric part
    (R + R^T)/2 - cos(theta) I = (1 - cos(theta)) n n^T, its sign from the axial part.
    """
    r = np.asarray(r, dtype=np.float64)
    tr = np.trace(r, axis1=-2, axis2=-1)
    cos = np.clip(0.5 * (tr - 1.0), -1.0, 1.0)
    theta = np.arccos(cos)
    w = _vee(0.5 * (r - np.swapaxes(r, -1, -2)))  # sin(theta) n
    sin = np.sin(theta)
    out = np.empty(r.shape[:-1])
    small = sin > 1e-6
    # generic and small angles: theta / sin(theta) -> 1
    scale = np.where(small, theta / np.where(small, sin, 1.0), 1.0)
    out[:] = w * scale[..., None]
    near_pi = (~small) & (theta > 1.0)
    if np.any(near_pi):
        rs = r[near_pi]
        sym = 0.5 * (rs + np.swapaxes(rs, -1, -2)) - cos[near_pi][:, None, None] * np.eye(3)
        col = np.argmax(np.einsum("kii->ki", sym), axis=1)
        n = sym[np.arange(len(rs)), :, col]
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        sgn = np.sign(np.einsum("ki,ki->k", n, w[near_pi]))
        sgn[sgn == 0] = 1.0
        out[near_pi] = n * (sgn * theta[near_pi])[:, None]
    return out


def rodrigues_terms(rotvec):
    """Precomputed (theta, K, K^2) with K = [n]x for R(t) = I + sin(t theta) K + (1 - cos(t theta)) K^2."""
    theta = np.linalg.norm(rotvec, axis=-1)
    n = np.zeros_like(rotvec)
    nz = theta > 0
    n[nz] = rotvec[nz] / theta[nz, None]
    k = _skew(n)
    return theta, k, k @ k


def rotation_from_vector(rotvec):
    """exp of rotation vectors (Rodrigues' formula), shape (m, 3, 3)."""
    theta, k, k2 = rodrigues_terms(np.asarray(rotvec, dtype=np.float64))
    return np.eye(3) + np.sin(theta)[:, None, None] * k + (1 - np.cos(theta))[:, None, None] * k2


def nearest_branch(values, reference):
    """The 2 pi branch of each rotation nearest to a reference rotation parameter.

    values, reference: (m,) angles (2D) or (m, 3) rotation vectors (3D). An angle gamma has the
    branches gamma + 2 pi k; a 3D rotation with axis n and angle theta has the logarithms
    n (theta + 2 pi k), and the one nearest to the reference p has theta + 2 pi k closest to n . p.
    An (almost) identity rotation has no axis of its own and borrows the reference's.
    Used between neighbouring simplices (consistent_branches) and between consecutive key shapes.
    """
    if values.ndim == 1:
        return values + TWO_PI * np.round((reference - values) / TWO_PI)
    theta = np.linalg.norm(values, axis=1)
    n = np.zeros_like(values)
    nz = theta > 1e-12
    n[nz] = values[nz] / theta[nz, None]
    pn = np.linalg.norm(reference, axis=1)
    borrow = (~nz) & (pn > 0)
    n[borrow] = reference[borrow] / pn[borrow, None]
    k = np.round((np.einsum("ij,ij->i", n, reference) - theta) / TWO_PI)
    return n * (theta + TWO_PI * k)[:, None]


def consistent_branches(values, adjacency):
    """Choose 2*pi branches so that neighbouring simplices' rotations differ by less than pi.

    values: (m,) angles (2D) or (m, 3) rotation vectors (3D), principal branch.
    adjacency: (m, m) sparse dual graph (see topology.simplex_adjacency).

    In every connected component the simplex with the smallest rotation keeps
    its principal value (so a rigid pair turns the short way round and a bend keeps
    its unbent end still); the others are visited breadth-first and each takes
    the branch nearest to the branch of the simplex it was reached from.
    Work is vectorised: 2D over all simplices at once, 3D per BFS level.
    """
    values = np.asarray(values, dtype=np.float64)
    m = len(values)
    mag = np.abs(values) if values.ndim == 1 else np.linalg.norm(values, axis=1)
    ncomp, labels = connected_components(adjacency, directed=False)
    # root of each component: its smallest rotation (ties -> lowest index)
    order = np.lexsort((np.arange(m), mag, labels))
    first = np.flatnonzero(np.r_[True, labels[order][1:] != labels[order][:-1]])
    roots = order[first]
    # one BFS from a virtual node m linked to every root
    adj = sp.csr_matrix(adjacency)
    link = sp.coo_matrix((np.ones(ncomp), (np.full(ncomp, m), roots)), shape=(m + 1, m + 1))
    big = sp.bmat([[adj, None], [None, sp.csr_matrix((1, 1))]], format="csr") + link + link.T
    bfs, pred = breadth_first_order(big, m, directed=False, return_predecessors=True)
    bfs = bfs[1:]  # drop the virtual node
    anc = pred.copy()
    anc[m] = m
    if values.ndim == 1:
        # 2D: a child's branch is its parent's plus round((parent - child) / 2 pi) (the shift
        # is an integer), so each branch is a sum of per-edge shifts along the path to its
        # root: summed for all simplices at once by pointer jumping
        shift = np.zeros(m + 1)
        child = bfs[pred[bfs] != m]
        shift[child] = np.round((values[pred[child]] - values[child]) / TWO_PI)
        while np.any(anc != m):
            shift = shift + shift[anc]
            anc = anc[anc]
        return values + TWO_PI * shift[:m]
    # 3D: BFS depth by pointer jumping (vectorised), then level by level
    depth = (np.arange(m + 1) != m).astype(np.int64)
    while np.any(anc[anc] != anc):
        depth = depth + depth[anc]
        anc = anc[anc]
    d = depth[bfs]
    out = values.copy()
    cuts = np.flatnonzero(np.diff(d)) + 1
    for level in np.split(bfs, cuts)[1:]:  # level 1 = the roots, kept as they are
        out[level] = nearest_branch(values[level], out[pred[level]])
    return out
