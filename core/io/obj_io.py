"""Minimal Wavefront OBJ reader/writer (pure Python + numpy).

Only what the 3D pipeline needs: ``v`` lines and ``f`` lines.  The vertex order of the file is
kept exactly (vertex i of the file is row i of the array), which is what makes two pose files with
identical connectivity correspond vertex-for-vertex — Blender's OBJ importer keeps this order too,
so the Blender batch script can use this reader for its reference data.

Face entries may be ``a``, ``a/b``, ``a//c`` or ``a/b/c``; only the position index is used.
Negative (relative) indices are resolved.  Polygons with more than three corners are split into a
triangle fan.  Texture coordinates, normals, groups and materials are ignored.
"""
from __future__ import annotations

import os

import numpy as np


def read_obj(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read an OBJ file and return ``(vertices (n, 3) float64, faces (m, 3) int64, 0-based)``.

    Raises ``ValueError`` (with file name and line number) on malformed ``v``/``f`` lines or face
    indices that refer to vertices that do not exist.
    """
    vertices: list[list[float]] = []
    faces: list[tuple[int, int, int]] = []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        for lineno, line in enumerate(fh, 1):
            if not line or line[0] not in "vf":
                continue
            parts = line.split()
            if not parts:
                continue
            tag = parts[0]
            if tag == "v":
                if len(parts) < 4:
                    raise ValueError(f"{path}:{lineno}: vertex line needs 3 coordinates")
                try:
                    vertices.append([float(parts[1]), float(parts[2]), float(parts[3])])
                except ValueError as exc:
                    raise ValueError(f"{path}:{lineno}: bad vertex coordinates: {line.strip()}") from exc
            elif tag == "f":
                if len(parts) < 4:
                    raise ValueError(f"{path}:{lineno}: face needs at least 3 vertices")
                n = len(vertices)
                idx = []
                for token in parts[1:]:
                    head = token.split("/", 1)[0]
                    try:
                        k = int(head)
                    except ValueError as exc:
                        raise ValueError(f"{path}:{lineno}: bad face index {token!r}") from exc
                    if k < 0:
                        k = n + k  # relative index: -1 is the last vertex read so far
                    else:
                        k -= 1
                    if k < 0:
                        raise ValueError(f"{path}:{lineno}: face index {token!r} out of range")
                    idx.append(k)
                for j in range(1, len(idx) - 1):  # triangle fan
                    faces.append((idx[0], idx[j], idx[j + 1]))
    V = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if F.size and F.max() >= len(V):
        raise ValueError(
            f"{path}: face index {int(F.max()) + 1} refers to a missing vertex "
            f"(file has {len(V)} vertices)"
        )
    return V, F


def write_obj(path: str | os.PathLike, vertices, faces) -> None:
    """Write ``vertices`` (n, 3) and triangle ``faces`` (m, 3, 0-based) as a plain OBJ file."""
    V = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    F = np.asarray(faces, dtype=np.int64).reshape(-1, 3) + 1
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("".join(f"v {x:.17g} {y:.17g} {z:.17g}\n" for x, y, z in V))
        fh.write("".join(f"f {a} {b} {c}\n" for a, b, c in F))
