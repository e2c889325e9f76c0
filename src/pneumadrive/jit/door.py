"""The one door to numba's internals: everything of pneumadrive that uses a name numba
does not document as public stands here, and nowhere else.

Behind the door, for pneumadrive's own kernels only (nothing process-global is changed,
so no other library's numba behaves differently once pneumadrive is imported):

- :class:`PackageCache`, a numba cache whose files go to pneumadrive's cache folder
  (:func:`pneumadrive.jit.cache.cache_dir`, named after a hash of the package's source:
  numba checks only a kernel's own file, not its callees', so an edited callee could run
  stale from numba's default folders). numba's ``NUMBA_CACHE_DIR`` and the folders other
  libraries' kernels use are left as they are.
- :data:`CALLEE_OPTIONS`, the target options that compile a kernel without the CPython and
  C wrappers only a call from Python needs (see :class:`pneumadrive.jit.dispatcher.Kernel`).
- :func:`probe_blas_quietly`, which answers numba's one-time BLAS probe without importing
  ``scipy.linalg`` (0.3 s of each process's first kernel call); numba's own
  ``ensure_blas`` is back in place before the function returns.

The door is open only on the numba versions these were written and tested against
(:data:`TESTED`); elsewhere, or with ``PNEUMADRIVE_NUMBA_DOOR=off`` in the environment,
it stays shut, says so in one line of the ``pneumadrive`` logger, and every kernel is
numba's plain ``njit(cache=True)``: the same results, a slower first run, and numba's
own cache folders. CI runs the quick test tier both ways.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

import numba

#: the numba minor versions the door was written and tested against
TESTED = ((0, 68),)

#: the environment variable that shuts the door
SWITCH = "PNEUMADRIVE_NUMBA_DOOR"

_log = logging.getLogger("pneumadrive")


def _version() -> tuple[int, int]:
    try:
        major, minor = numba.__version__.split(".")[:2]
        return int(major), int(minor)
    except ValueError:
        return (0, 0)


def _why_shut() -> str | None:
    """Why the door is shut (None: it is open)."""
    if os.environ.get(SWITCH, "").strip().lower() in ("off", "0", "no", "false"):
        return f"{SWITCH}={os.environ[SWITCH]}"
    if _version() not in TESTED:
        tested = ", ".join(f"{a}.{b}" for a, b in TESTED)
        return f"numba {numba.__version__} is not a version it was tested on ({tested})"
    try:
        from numba.core import caching  # noqa: F401
        from numba.core.caching import (CompileResultCacheImpl,  # noqa: F401
                                        FunctionCache, UserProvidedCacheLocator)
        from numba.core.registry import CPUDispatcher  # noqa: F401
    except ImportError as e:  # pragma: no cover - a tested version has them
        return f"numba lacks {e.name}"
    return None


_SHUT = _why_shut()
#: whether pneumadrive's kernels use numba's internals (see the module's docstring)
OPEN = _SHUT is None
if not OPEN:
    _log.info("pneumadrive: numba's internals not used (%s): plain numba kernels, "
              "a slower first run", _SHUT)

#: a kernel compiled for other kernels only: no CPython wrapper, no C wrapper
CALLEE_OPTIONS = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}


if OPEN:
    from numba.core.caching import (CompileResultCacheImpl, FunctionCache,
                                    UserProvidedCacheLocator)

    class _PackageLocator(UserProvidedCacheLocator):
        """numba's locator for a user-given folder, with pneumadrive's folder instead
        of ``numba.config.CACHE_DIR``."""

        def __init__(self, py_func, py_file):
            from .cache import cache_dir

            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = os.path.join(cache_dir(), self.get_suitable_cache_subpath(py_file))

        @classmethod
        def from_function(cls, py_func, py_file):
            # the folder is always set: skip numba's check of config.CACHE_DIR
            return super(UserProvidedCacheLocator, cls).from_function(py_func, py_file)

    class _PackageCacheImpl(CompileResultCacheImpl):
        _locator_classes = [_PackageLocator]

    class PackageCache(FunctionCache):
        """A kernel's cache in pneumadrive's cache folder."""

        _impl_class = _PackageCacheImpl

else:
    PackageCache = None


def cache_of(dispatcher):
    """The cache ``dispatcher`` uses, in pneumadrive's folder (call with the door open)."""
    return PackageCache(dispatcher.py_func)


def probe_blas_quietly() -> None:
    """Let numba's one-time BLAS probe look for SciPy's BLAS without importing
    ``scipy.linalg``.

    On its first dispatch (even a cache hit) numba imports ``numba.np.arraymath``, whose
    import-time probe ``_HAVE_BLAS = _check_blas()`` runs ``import
    scipy.linalg.cython_blas``: the whole of ``scipy.linalg`` and SciPy's array-API layer,
    0.3 s of every process's first call, while no kernel of pneumadrive calls BLAS. Here
    that probe alone is answered by finding the extension's file (what the import would
    have found); numba's ``ensure_blas`` is put back before this returns, so a kernel that
    does use BLAS (``np.dot``, ``np.linalg``) still imports and checks it when compiled.
    """
    import importlib.util
    import sys

    if not OPEN or "numba.np.arraymath" in sys.modules:
        return
    try:
        from numba.np import linalg as _linalg

        real = _linalg.ensure_blas
        spec = importlib.util.find_spec("scipy.linalg")
    except (ImportError, AttributeError, ValueError):
        return
    folders = list(spec.submodule_search_locations or []) if spec else []
    if not any(any(Path(f).glob("cython_blas.*")) for f in folders):
        return  # numba's own probe says so, the slow way

    def probe() -> None:
        return None

    _linalg.ensure_blas = probe
    try:
        import numba.np.arraymath  # noqa: F401  (its _HAVE_BLAS is now True)
    finally:
        _linalg.ensure_blas = real
