"""Load fTetWild's compiled Python binding without importing the ``pytetwild`` package.

Why a shim
----------
``pytetwild`` 0.3-0.4.x executes ``import pyvista`` (via ``pytetwild/__init__.py`` ->
``pytetwild/_accessor.py``) at package import.  PyVista/VTK is a large dependency that is not
installed here and not wanted inside Blender.  The actual work is done by the compiled extension
``pytetwild.PyfTetWildWrapper`` (a thin binding of fTetWild, Hu et al., "Fast Tetrahedral
Meshing in the Wild", SIGGRAPH 2020), which depends on numpy only.

This module locates the package directory with :func:`importlib.util.find_spec` (which does
*not* execute ``__init__.py`` for a top-level package), finds the ``PyfTetWildWrapper*.so`` (or
``.pyd``) file inside it, and loads that file with
:func:`importlib.util.spec_from_file_location`.  The extension is registered in ``sys.modules``
under its full dotted name ``pytetwild.PyfTetWildWrapper`` only (the parent package stays
un-imported), so a later genuine ``import pytetwild`` — if PyVista ever is installed — reuses the
already initialised extension instead of loading the shared library a second time.

The binding's signature (``PyfTetWildWrapper.pyi`` of 0.4.2)::

    tetrahedralize_mesh(vertices: float64 (n,3), faces: uint32 (m,3),
                        optimize: bool, skip_simplify: bool,
                        edge_length_r: float,      # ideal edge length / bbox diagonal
                        edge_length_abs: float,    # absolute ideal edge length, 0 = use _r
                        epsilon: float,            # envelope size / bbox diagonal
                        stop_energy: float, coarsen: bool, num_threads: int,  # 0 = all cores
                        num_opt_iter: int, loglevel: int, quiet: bool,
                        vtk_ordering: bool, disable_filtering: bool,
                        bg_vertices: float64 (k,3), bg_tets: int32 (l,4), bg_values: float64 (k,))
        -> (points float64 (N,3), tets int32 (M,4))

Caveats handled by :mod:`core.tetra`, not here: fTetWild writes ``__tracked_surface.stl`` into
the current working directory, and its tetrahedra are negatively oriented.
"""
from __future__ import annotations

import glob
import importlib.machinery
import importlib.util
import os
import sys

_MODULE_NAME = "pytetwild.PyfTetWildWrapper"
_cached = None


def find_wrapper_file() -> str:
    """Return the path of the compiled ``PyfTetWildWrapper`` extension of the installed pytetwild.

    Raises ``ImportError`` with an installation hint when pytetwild or its extension is missing.
    """
    spec = importlib.util.find_spec("pytetwild")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError(
            "pytetwild is not installed; the 3D volume mode needs it (pip install pytetwild==0.4.2)"
        )
    suffixes = importlib.machinery.EXTENSION_SUFFIXES
    for location in spec.submodule_search_locations:
        for suffix in suffixes:
            candidates = sorted(glob.glob(os.path.join(location, "PyfTetWildWrapper" + suffix)))
            if candidates:
                return candidates[0]
    raise ImportError(
        "pytetwild is installed but its compiled module PyfTetWildWrapper was not found in "
        f"{list(spec.submodule_search_locations)}"
    )


def load_ftetwild():
    """Return the compiled ``PyfTetWildWrapper`` module, loading it at most once per process.

    ``pytetwild/__init__.py`` (and with it PyVista) is never executed.
    """
    global _cached
    if _cached is not None:
        return _cached
    module = sys.modules.get(_MODULE_NAME)
    if module is None:
        path = find_wrapper_file()
        spec = importlib.util.spec_from_file_location(_MODULE_NAME, path)
        if spec is None or spec.loader is None:  # pragma: no cover - defensive
            raise ImportError(f"cannot build an import spec for {path}")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[_MODULE_NAME] = module
    if not hasattr(module, "tetrahedralize_mesh"):
        raise ImportError(f"{module!r} has no tetrahedralize_mesh; unsupported pytetwild version")
    _cached = module
    return module
