"""PC2 writer/reader (core/io/cache_formats.py): byte layout, round trip, streaming, errors."""
import struct

import numpy as np
import pytest

from core.io.cache_formats import PC2Writer, read_pc2, read_pc2_header, write_pc2


def test_header_layout_is_little_endian_32_bytes(tmp_path):
    frames = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3)
    p = tmp_path / "a.pc2"
    write_pc2(p, frames, start=5.0, sample_rate=0.5)
    raw = p.read_bytes()
    assert len(raw) == 32 + 2 * 3 * 3 * 4
    assert raw[:12] == b"POINTCACHE2\0"
    assert struct.unpack("<iiffi", raw[12:32]) == (1, 3, 5.0, 0.5, 2)
    # first float after the header is frame 0 / vertex 0 / x, little-endian
    assert struct.unpack("<3f", raw[32:44]) == (0.0, 1.0, 2.0)
    assert struct.unpack("<f", raw[-4:])[0] == 17.0


def test_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    frames = rng.normal(size=(7, 50, 3))
    p = tmp_path / "b.pc2"
    write_pc2(p, frames, start=-3.0)
    cache = read_pc2(p)
    assert cache.frames.shape == (7, 50, 3)
    assert cache.start == -3.0 and cache.sample_rate == 1.0
    np.testing.assert_allclose(cache.frames, frames.astype(np.float32))
    assert read_pc2_header(p) == (1, 50, -3.0, 1.0, 7)


def test_streaming_writer_counts_frames(tmp_path):
    p = tmp_path / "c.pc2"
    with PC2Writer(p, 4, start=1.0) as w:
        for i in range(5):
            w.add_frame(np.full((4, 3), i, dtype=np.float64))
        w.add_frames(np.zeros((2, 4, 3)))
    cache = read_pc2(p)
    assert cache.frame_count == 7
    assert cache.frames[3, 2, 1] == 3.0


def test_failed_write_leaves_no_file(tmp_path):
    p = tmp_path / "d.pc2"
    with pytest.raises(ValueError, match="non-finite"):
        with PC2Writer(p, 2) as w:
            w.add_frame(np.zeros((2, 3)))
            w.add_frame(np.array([[0, 0, np.nan], [0, 0, 0]]))
    assert not p.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_shapes_and_files(tmp_path):
    with pytest.raises(ValueError, match="shape"):
        write_pc2(tmp_path / "e.pc2", np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"\(k, 4, 3\)"):
        with PC2Writer(tmp_path / "f.pc2", 4) as w:
            w.add_frame(np.zeros((5, 3)))
    bad = tmp_path / "g.pc2"
    bad.write_bytes(b"NOTACACHE___" + bytes(20))
    with pytest.raises(ValueError, match="POINTCACHE2"):
        read_pc2(bad)
    trunc = tmp_path / "h.pc2"
    write_pc2(trunc, np.zeros((2, 3, 3)))
    trunc.write_bytes(trunc.read_bytes()[:-4])
    with pytest.raises(ValueError, match="implies"):
        read_pc2(trunc)
