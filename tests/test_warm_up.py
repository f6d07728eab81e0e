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
