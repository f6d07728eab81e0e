"""Optional compiled kernels (numba): compiled on first use, cached on disk only where told.

numba is optional: without it (or with ``kernel="numpy"``) the engine runs its vectorised
numpy path, which gives the same numbers to round-off.

Compilation happens when a kernel is first called, which ``ARAPInterpolator``'s constructor
does on a one-simplex slice: in the precompute (the add-on runs it in a worker thread), never
in the first frame. The compiled code releases the GIL (``nogil``).

Disk cache: off unless a writable folder is given, by :func:`configure` (the add-on passes its
extension user folder) or by numba's own ``NUMBA_CACHE_DIR`` environment variable. With a cache
a later process loads the machine code instead of compiling it. Call :func:`configure` before
the first morph of the process: the kernels module is set up once.
"""
import functools
import hashlib
import importlib
import importlib.util
import os
import pathlib
import pickle
import threading

__all__ = ["available", "configure", "cache_enabled", "worth_compiling", "kernels", "COMPILE_THRESHOLD", "KERNELS"]

#: Without a disk cache, compiling a kernel costs 1-3 s once per process; below this many
#: elements (simplices, faces) the numpy path is cheaper than that, so "auto" does not compile.
COMPILE_THRESHOLD = 20_000

#: the engines' `kernel` option: "auto" (compiled when worth_compiling), "compiled" or "numpy"
KERNELS = ("auto", "compiled", "numpy")

_lock = threading.Lock()
_modules = {}
_cache_dir = None


@functools.cache
def available():
    """Is numba importable here? (asked once: the engines ask it for every morph)"""
    return importlib.util.find_spec("numba") is not None


def configure(cache_dir=None):
    """Cache compiled kernels in `cache_dir` (a folder this process may write), or None: no disk cache."""
    global _cache_dir
    if cache_dir is not None:
        cache_dir = os.fspath(cache_dir)
        os.makedirs(cache_dir, exist_ok=True)
        if not os.access(cache_dir, os.W_OK):
            raise ValueError(f"compiled-kernel cache folder {cache_dir!r} is not writable")
    _cache_dir = cache_dir


def _effective_cache_dir():
    return _cache_dir or os.environ.get("NUMBA_CACHE_DIR") or None


def cached(module, function):
    """Does the disk cache hold the compiled ``function`` of the kernel ``module`` (e.g.
    "planar.shape_refit_kernel", "descend") for the module's current source, so that it loads
    without compiling?  numba's own test: an index file of this numba version whose source stamp
    (the SHA-256 of the module file) matches and which lists a compiled signature.  An index left
    by an earlier version of the add-on whose kernel file changed does not count: numba would
    compile that kernel again."""
    folder = _effective_cache_dir()
    if folder is None or not available():
        return False
    stem = module.rsplit(".", 1)[-1]
    indexes = list(pathlib.Path(folder).glob(f"*/{stem}.{function}-*.nbi"))
    if not indexes:
        return False
    import numba

    stamp = hashlib.sha256(pathlib.Path(importlib.util.find_spec(f"{_CORE}.{module}").origin).read_bytes()).digest()
    for index in indexes:
        try:
            with open(index, "rb") as f:
                if pickle.load(f) != numba.__version__:
                    continue
                source_stamp, overloads = pickle.loads(f.read())
        except (OSError, EOFError, pickle.UnpicklingError, ValueError, TypeError, AttributeError, ImportError):
            continue   # unreadable or written by another numba: numba would not use it either
        if source_stamp == stamp and overloads:
            return True
    return False


def cache_enabled():
    """Do kernels go to a disk cache (a folder was configured)?"""
    return _effective_cache_dir() is not None


def worth_compiling(size, threshold=None):
    """Should "auto" use a compiled kernel for `size` elements? Yes with a disk cache (loading
    is cheap) or from `threshold` elements (default COMPILE_THRESHOLD), if numba is installed."""
    threshold = COMPILE_THRESHOLD if threshold is None else threshold
    return available() and (cache_enabled() or size >= threshold)


_CORE = __name__.rsplit(".", 2)[0]  # the core package, whatever it is called inside the add-on


def kernels(module="engine.fused_rhs"):
    """A module of compiled kernels, named relative to core (default: the per-frame pass),
    imported once with the disk cache set up."""
    with _lock:
        if module not in _modules:
            import numba

            # numba picks the cache folder when a function is decorated: set it for the
            # decorations only, so that other numba users in the process keep theirs
            previous = numba.config.CACHE_DIR
            numba.config.CACHE_DIR = _effective_cache_dir() or ""
            try:
                _modules[module] = importlib.import_module(f"{_CORE}.{module}")
            finally:
                numba.config.CACHE_DIR = previous
        return _modules[module]
