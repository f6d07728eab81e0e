"""A mesh tetrahedralises alike at any size: a micrometre-sized copy of a tube gives the tube's tet
mesh scaled (fTetWild is not deterministic, so counts and bounds are compared loosely)."""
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


def test_a_tiny_copy_tetrahedralises_like_the_original():
    v, f = tube()
    unit = tetrahedralize(v, f)
    tiny = tetrahedralize(v * 1e-6, f)
    np.testing.assert_allclose(np.ptp(tiny.points, axis=0) / 1e-6, np.ptp(v, axis=0), rtol=2e-3)
    assert 0.85 < len(tiny.tets) / len(unit.tets) < 1.15
    assert np.all(tet_volumes(tiny.points, tiny.tets) > 0)
    np.testing.assert_allclose(tet_volumes(tiny.points, tiny.tets).sum() / 1e-18,
                               tet_volumes(unit.points, unit.tets).sum(), rtol=0.02)
