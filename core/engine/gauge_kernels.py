"""Compiled passes of the translation gauge (core.engine.reference_system.ReferenceSystem.place)
for meshes of several connected components: one pass each, no per-coordinate bincount and no
gathered (n, d) shift array.

Import through core.engine.jit.kernels("engine.gauge_kernels").
"""
import numba
import numpy as np

from .jit import cache_enabled

_jit = numba.njit(cache=cache_enabled(), nogil=True)


@_jit
def component_centroids(x, labels, weights, ncomp):
    """sum over the vertices v of each component c of weights[v] x[v]: (ncomp, d).

    weights: masses divided by their component's total, so that the sums are the centroids."""
    d = x.shape[1]
    out = np.zeros((ncomp, d))
    for v in range(x.shape[0]):
        c = labels[v]
        w = weights[v]
        for j in range(d):
            out[c, j] += w * x[v, j]
    return out


@_jit
def shift_components(x, labels, shift):
    """x[v] += shift[labels[v]] for every vertex, in place."""
    d = x.shape[1]
    for v in range(x.shape[0]):
        c = labels[v]
        for j in range(d):
            x[v, j] += shift[c, j]
