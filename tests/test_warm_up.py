"""The 2D kernels compiled ahead of the first morph: afterwards a morph of glyphs with holes,
few-crossing pieces, refits and the symmetric variant compiles nothing more."""
import subprocess
import sys

import pytest
from datapaths import ROOT

from core.engine import jit

SCRIPT = r"""
import sys, tempfile, warnings
sys.path[:0] = [{root!r}, {tests!r}]
import numba
from core.engine import jit
jit.configure(tempfile.mkdtemp())
from core.planar import warm_up
assert warm_up.needed()
warm_up.compile_kernels()
assert not warm_up.needed()

def compiled():
    return {{(name, attr): len(f.signatures) for name, mod in jit._modules.items() for attr in dir(mod)
            if isinstance(f := getattr(mod, attr), numba.core.registry.CPUDispatcher) and f.signatures}}

before = compiled()
from glyph_data import glyph_outlines
from core.planar import compatible_islands, flip_free_interpolator
warnings.simplefilter("ignore")
for a, b in (("mix", "nit"), ("Tea", "Top"), ("e", "o")):
    r = compatible_islands(glyph_outlines(a, 4), glyph_outlines(b, 4))
    flip_free_interpolator(r.source_points, r.target_points, r.triangles)
after = compiled()
print(sorted(before.items()))
print(sorted(set(after.items()) - set(before.items())))
"""


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
def test_after_the_warm_up_a_glyph_morph_compiles_nothing():
    out = subprocess.run([sys.executable, "-c", SCRIPT.format(root=str(ROOT), tests=str(ROOT / "tests"))],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    before, new = out.stdout.strip().splitlines()[-2:]
    assert "descend" in before and "min_weight_table" in before and "smooth_sweeps" in before
    assert "multifrontal_part" in before  # the symmetric variant's refactorisations
    assert new == "[]", f"compiled after the warm-up: {new}"


@pytest.mark.skipif(not jit.available(), reason="numba is not installed")
def test_a_cached_kernel_counts_only_for_the_current_kernel_source(tmp_path, monkeypatch):
    """After an update whose kernel file changed, numba compiles that kernel again: its old index
    must not count as cached (else the add-on would skip the warm-up and the first morph would
    compile, and the symmetric frames would pick the supernodal factor before it is compiled)."""
    import hashlib
    import importlib.util
    import pathlib
    import pickle

    import numba

    from core.planar import warm_up

    monkeypatch.setattr(jit, "_cache_dir", str(tmp_path))
    folder = tmp_path / "planar_0123"
    folder.mkdir()
    index = folder / "shape_refit_kernel.descend-147.py311.nbi"
    source = pathlib.Path(importlib.util.find_spec("core.planar.shape_refit_kernel").origin).read_bytes()

    def write(stamp, overloads, version=numba.__version__):
        with open(index, "wb") as f:
            pickle.dump(version, f)
            f.write(pickle.dumps((hashlib.sha256(stamp).digest(), overloads)))

    entry = {"a signature": "shape_refit_kernel.descend-147.py311.1.nbc"}
    write(source, entry)
    assert jit.cached("planar.shape_refit_kernel", "descend")
    write(b"the kernel file of an earlier version", entry)
    assert not jit.cached("planar.shape_refit_kernel", "descend")
    assert warm_up.needed()
    write(source, {})                               # an index without a compiled signature
    assert not jit.cached("planar.shape_refit_kernel", "descend")
    write(source, entry, version="0.1")            # another numba's
    assert not jit.cached("planar.shape_refit_kernel", "descend")
    index.write_bytes(b"not an index")
    assert not jit.cached("planar.shape_refit_kernel", "descend")
