"""The one way kernels are compiled: numba nopython, cached on disk, NumPy error model.

The NumPy error model lets a division by zero give inf (caught by the loop's health
check) instead of a Python exception check on every division in the hot path.

numba's on-disk cache checks only the source file of the function it compiles, not the
files of the kernels it calls, so an edited callee could run stale. The cache therefore
lives in a folder named after a hash of the whole package's source (unless the user
set ``NUMBA_CACHE_DIR``): any change to any kernel starts a fresh cache. Caches of other
versions left unused for 30 days are removed.
"""

import os
import threading
import types
import warnings
from pathlib import Path

import numba
from numba import config, njit
from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher

from ._cachepath import cache_dir as _cache_dir


def _prune(current: str, max_age_days: float = 30.0) -> None:
    """Remove the caches of other source versions unused for ``max_age_days``."""
    import shutil
    import time

    here = Path(current)
    if not here.parent.is_dir():
        return
    limit = time.time() - max_age_days * 86400.0
    for other in here.parent.glob("numba-*"):
        try:
            if other != here and other.is_dir() and other.stat().st_mtime < limit:
                shutil.rmtree(other, ignore_errors=True)
        except OSError:
            pass


# A record with more slots is passed where a kernel was compiled for a record whose slots
# are its prefix (the plant's record with or without a flow plug-in's slots, a supervisor's
# record beyond the pressure gains): numba checks that the shared slots have the same
# offsets and reuses the code, which is what we want; it warns that this is experimental.
warnings.filterwarnings("ignore", message=r".*has been considered a subtype of Record",
                        category=numba.NumbaExperimentalFeatureWarning)

def _blas_check_without_scipy_linalg() -> None:
    """Let numba's one-time BLAS probe look for SciPy's BLAS without importing scipy.linalg.

    On its first dispatch (even a cache hit) numba imports ``numba.np.arraymath``, whose
    import-time probe ``_HAVE_BLAS = _check_blas()`` runs ``import scipy.linalg.cython_blas``:
    the whole of ``scipy.linalg`` and SciPy's array-API layer, 0.3 s of every process's
    first call, while no kernel of pneumadrive calls BLAS. Here that probe alone is
    answered by finding the extension's file (what the import would have found); the real
    ``ensure_blas`` is put back at once, so a kernel that does use BLAS (``np.dot``,
    ``np.linalg``) still imports and checks it when it is compiled. Skipped where numba's
    internals are not the ones this relies on (written against numba 0.68).
    """
    import importlib.util
    import sys

    if "numba.np.arraymath" in sys.modules:
        return
    try:
        from numba.np import linalg as _linalg

        real = _linalg.ensure_blas
        spec = importlib.util.find_spec("scipy.linalg")
    except (ImportError, AttributeError, ValueError):
        return
    folders = list(spec.submodule_search_locations or []) if spec else []
    found = any(Path(f).glob("cython_blas.*") for f in folders)
    if not found:
        return  # numba's own probe says so, the slow way

    def probe() -> None:
        return None

    _linalg.ensure_blas = probe
    try:
        import numba.np.arraymath  # noqa: F401  (its _HAVE_BLAS is now True)
    finally:
        _linalg.ensure_blas = real


_blas_check_without_scipy_linalg()

#: the suffix of a twin's name (Kernel.callee): numba names its code library after it
_TWIN = "__callee"


def _twins_as_ir() -> None:
    """Compile a twin (:class:`Kernel`, ``callee``) only as far as its callers use it:
    as LLVM IR, lightly optimised, with no machine code of its own.

    A twin is only ever linked into its callers, as IR (``_get_module_for_linking``) that
    the caller optimises and compiles with its own code; no caller calls the twin's
    machine code, and nothing else can (it has no entry point for Python). Yet numba ran
    LLVM's full optimisation on every twin's module, then finalised it into its JIT
    engine, which emits machine code, and cached that object code. Here a twin gets
    numba's cheap pass and its reference-count pruning (without them the loop ran 1.5x
    slower), not the full pass, which runs once on the caller's module with the twin
    linked in; and its library is finalised without entering the engine and cached as
    its IR (numba's "bitcode" form, loaded the same way). For the closed loop's ~50
    twins, a first run in one process went from 6.8 to 6.0 s (alternating runs).

    Two things the engine did for a twin are done for its callers: a twin's environment
    (what its dynamic exceptions need) is set where a caller links it, as numba does for
    a caller loaded from the cache; and setting it in the engine is skipped for a twin,
    which is not there. The runs are the same to the bit and the loop as fast
    (tests/test_kernels.py, tests/test_pinned.py, benchmarks/bench_wall_clock.py).
    Skipped where numba's internals are not the ones this relies on (numba 0.68).
    """
    try:
        from numba.core import codegen, cpu
        from numba.core.environment import lookup_environment

        library = codegen.CPUCodeLibrary
        optimize = library._optimize_final_module
        prune = codegen.remove_redundant_nrt_refct
        finalize = library._finalize_final_module
        serialize = library.serialize_using_object_code
        set_env = codegen.JITCPUCodegen.set_env
        executable = cpu.CPUContext.get_executable
        for name in ("_finalize_dynamic_globals", "_verify_declare_only_symbols",
                     "_get_module_for_linking", "_ensure_finalized"):
            getattr(library, name)  # what the replacements below call
        getattr(codegen.CPUCodegen, "_module_pass_manager")
    except (ImportError, AttributeError):
        return

    def is_twin(lib) -> bool:
        return lib.name.endswith(_TWIN)

    def optimize_final_module(self):
        if not is_twin(self):
            return optimize(self)
        # numba's cheap pass and its reference-count pruning, as for any library; the
        # full pass runs once, on the caller's module with the twin linked in
        cheap, builder = self._codegen._module_pass_manager(
            loop_vectorize=self._codegen._loopvect, slp_vectorize=False,
            opt=self._codegen._opt_level, cost="cheap")
        cheap.run(self._final_module, builder)
        if not config.LLVM_REFPRUNE_PASS:
            self._final_module = prune(self._final_module)

    def finalize_final_module(self):
        if not is_twin(self):
            return finalize(self)
        self._finalize_dynamic_globals()
        self._verify_declare_only_symbols()
        self._finalized = True   # and not in the engine: no machine code

    def serialize_using_object_code(self):
        if not is_twin(self):
            return serialize(self)
        self._ensure_finalized()
        return (self.name, "bitcode", self._final_module.as_bitcode())

    def set_env_if_there(self, env_name, env):
        if self._engine.is_symbol_defined(env_name):
            set_env(self, env_name, env)

    def get_executable(self, lib, fndesc, env):
        cfunc = executable(self, lib, fndesc, env)
        if not is_twin(lib):  # the environments of the twins linked in (numba's _rebuild)
            own = self.get_env_name(fndesc)
            for gv in lib._final_module.global_variables:
                if gv.name.startswith("_ZN08NumbaEnv") and gv.name != own:
                    linked = lookup_environment(gv.name)
                    if linked is not None:
                        lib.codegen.set_env(gv.name, linked)
        return cfunc

    library._optimize_final_module = optimize_final_module
    library._finalize_final_module = finalize_final_module
    library.serialize_using_object_code = serialize_using_object_code
    codegen.JITCPUCodegen.set_env = set_env_if_there
    cpu.CPUContext.get_executable = get_executable


_twins_as_ir()

if not os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = _cache_dir()
    _prune(numba.config.CACHE_DIR)


#: (module, kernel) -> what to call before this process compiles that kernel (its twin,
#: or its Python-facing version)
_AWAITED: dict = {}
# held while a wait runs: a thread that compiles an awaited kernel at the same time as the
# one waiting (the CSV writer's two threads) waits with it instead of compiling it too
_AWAIT_LOCK = threading.Lock()


def await_compiled(module: str, names, wait) -> None:
    """Before this process compiles any of the kernels ``names`` of ``module`` (called
    from Python or from another kernel), call ``wait()``, once: another process is
    compiling them into the disk cache, and waiting for it costs less than compiling
    them again."""
    for name in names:
        _AWAITED[(module, name)] = wait


def awaiting() -> bool:
    """Whether another process is compiling kernels this one will wait for."""
    return bool(_AWAITED)


def _await(key) -> None:
    with _AWAIT_LOCK:
        wait = _AWAITED.get(key)
        if wait is not None:
            wait()  # the keys stay while it runs: another thread's compile waits here too
            for other in [k for k, w in _AWAITED.items() if w is wait]:
                del _AWAITED[other]


class Kernel(CPUDispatcher):
    """A kernel's dispatcher: called from Python it compiles as numba's ``njit`` does;
    called from another kernel it compiles a twin without the entry points only Python
    needs.

    numba compiles every callee as if Python could call it: a CPython wrapper (boxing and
    unboxing its records and tuples) and a C-callable wrapper, each lowered, optimised
    and turned into machine code, then never used, since the caller links the callee's
    code and LLVM inlines it. For the closed loop's ~60 kernels that was a third of a
    first run's compile (paper-fig10 on an empty cache: 11.9 s -> 7.7 s).

    The twin (``callee``) is the same function compiled with numba's
    ``no_cpython_wrapper`` and ``no_cfunc_wrapper``. It is what a caller's type
    inference compiles and links (``get_call_template``, ``get_overload``), cached on
    disk under its own name, so that a Python call never finds a wrapper-less entry in
    the cache. The code a caller runs is the same: only the unused wrappers are gone.
    """

    _CALLEE = {"no_cpython_wrapper": True, "no_cfunc_wrapper": True}

    @property
    def callee(self) -> CPUDispatcher:
        """The twin a calling kernel compiles and links (created on first use)."""
        twin = getattr(self, "_callee", None)
        if twin is None:
            fn = self.py_func
            copy = types.FunctionType(fn.__code__, fn.__globals__, fn.__name__,
                                      fn.__defaults__, fn.__closure__)
            copy.__qualname__ = fn.__qualname__ + _TWIN
            copy.__module__, copy.__doc__ = fn.__module__, fn.__doc__
            options = dict(self.targetoptions)
            options.update(self._CALLEE)
            twin = CPUDispatcher(copy, locals=self.locals, targetoptions=options)
            if not isinstance(self._cache, NullCache):
                twin.enable_caching()
            self._callee = twin
        return twin

    def get_call_template(self, args, kws):
        if _AWAITED:
            _await((self.py_func.__module__, self.py_func.__name__))
        return self.callee.get_call_template(args, kws)

    def compile(self, sig):
        if _AWAITED:  # a Python call's compile: the cache may hold it once the wait is over
            _await((self.py_func.__module__, self.py_func.__name__))
        return super().compile(sig)

    def get_overload(self, sig):
        return self.callee.get_overload(sig)


def kernel(fn=None, *, inline: bool = False, nogil: bool = False):
    """Compile ``fn`` as a cached nopython kernel (a :class:`Kernel`).

    ``inline=True`` inlines it into its callers at numba's level, which removes the
    reference counting of the arrays it is passed: for the once-per-step functions.
    ``nogil=True`` releases the GIL while it runs, so that threads can run it at once.
    No kernel gets numba's C-callable wrapper (for ``cfunc`` pointers; nothing here uses
    one), which is compile time for nothing.
    """
    options = {"error_model": "numpy", "no_cfunc_wrapper": True}
    if inline:
        options["inline"] = "always"
    if nogil:
        options["nogil"] = True

    def build(f):
        plain = njit(**options)(f)   # numba's own option handling, then its twin class
        if config.DISABLE_JIT:
            return plain
        disp = Kernel(py_func=f, locals=plain.locals, targetoptions=plain.targetoptions)
        disp.enable_caching()
        return disp

    if fn is None:
        return build
    return build(fn)
