"""fTetWild shim (core.volume.tetwild_import) and tetrahedralisation (core.volume.tetra)."""
import os
import subprocess
import sys

import numpy as np
import pytest

from core.volume.tetra import (
    TetMesh,
    clean_tets,
    load_tetmesh,
    orient_positive,
    save_tetmesh,
    tet_volumes,
    tetrahedralize,
)
from core.volume.tetwild_import import find_wrapper_file, load_ftetwild

CUBE_V = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
CUBE_F = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
)


@pytest.fixture(scope="module")
def cube_tets():
    calls = []
    cwd = os.getcwd()
    mesh = tetrahedralize(CUBE_V, CUBE_F, edge_length=0.25, progress=lambda f, m: calls.append((f, m)))
    return mesh, calls, cwd


def test_shim_loads_wrapper_without_pyvista():
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from core.volume.tetwild_import import load_ftetwild\n"
        "m = load_ftetwild()\n"
        "assert hasattr(m, 'tetrahedralize_mesh')\n"
        "assert 'pyvista' not in sys.modules, 'pyvista was imported'\n"
        "assert 'pytetwild' not in sys.modules, 'pytetwild/__init__.py was executed'\n"
        "assert load_ftetwild() is m\n"
        "print('ok')\n" % os.getcwd()
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_wrapper_file_is_the_compiled_module():
    path = find_wrapper_file()
    assert os.path.basename(path).startswith("PyfTetWildWrapper")
    assert os.path.isfile(path)
    assert load_ftetwild().__name__ == "pytetwild.PyfTetWildWrapper"


def test_cube_tetrahedralises_positively(cube_tets):
    mesh, _, _ = cube_tets
    assert mesh.n_tets > 10 and mesh.n_points >= 8  # counts vary between runs: no exact numbers
    vol = tet_volumes(mesh.points, mesh.tets)
    assert np.all(vol > 0)
    assert abs(vol.sum() - 1.0) < 0.01
    assert mesh.points.min() > -0.01 and mesh.points.max() < 1.01
    used = np.zeros(mesh.n_points, bool)
    used[mesh.tets.ravel()] = True
    assert used.all()
    assert mesh.info["raw_tets"] >= mesh.n_tets


def test_tetrahedralize_keeps_cwd_clean_and_reports_progress(cube_tets):
    _, calls, cwd = cube_tets
    assert os.getcwd() == cwd
    assert not os.path.exists(os.path.join(cwd, "__tracked_surface.stl"))
    fractions = [f for f, _ in calls]
    assert fractions[0] == 0.0 and fractions[-1] == 1.0
    assert fractions == sorted(fractions)
    assert all(isinstance(m, str) and m for _, m in calls)


def test_save_load_roundtrip(cube_tets, tmp_path):
    mesh, _, _ = cube_tets
    path = tmp_path / "cube_tets.npz"
    save_tetmesh(path, mesh)
    back = load_tetmesh(path)
    assert isinstance(back, TetMesh)
    np.testing.assert_array_equal(back.points, mesh.points)
    np.testing.assert_array_equal(back.tets, mesh.tets)
    assert back.info["edge_length"] == pytest.approx(0.25)
    back2 = TetMesh.load(path)
    assert back2.n_tets == mesh.n_tets


def test_orient_and_clean():
    pts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [5, 5, 5],
                    [2, 0, 0]], float)
    tets = np.array([[0, 2, 1, 3],  # negative -> flipped
                     [0, 1, 2, 3],  # positive
                     [0, 1, 6, 2]])  # zero volume (0, 1, 6 collinear) -> dropped
    t2 = orient_positive(pts, tets[:2])
    assert np.all(tet_volumes(pts, t2) > 0)
    P, T, dropped = clean_tets(pts, tets)
    assert dropped == 1
    assert P.shape[0] == 4  # vertices 4, 5, 6 unused
    assert np.all(tet_volumes(P, T) > 0)


def test_tetrahedralize_rejects_bad_options():
    with pytest.raises(ValueError, match="edge_length"):
        tetrahedralize(CUBE_V, CUBE_F, edge_length=2.0)
    with pytest.raises(ValueError, match="envelope"):
        tetrahedralize(CUBE_V, CUBE_F, envelope=0.0)
    with pytest.raises(ValueError, match="non-empty"):
        tetrahedralize(np.zeros((0, 3)), CUBE_F)
