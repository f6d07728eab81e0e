"""The interpolation engine (paper §2): per-simplex affine maps, their polar decomposition,
consistent rotations, and the factor-once least-squares solve for vertex positions."""
from .interpolation import ARAPInterpolator
from .linear_blend import (
    InBetweens,
    LinearBlend,
    even_inbetweens,
    measure_midpoints,
    measured_intervals,
    place_inbetweens,
)
from .linear_solve import SPDFactor, available_backends
from .quality import count_flipped, flipped_simplices, rigidity_error, signed_volumes, volume_ratio
from .sequence import ARAPSequence

__all__ = [
    "InBetweens",
    "LinearBlend",
    "even_inbetweens",
    "measure_midpoints",
    "measured_intervals",
    "place_inbetweens",
    "ARAPInterpolator",
    "ARAPSequence",
    "SPDFactor",
    "available_backends",
    "count_flipped",
    "flipped_simplices",
    "rigidity_error",
    "signed_volumes",
    "volume_ratio",
]
