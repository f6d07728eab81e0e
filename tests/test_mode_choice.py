"""Auto mode (core/volume/mode_choice.py): Volume for closed surfaces, Surface for open ones and where
the tet mesh misses parts of the surface, with the reason; Volume mode on an open sheet is a clear
ValueError, never fTetWild's RuntimeError."""
import numpy as np
import pytest

from core import VolumeMorph
from core.engine.primitives import triangle_grid
from core.volume.mode_choice import (
    MAX_HOLE_FRACTION,
    MAX_OUTSIDE_FRACTION,
    VolumeUnsuitable,
    first_choice,
    hole_fraction,
    outside_reason,
)


def box_surface(center, size, n):
    """A closed, outward-oriented box surface with an n x n vertex grid on each side."""
    g = np.linspace(-0.5, 0.5, n)
    u, v = np.meshgrid(g, g, indexing="ij")
    idx = np.arange(n * n).reshape(n, n)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    tris = np.vstack([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    V, F = [], []
    for axis in range(3):
        a, b = [k for k in range(3) if k != axis]
        for sign in (-1.0, 1.0):
            P = np.zeros((n * n, 3))
            P[:, axis], P[:, a], P[:, b] = 0.5 * sign, u.ravel(), v.ravel()
            # (a, b, axis) is a right-handed frame for axis 0 and 2, left-handed for axis 1
            outward = (sign > 0) == (axis != 1)
            F.append((tris if outward else tris[:, ::-1]) + sum(len(x) for x in V))
            V.append(P * size + center)
    V, F = np.vstack(V), np.vstack(F)
    uniq, inv = np.unique(np.round(V, 9), axis=0, return_inverse=True)
    return uniq, inv.ravel()[F]


def open_tube(rings=6, segments=12, radius=0.5, length=4.0):
    """A tube along z without caps: two boundary loops of radius r, caps r / (2 length) of its area."""
    ang = 2 * np.pi * np.arange(segments) / segments
    V = np.array([(radius * np.cos(a), radius * np.sin(a), z) for z in np.linspace(0, length, rings) for a in ang])
    F = []
    for r in range(rings - 1):
        for k in range(segments):
            a, b = r * segments + k, r * segments + (k + 1) % segments
            F += [(a, b, b + segments), (a, b + segments, a + segments)]
    return V, np.array(F)


def sheet():
    g, f = triangle_grid(10, 10)
    return np.column_stack([g, np.zeros(len(g))]), f


def test_auto_uses_surface_mode_for_an_open_sheet():
    V, F = sheet()
    T = V + np.outer(V[:, 0] ** 2, [0.0, 0.0, 0.5])  # bend the sheet up
    m = VolumeMorph(V, T, F, mode="auto")
    assert m.mode == "surface" and m.report.mode == "surface" and m.tetmesh is None
    assert m.mode_choice.mode == "surface"
    assert m.mode_choice.line() == ("Auto mode used Surface mode: the surface is open (36 boundary edges; closing "
                                    "it would take 100% of its area), so it has no interior to tetrahedralise")
    np.testing.assert_allclose(m(0.0), V, atol=1e-12)
    np.testing.assert_allclose(m(1.0), T, atol=1e-12)
    # Surface mode tetrahedralises nothing: its warnings do not talk about the tetrahedraliser
    assert m.report.warnings == ["open surface: 36 boundary edges"]
    assert not any("tetrahedralis" in w for w in VolumeMorph(V, T, F, mode="surface").report.warnings)


def test_volume_mode_on_an_open_sheet_is_a_clear_value_error():
    V, F = sheet()
    with pytest.raises(VolumeUnsuitable, match=r"found no interior: .*use Surface or Auto mode"):
        VolumeMorph(V, V * 1.1, F, mode="volume")
    assert issubclass(VolumeUnsuitable, ValueError)


def test_auto_uses_volume_mode_for_a_closed_surface():
    V, F = box_surface(np.zeros(3), np.ones(3), 5)
    T = V * [1.0, 1.0, 1.5]
    m = VolumeMorph(V, T, F, mode="auto", edge_length=0.2)
    assert m.mode == "volume" and m.tetmesh is not None and m.mode_choice.mode == "volume"
    assert m.mode_choice.line() == "Auto mode used Volume mode: the surface is closed"
    assert m.edge_length == 0.2  # the tet edge length is used when Volume mode is chosen
    np.testing.assert_allclose(m(1.0), T, atol=1e-9)


def test_auto_uses_volume_mode_for_a_tube_with_open_ends():
    """Small holes (a tube's open ends) are closed by fTetWild: Volume mode, and the reason says so."""
    V, F = open_tube()
    caps = 2 * np.pi * 0.5**2 * np.sin(2 * np.pi / 12) * 12 / (2 * np.pi)  # two 12-gons of radius 0.5
    side = 12 * 5 * 0.5 * 2 * np.sin(np.pi / 12) * 0.8  # 12 x 5 flat quads
    assert hole_fraction(V, F) == pytest.approx(caps / side, rel=1e-9)
    m = VolumeMorph(V, V * [1.0, 1.0, 1.3], F, mode="auto", edge_length=0.1)
    assert m.mode == "volume"
    assert m.mode_choice.reason.startswith("the surface is closed but for small holes (24 boundary edges, ")
    np.testing.assert_allclose(m(1.0), V * [1.0, 1.0, 1.3], atol=1e-9)


def test_auto_falls_back_when_the_tet_mesh_misses_a_thin_part():
    """A box with a detached plate thinner than fTetWild's envelope: the plate gets no tets, its
    vertices hang far outside the tet mesh, so Auto mode morphs the surface instead."""
    V1, F1 = box_surface(np.zeros(3), np.ones(3), 5)
    V2, F2 = box_surface(np.array([1.5, 0.0, 0.0]), np.array([2.0, 0.6, 0.002]), 8)
    V, F = np.vstack([V1, V2]), np.vstack([F1, F2 + len(V1)])
    T = V * [1.0, 1.0, 1.2]
    m = VolumeMorph(V, T, F, mode="auto", edge_length=0.1)
    assert m.mode == "surface" and m.tetmesh is None and m.edge_length is None
    assert "surface vertices far outside its tet mesh" in m.mode_choice.reason
    assert not any("outside the tet mesh" in w for w in m.report.warnings)  # Volume's warnings are gone
    np.testing.assert_allclose(m(1.0), T, atol=1e-12)


def test_explicit_volume_mode_warns_in_ui_terms_when_the_tet_mesh_misses_a_part():
    V1, F1 = box_surface(np.zeros(3), np.ones(3), 6)
    V2, F2 = box_surface(np.array([1.5, 0.0, 0.0]), np.array([2.0, 0.6, 0.002]), 4)  # < half the vertices
    V, F = np.vstack([V1, V2]), np.vstack([F1, F2 + len(V1)])
    m = VolumeMorph(V, V * [1.0, 1.0, 1.2], F, mode="volume", edge_length=0.1)
    outside = [w for w in m.report.warnings if "far outside the tet mesh" in w]
    assert len(outside) == 1 and outside[0].endswith("Surface mode avoids this")
    assert not any("mode=" in w or "envelope" in w for w in m.report.warnings)


def test_mode_choice_survives_save_and_load(tmp_path):
    V, F = sheet()
    m = VolumeMorph(V, V * [1.0, 1.0, 1.0] + [0.0, 0.0, 0.2], F, mode="auto")
    m.save(tmp_path / "m.npz")
    back = VolumeMorph.load(tmp_path / "m.npz")
    assert back.mode == "surface" and back.mode_choice == m.mode_choice
    np.testing.assert_allclose(back(0.5), m(0.5), atol=1e-12)
    explicit = VolumeMorph(V, V, F, mode="surface")
    explicit.save(tmp_path / "e.npz")
    assert VolumeMorph.load(tmp_path / "e.npz").mode_choice is None


def test_first_choice_and_outside_reason():
    closed = {"boundary_edges": 0, "nonmanifold_edges": 0}
    assert first_choice(closed, 0.0, True).mode == "volume"
    no_tetwild = first_choice(closed, 0.0, False, "no module named pytetwild")
    assert no_tetwild.mode == "surface" and "not available here (no module named pytetwild)" in no_tetwild.reason
    holes = {"boundary_edges": 8, "nonmanifold_edges": 0}
    assert first_choice(holes, MAX_HOLE_FRACTION, True).mode == "volume"
    assert first_choice(holes, 1.01 * MAX_HOLE_FRACTION, True).mode == "surface"
    assert hole_fraction(*box_surface(np.zeros(3), np.ones(3), 3)) == 0.0
    n = 10_000
    assert outside_reason(int(MAX_OUTSIDE_FRACTION * n), n) is None
    assert "101 of 10000" in outside_reason(int(MAX_OUTSIDE_FRACTION * n) + 1, n)
