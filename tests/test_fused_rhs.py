"""The compiled per-frame pass agrees with the numpy path; compilation and the disk cache."""
import os
import subprocess
import sys

import numpy as np
import pytest
from datapaths import ROOT

from core import ARAPInterpolator
from core.engine import jit
from core.engine.primitives import bend, tetra_box, triangle_grid, twist

pytest.importorskip("numba")


def _pair(d):
    if d == 2:
        p, t = triangle_grid(30, 6, 6.0, 1.0)
        return p, bend(p, np.deg2rad(230)), t
    p, t = tetra_box(12, 4, 4, (4.0, 1.0, 1.0))
    p = p - [0, 0.5, 0.5]
    return p, bend(twist(p, np.deg2rad(120)), np.deg2rad(200)), t


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("stretch", ["linear", "log", "auto"])
def test_compiled_and_numpy_paths_agree(d, stretch):
    p, q, t = _pair(d)
    fast = ARAPInterpolator(p, q, t, stretch=stretch, kernel="compiled")
    slow = ARAPInterpolator(p, q, t, stretch=stretch, kernel="numpy")
    assert fast.kernel == "compiled" and slow.kernel == "numpy"
    diag = np.linalg.norm(np.ptp(np.vstack([p, q]), axis=0))
    for x in (-0.5, 0.0, 0.3, 1.0, 1.5):
        b_fast, b_slow = fast._rhs_forward(x), slow._rhs_forward(x)
        assert np.abs(b_fast - b_slow).max() <= 1e-12 * np.abs(b_slow).max()
        assert np.abs(fast(x) - slow(x)).max() <= 1e-12 * diag


@pytest.mark.parametrize("d", [2, 3])
def test_right_hand_side_from_given_factors_agrees(d):
    p, q, t = _pair(d)
    m = ARAPInterpolator(p, q, t, kernel="compiled")
    rot, st = m._fwd.rotations_at(0.7), m._fwd.stretches_at(0.7)
    a = m._fwd_energy.rhs_from_factors(rot, st, compiled=True)
    b = m._fwd_energy.rhs_from_factors(rot, st, compiled=False)
    assert np.abs(a - b).max() <= 1e-12 * np.abs(b).max()
    assert np.abs(a - m._rhs_forward(0.7)).max() <= 1e-12 * np.abs(b).max()


def test_symmetric_morph_uses_the_compiled_pass_for_both_directions():
    p, q, t = _pair(2)
    a = ARAPInterpolator(p, q, t, symmetric=True, kernel="compiled")(0.4)
    b = ARAPInterpolator(p, q, t, symmetric=True, kernel="numpy")(0.4)
    assert np.abs(a - b).max() < 1e-12 * np.abs(b).max()


def test_without_numba_auto_falls_back_and_compiled_is_refused(monkeypatch):
    monkeypatch.setattr(jit, "available", lambda: False)
    p, q, t = _pair(2)
    assert ARAPInterpolator(p, q, t).kernel == "numpy"
    with pytest.raises(ValueError, match="needs numba"):
        ARAPInterpolator(p, q, t, kernel="compiled")
    with pytest.raises(ValueError, match="kernel must be one of"):
        ARAPInterpolator(p, q, t, kernel="cuda")


def test_auto_compiles_for_large_meshes_or_with_a_disk_cache(monkeypatch, tmp_path):
    p, q, t = _pair(2)
    assert ARAPInterpolator(p, q, t, rotation="svd", kernel="compiled").kernel == "numpy"  # polar only
    monkeypatch.setattr(jit, "COMPILE_THRESHOLD", 10**9)
    assert ARAPInterpolator(p, q, t).kernel == "numpy"
    monkeypatch.setattr(jit, "_cache_dir", str(tmp_path))  # kernels first imported here cache there
    assert ARAPInterpolator(p, q, t).kernel == "compiled"
    monkeypatch.setattr(jit, "cache_enabled", lambda: False)
    monkeypatch.setattr(jit, "COMPILE_THRESHOLD", len(t))
    assert ARAPInterpolator(p, q, t).kernel == "compiled"


def test_kernels_are_cached_only_in_the_configured_folder(tmp_path):
    """A fresh process: no cache files without a folder, machine code in the folder with one."""
    code = (
        "import sys, numpy as np; sys.path.insert(0, {root!r})\n"
        "from core.engine import jit\n"
        "from core import ARAPInterpolator\n"
        "from core.engine.primitives import triangle_grid\n"
        "{configure}\n"
        "p, t = triangle_grid(4, 3)\n"
        "ARAPInterpolator(p, p * [2.0, 1.0], t, kernel='compiled')(0.5)\n"
    )
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    cache = tmp_path / "kernels"
    subprocess.run([sys.executable, "-c", code.format(root=str(ROOT), configure="")], check=True, env=env)
    assert not cache.exists()
    configure = f"jit.configure({str(cache)!r})"
    subprocess.run([sys.executable, "-c", code.format(root=str(ROOT), configure=configure)], check=True, env=env)
    assert any(f.suffix == ".nbi" for f in cache.rglob("*"))
    assert not any(f.suffix == ".nbi" for f in (ROOT / "core" / "engine").rglob("*"))


def test_an_unwritable_cache_folder_is_a_clear_error(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises((ValueError, OSError)):
        jit.configure(f / "sub")


@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
def test_frames_match_single_frames_overlapped_or_in_blocks(kernel):
    """Compiled: frames overlapped with the next right-hand side; numpy: blocks of any width."""
    p, q, t = _pair(3)
    m = ARAPInterpolator(p, q, t, kernel=kernel)
    ts = np.linspace(-0.2, 1.2, 23)
    loop = np.array([m(x) for x in ts])
    first = m.frames(ts)
    assert 1 <= m._block_frames <= max(1, m._system.block_columns // 3)
    diag = np.linalg.norm(np.ptp(np.vstack([p, q]), axis=0))
    assert np.abs(first - loop).max() < 1e-12 * diag
    for width in (1, 5):
        m._block_frames = width
        assert np.abs(m.frames(ts) - loop).max() < 1e-12 * diag
    head = m.frames(ts, rows=7)
    assert head.shape == (len(ts), 7, 3) and np.abs(head - loop[:, :7]).max() < 1e-12 * diag
    with pytest.raises(ValueError, match="rows must be between 1 and"):
        m.frames(ts, rows=len(p) + 1)


@pytest.mark.parametrize("d", [2, 3])
def test_flipped_input_simplices_agree_on_the_log_path(d):
    """An indefinite S (flipped target simplex) keeps the linear path for its negative eigenvalue."""
    p, q, t = _pair(d)
    q = q.copy()
    q[t[0, 0]] += 3.0 * (q[t[0, 1]] - q[t[0, 0]])  # pushes vertex 0 of simplex 0 through it
    fast = ARAPInterpolator(p, q, t, stretch="log", kernel="compiled", allow_flipped=True)
    slow = ARAPInterpolator(p, q, t, stretch="log", kernel="numpy", allow_flipped=True)
    assert len(fast.flipped_input) > 0
    assert np.any(np.linalg.eigvalsh(fast._fwd.stretch)[fast.flipped_input] < 0)
    for x in (-0.5, 0.5, 1.5):
        b_fast, b_slow = fast._rhs_forward(x), slow._rhs_forward(x)
        assert np.all(np.isfinite(b_fast))
        assert np.abs(b_fast - b_slow).max() <= 1e-12 * np.abs(b_slow).max()
