"""ARAP Morph core: as-rigid-as-possible shape interpolation (Alexa, Cohen-Or, Levin 2000).

Pure numpy/scipy; no Blender import anywhere in this package, so it is usable and
testable outside Blender. Four subpackages:

- ``engine``: the interpolation itself (paper §2), for triangles and tetrahedra;
- ``planar``: compatible triangulations of two outlines (paper §3.1);
- ``volume``: tetrahedral meshes for closed surfaces (paper §3.2);
- ``io``: OBJ meshes and PC2 point caches.

The public API is re-exported here, so ``from core import ARAPInterpolator`` works.
"""
from . import engine, io, planar, volume
from .engine import *  # noqa: F403
from .io import *  # noqa: F403
from .planar import *  # noqa: F403
from .volume import *  # noqa: F403

#: Version of the numerics. Precompute caches are keyed on it, so a cache written by
#: another version of the engine or the pipelines is never reused.
__version__ = "0.3.0"

__all__ = ["__version__", *engine.__all__, *planar.__all__, *volume.__all__, *io.__all__]
