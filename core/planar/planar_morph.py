"""A 2D morph placed in 3D: the plane of two planar outlines, and the morph lifted into it.

The planar pipeline (paper §3.1) and the engine work in the plane; a curve object lives in 3D.
:func:`plane_frame` finds the plane of the source outline, :class:`PlanarMorph` maps the 2D frames
back onto it (and moves along the normal towards a parallel target plane).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class PlaneFrame:
    """Best-fit plane of a point set: ``origin + x u + y v``, unit normal ``n``.

    ``deviation``: largest distance of a point from the plane; ``flatness``: second singular value
    over the first (about 0 when the points lie on a line)."""

    origin: np.ndarray
    u: np.ndarray
    v: np.ndarray
    n: np.ndarray
    deviation: float
    flatness: float

    def to_plane(self, points: np.ndarray) -> np.ndarray:
        """(k, 3) points -> (k, 2) plane coordinates."""
        return (points - self.origin) @ np.stack([self.u, self.v], axis=1)

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distances of (k, 3) points along the normal."""
        return (points - self.origin) @ self.n


def plane_frame(points: np.ndarray) -> PlaneFrame:
    """The least-squares plane of ``points`` (k, 3), with u along the world X axis projected into it
    (Y when the plane is perpendicular to X) and v pointing "up" (towards +Z, or +Y for a
    horizontal plane), so that the picture stays upright."""
    points = np.asarray(points, dtype=np.float64)
    c = points.mean(axis=0)
    _, sv, vt = np.linalg.svd(points - c, full_matrices=False)
    n = vt[2] / np.linalg.norm(vt[2])
    axes = np.eye(3)
    e = axes[0] if abs(n[0]) < 0.9 else axes[1]
    u = e - (e @ n) * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    up = axes[2] if abs(n[2]) < 0.9 else axes[1]
    if v @ up < 0:
        n, v = -n, -v
    deviation = float(np.max(np.abs((points - c) @ n)))
    flatness = float(sv[1] / sv[0]) if sv[0] > 0 else 0.0
    return PlaneFrame(origin=c, u=u, v=v, n=n, deviation=deviation, flatness=flatness)


class PlanarMorph:
    """A 2D morph lifted into a plane: x(t) = c + x u + y v + t h n, with h the target plane's offset.

    ``morph2d``: anything with ``frames(ts) -> (k, n, 2)`` (ARAPInterpolator, LinearBlend).
    With ``triangles`` it also counts, per evaluated frame, the triangles that are flipped or
    degenerate (ARAP does not guarantee none): ``flipped`` maps t -> count."""

    def __init__(self, morph2d, plane: PlaneFrame, offset: float, triangles=None):
        self.morph2d = morph2d
        self.plane = plane
        self.offset = float(offset)
        self.triangles = None if triangles is None else np.asarray(triangles, dtype=np.int64)
        self.flipped: dict[float, int] = {}
        self.evaluated = 0  # shapes evaluated so far (checked for flips when triangles are given)

    def lift(self, xy: np.ndarray, ts) -> np.ndarray:
        """(k, n, 2) plane coordinates at times ``ts`` (k,) -> (k, n, 3) points."""
        p = self.plane
        t = np.asarray(ts, dtype=np.float64).reshape(-1, 1, 1)
        return p.origin + xy[..., :1] * p.u + xy[..., 1:2] * p.v + t * self.offset * p.n

    def frames(self, ts) -> np.ndarray:
        ts = np.asarray(ts, dtype=np.float64).ravel()
        xy = np.asarray(self.morph2d.frames(ts))
        self.evaluated += len(ts)
        if self.triangles is not None:
            a, b, c = (xy[:, self.triangles[:, i]] for i in range(3))
            area2 = ((b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1])
                     - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0]))
            bad = np.count_nonzero(~(area2 > 0), axis=1)
            for t, k in zip(ts, bad):
                if k:
                    self.flipped[float(t)] = int(k)
        return self.lift(xy, ts)
