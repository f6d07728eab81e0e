"""Input validation for simplicial morphs: every error names the problem and the first offenders."""
import numpy as np

from . import jit
from .stretch import STRETCH_MODES

__all__ = ["validate_simplicial_pair", "first_indices", "validate_paths", "validated_anchor"]


def first_indices(idx, k=5):
    """Format the first k entries of an index array for an error message."""
    idx = np.asarray(idx).ravel()
    head = ", ".join(str(int(i)) for i in idx[:k])
    return head + (f", ... ({len(idx)} in all)" if len(idx) > k else "")


def _points(name, x):
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] not in (2, 3):
        raise ValueError(f"{name} must be an (n, 2) or (n, 3) array of points, got shape {a.shape}")
    if len(a) == 0:
        raise ValueError(f"{name} has no points")
    bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
    if len(bad):
        raise ValueError(f"{name} has NaN or infinite coordinates at vertices {first_indices(bad)}")
    return a


def validate_simplicial_pair(source, target, simplices):
    """Check a source/target pair on one simplicial complex and return clean arrays.

    Raises ValueError for: point arrays that are not (n, 2)/(n, 3) or differ in
    shape, NaN/inf coordinates, simplices of the wrong arity for the dimension
    (triangles (m, 3) in 2D, tetrahedra (m, 4) in 3D), non-integer or out-of-range
    indices, a simplex that repeats a vertex, and vertices used by no simplex.
    Degenerate source simplices are checked by the caller, which knows the volumes.

    Returns (source, target, simplices) as float64, float64, int64 arrays.
    """
    p = _points("source", source)
    q = _points("target", target)
    if p.shape != q.shape:
        raise ValueError(
            f"source and target must have the same shape: source {p.shape}, target {q.shape} "
            "(vertex i of the source corresponds to vertex i of the target)"
        )
    n, d = p.shape
    s = np.asarray(simplices)
    kind = "triangles" if d == 2 else "tetrahedra"
    if s.ndim != 2 or s.shape[1] != d + 1:
        raise ValueError(
            f"{d}D points need {kind} of shape (m, {d + 1}); got simplices of shape {s.shape}"
        )
    if len(s) == 0:
        raise ValueError("no simplices given")
    if s.dtype.kind not in "iu":
        if s.dtype.kind == "f" and np.all(np.isfinite(s)) and np.all(s == np.round(s)):
            s = s.astype(np.int64)
        else:
            raise ValueError(f"simplex indices must be integers, got dtype {s.dtype}")
    s = s.astype(np.int64, copy=False)
    bad = np.flatnonzero(np.any((s < 0) | (s >= n), axis=1))
    if len(bad):
        raise ValueError(
            f"simplex indices out of range [0, {n}) in simplices {first_indices(bad)} "
            f"(first: {s[bad[0]].tolist()})"
        )
    srt = np.sort(s, axis=1)
    bad = np.flatnonzero(np.any(srt[:, 1:] == srt[:, :-1], axis=1))
    if len(bad):
        raise ValueError(f"simplices {first_indices(bad)} repeat a vertex (first: {s[bad[0]].tolist()})")
    used = np.zeros(n, bool)
    used[s.ravel()] = True
    unused = np.flatnonzero(~used)
    if len(unused):
        raise ValueError(
            f"vertices {first_indices(unused)} belong to no simplex; remove them "
            "(their path would be undetermined)"
        )
    return p, q, s


def validate_paths(stretch, kernel):
    """Check the stretch path (core.engine.stretch) and the per-frame kernel (core.engine.jit) options."""
    if stretch not in STRETCH_MODES:
        raise ValueError(f"stretch must be one of {STRETCH_MODES}, got {stretch!r}")
    if kernel not in jit.KERNELS:
        raise ValueError(f"kernel must be one of {jit.KERNELS}, got {kernel!r}")
    if kernel == "compiled" and not jit.available():
        raise ValueError("kernel='compiled' needs numba, which is not installed here; use kernel='auto'")


def validated_anchor(anchor, n):
    """The translation gauge option: "centroid" or a vertex index in [0, n), returned as an int."""
    if isinstance(anchor, str) and anchor == "centroid":
        return anchor
    if isinstance(anchor, (bool, np.bool_)) or not isinstance(anchor, (int, np.integer)):
        raise ValueError(f"anchor must be 'centroid' or a vertex index, got {anchor!r}")
    if not 0 <= int(anchor) < n:
        raise ValueError(f"anchor vertex {anchor} is out of range [0, {n})")
    return int(anchor)
