"""A mesh tetrahedralises alike at any size: the tet mesh of a micrometre-sized tube fills the tube
(its bounds and volume; fTetWild is not deterministic, so counts are not compared)."""
import numpy as np

from core.volume.tetra import tet_volumes, tetrahedralize


def tube(rings=9, segments=12, radius=0.5, length=4.0):
    """A closed triangulated cylinder along z (caps as fans), outward facing."""
    ang = 2 * np.pi * np.arange(segments) / segments
    z = np.linspace(-length / 2, length / 2, rings)
    ring = np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)
    v = np.vstack([np.column_stack([ring, np.full(segments, zz)]) for zz in z] + [[[0, 0, z[0]], [0, 0, z[-1]]]])
    f = []
    for r in range(rings - 1):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            f += [(a, b, b + segments), (a, b + segments, a + segments)]
    bottom, top, last = rings * segments, rings * segments + 1, (rings - 1) * segments
    for s in range(segments):
        f += [(bottom, (s + 1) % segments, s), (top, last + s, last + (s + 1) % segments)]
    return v, np.array(f)


def enclosed_volume(v, f):
    """Volume inside a closed, outward-facing triangle surface (divergence theorem)."""
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_a_tiny_copy_tetrahedralises_like_the_original():
    v, f = tube()
    tiny = tetrahedralize(v * 1e-6, f)
    np.testing.assert_allclose(np.ptp(tiny.points, axis=0) / 1e-6, np.ptp(v, axis=0), rtol=5e-3)
    volumes = tet_volumes(tiny.points, tiny.tets)
    assert np.all(volumes > 0)
    np.testing.assert_allclose(volumes.sum() / 1e-18, enclosed_volume(v, f), rtol=0.01)
