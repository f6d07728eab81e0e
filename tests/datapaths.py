"""Paths to the bundled test data and the optional shared data.

A plain module (not conftest.py): tests import it as `from datapaths import ...`;
`from conftest import ...` is ambiguous because tests/blender has a conftest too.
"""
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
TEST_DATA = ROOT / "tests" / "data"
SHARED = ROOT.parent / "shared"
SHARED_DATA = SHARED / "data"
