"""Point-cache file formats (pure Python + numpy, no bpy).

PC2 (Blender's Mesh Cache modifier, 3ds Max "Point Cache 2") is little-endian::

    char[12]  b"POINTCACHE2\\0"
    int32     file version (1)
    int32     vertex count
    float32   start frame
    float32   sample rate (frames between samples)
    int32     frame (sample) count
    float32   x, y, z for every vertex of sample 0, then sample 1, ...

The header is 32 bytes.  :class:`PC2Writer` streams frames to disk (a long animation of a big
mesh never has to sit in memory) and writes to a temporary file that replaces the target only
when the writer is closed without error, so a cancelled bake never leaves a half-written cache.

Examples
--------
>>> import numpy as np, tempfile, os
>>> frames = np.zeros((3, 4, 3), dtype=np.float32)
>>> path = os.path.join(tempfile.mkdtemp(), "a.pc2")
>>> write_pc2(path, frames, start=1.0)
>>> read_pc2(path).frames.shape
(3, 4, 3)
"""
from __future__ import annotations

import os
import struct
from dataclasses import dataclass

import numpy as np

__all__ = ["PC2_MAGIC", "PC2_HEADER", "PC2Writer", "PC2Cache", "write_pc2", "read_pc2", "read_pc2_header"]

PC2_MAGIC = b"POINTCACHE2\0"
PC2_HEADER = struct.Struct("<12siiffi")  # 32 bytes
assert PC2_HEADER.size == 32


@dataclass
class PC2Cache:
    """Contents of a PC2 file: ``frames`` (k, n, 3) float32, ``start`` frame, ``sample_rate``."""

    frames: np.ndarray
    start: float
    sample_rate: float

    @property
    def vertex_count(self) -> int:
        return int(self.frames.shape[1])

    @property
    def frame_count(self) -> int:
        return int(self.frames.shape[0])


def _check_finite(block: np.ndarray) -> None:
    if not np.all(np.isfinite(block)):
        bad = np.argwhere(~np.isfinite(block))[0]
        raise ValueError(f"PC2: non-finite coordinate at index {tuple(int(i) for i in bad)}")


class PC2Writer:
    """Stream frames into a PC2 file.

    Parameters
    ----------
    path : str
        Output file.  Written atomically: a ``.tmp`` sibling is renamed on :meth:`close`.
    vertex_count : int
        Vertices per frame.
    start : float
        Frame number of the first sample.
    sample_rate : float
        Frames between two samples (1.0 = one sample per frame).

    Use as a context manager; an exception inside the ``with`` block discards the file.
    """

    def __init__(self, path: str, vertex_count: int, start: float = 1.0, sample_rate: float = 1.0):
        vertex_count = int(vertex_count)
        if vertex_count <= 0:
            raise ValueError(f"PC2: vertex count must be positive, got {vertex_count}")
        if not (np.isfinite(start) and np.isfinite(sample_rate)) or sample_rate <= 0:
            raise ValueError(f"PC2: bad start {start!r} / sample rate {sample_rate!r}")
        self.path = os.fspath(path)
        self.vertex_count = vertex_count
        self.start = float(start)
        self.sample_rate = float(sample_rate)
        self.frame_count = 0
        self._tmp = self.path + ".tmp"
        self._fh = open(self._tmp, "wb")
        self._fh.write(PC2_HEADER.pack(PC2_MAGIC, 1, vertex_count, self.start, self.sample_rate, 0))

    def add_frames(self, frames) -> None:
        """Append one (n, 3) frame or a (k, n, 3) block of frames."""
        block = np.asarray(frames, dtype="<f4")
        if block.ndim == 2:
            block = block[None]
        if block.ndim != 3 or block.shape[1:] != (self.vertex_count, 3):
            raise ValueError(
                f"PC2: frames must have shape (k, {self.vertex_count}, 3), got {tuple(np.shape(frames))}")
        _check_finite(block)
        self._fh.write(np.ascontiguousarray(block).tobytes())
        self.frame_count += block.shape[0]

    add_frame = add_frames

    def close(self) -> None:
        if self._fh is None:
            return
        self._fh.seek(0)
        self._fh.write(PC2_HEADER.pack(PC2_MAGIC, 1, self.vertex_count, self.start,
                                       self.sample_rate, self.frame_count))
        self._fh.close()
        self._fh = None
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        """Discard the partial file."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        try:
            os.remove(self._tmp)
        except OSError:
            pass

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


def write_pc2(path: str, frames, start: float = 1.0, sample_rate: float = 1.0) -> None:
    """Write (k, n, 3) ``frames`` to ``path`` as PC2 (see module docstring)."""
    block = np.asarray(frames)
    if block.ndim != 3 or block.shape[2] != 3 or block.shape[0] == 0:
        raise ValueError(f"PC2: frames must have shape (k>0, n, 3), got {block.shape}")
    with PC2Writer(path, block.shape[1], start=start, sample_rate=sample_rate) as w:
        w.add_frames(block)


def read_pc2_header(path: str) -> tuple[int, int, float, float, int]:
    """Return (version, vertex count, start, sample rate, frame count) of a PC2 file."""
    with open(path, "rb") as fh:
        head = fh.read(PC2_HEADER.size)
    if len(head) != PC2_HEADER.size:
        raise ValueError(f"PC2: {path!r} is too short for a header ({len(head)} bytes)")
    magic, version, nv, start, rate, nf = PC2_HEADER.unpack(head)
    if magic != PC2_MAGIC:
        raise ValueError(f"PC2: {path!r} does not start with {PC2_MAGIC!r} (found {magic!r})")
    return version, nv, start, rate, nf


def read_pc2(path: str) -> PC2Cache:
    """Read a PC2 file; checks the header against the file size."""
    version, nv, start, rate, nf = read_pc2_header(path)
    expected = PC2_HEADER.size + 12 * nv * nf
    size = os.path.getsize(path)
    if size != expected:
        raise ValueError(f"PC2: {path!r} has {size} bytes, header ({nv} vertices x {nf} frames) "
                         f"implies {expected}")
    data = np.fromfile(path, dtype="<f4", offset=PC2_HEADER.size)
    return PC2Cache(frames=data.reshape(nf, nv, 3), start=float(start), sample_rate=float(rate))
