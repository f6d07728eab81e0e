"""File formats: Wavefront OBJ meshes and PC2 point caches."""
from .cache_formats import PC2Writer, read_pc2, write_pc2
from .obj_io import read_obj, write_obj

__all__ = ["PC2Writer", "read_obj", "read_pc2", "write_obj", "write_pc2"]
