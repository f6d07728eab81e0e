"""Quality measures of a simplicial mesh in a morph: flips, rigidity, area/volume change.

Used by the tests, the benchmarks and the Blender UI.
"""
import math

import numpy as np

from .affine import affine_maps, batched_det, edge_matrices, polar_decomposition

__all__ = ["signed_volumes", "flipped_simplices", "count_flipped", "rigidity_error", "volume_ratio"]


def signed_volumes(points, simplices):
    """Signed area (triangles in 2D) or volume (tetrahedra in 3D) of every simplex, shape (m,).

    Positive for counter-clockwise triangles and for tetrahedra (p0, p1, p2, p3)
    with (p1 - p0) . ((p2 - p0) x (p3 - p0)) > 0.
    """
    e = edge_matrices(points, simplices)
    d = e.shape[-1]
    return batched_det(e) / math.factorial(d)


def flipped_simplices(points, simplices, reference_sign=None):
    """Indices of simplices that are flipped or degenerate.

    reference_sign: (m,) signs (or signed volumes) the simplices should have,
    e.g. signed_volumes(source, simplices). Default: every simplex should be
    positively oriented. A simplex counts as flipped when its signed volume times
    its reference sign is <= 0.
    """
    vol = signed_volumes(points, simplices)
    sign = np.ones_like(vol) if reference_sign is None else np.sign(np.asarray(reference_sign, float))
    return np.flatnonzero(vol * sign <= 0)


def count_flipped(points, simplices, reference_sign=None):
    """Number of flipped or degenerate simplices (see flipped_simplices)."""
    return int(len(flipped_simplices(points, simplices, reference_sign)))


def rigidity_error(source, points, simplices, weights=None):
    """Weighted mean over simplices of ||B_f - R_f||_F^2.

    B_f is the linear part of the map source simplex -> current simplex (eq. 7)
    and R_f the rotation nearest to it (polar factor). Zero exactly when every
    simplex moved rigidly. Weights default to the source areas/volumes.
    """
    b = affine_maps(source, points, simplices)
    r, _ = polar_decomposition(b)
    err = np.sum((b - r) ** 2, axis=(1, 2))
    w = np.abs(signed_volumes(source, simplices)) if weights is None else np.asarray(weights, float)
    return float(np.sum(w * err) / np.sum(w))


def volume_ratio(source, points, simplices):
    """Per-simplex area/volume ratio current / source, shape (m,)."""
    return signed_volumes(points, simplices) / signed_volumes(source, simplices)
