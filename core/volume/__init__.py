"""The volume pipeline (paper §3.2): tetrahedralise the source surface, deform the tet mesh
to the target as rigidly as possible, morph the tets and carry the surface along."""
from .mesh_checks import MorphReport
from .mode_choice import ModeChoice, VolumeUnsuitable
from .tetra import TetMesh, tetrahedralize
from .volume_morph import VolumeMorph
from .volume_sequence import VolumeSequence

__all__ = ["ModeChoice", "MorphReport", "TetMesh", "VolumeMorph", "VolumeSequence", "VolumeUnsuitable",
           "tetrahedralize"]
