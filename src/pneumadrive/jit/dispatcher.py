"""The one way kernels are compiled: numba nopython, cached on disk, NumPy error model.

The NumPy error model lets a division by zero give inf (caught by the loop's health
check) instead of a Python exception check on every division in the hot path.

The cache lives in pneumadrive's own folder (:mod:`pneumadrive.jit.cache`), named after
a hash of the whole package's source: numba's cache checks only the source file of the
function it compiles, not the files of the kernels it calls, so an edited callee could
otherwise run stale. Only pneumadrive's kernels go there; numba's configuration is left
as it is for every other library. What this needs of numba's internals is in
:mod:`pneumadrive.jit.door`; with the door shut, a kernel is numba's plain
``njit(cache=True)``.
"""

from __future__ import annotations

import threading
import types
import warnings

import numba
from numba import config, njit

from pneumadrive.jit import door

# A record with more slots is passed where a kernel was compiled for a record whose slots
# are its prefix (the plant's record with or without a flow plug-in's slots, a supervisor's
# record beyond the pressure gains): numba checks that the shared slots have the same
# offsets and reuses the code, which is what we want; it warns that this is experimental.
warnings.filterwarnings("ignore", message=r".*has been considered a subtype of Record",
                        category=numba.NumbaExperimentalFeatureWarning)

door.probe_blas_quietly()

#: the suffix of a twin's name (Kernel.callee): numba names its cache files after it
_TWIN = "__callee"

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


if door.OPEN:
    from numba.core.registry import CPUDispatcher

    class Kernel(CPUDispatcher):
        """A kernel's dispatcher: called from Python it compiles as numba's ``njit``
        does; called from another kernel it compiles a twin without the entry points
        only Python needs.

        numba compiles every callee as if Python could call it: a CPython wrapper
        (boxing and unboxing its records and tuples) and a C-callable wrapper, each
        lowered, optimised and turned into machine code, then never used, since the
        caller links the callee's code and LLVM inlines it. For the closed loop's ~60
        kernels that was a third of a first run's compile.

        The twin (``callee``) is the same function compiled with numba's
        ``no_cpython_wrapper`` and ``no_cfunc_wrapper``. It is what a caller's type
        inference compiles and links (``get_call_template``, ``get_overload``), cached
        on disk under its own name, so that a Python call never finds a wrapper-less
        entry in the cache. The code a caller runs is the same: only the unused
        wrappers are gone.
        """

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
                options.update(door.CALLEE_OPTIONS)
                twin = CPUDispatcher(copy, locals=self.locals, targetoptions=options)
                if self._cached:
                    twin._cache = door.cache_of(twin)
                self._callee = twin
            return twin

        _cached = False

        def enable_caching(self):
            """Cache in pneumadrive's folder (numba's own setting is left alone)."""
            self._cache = door.cache_of(self)
            self._cached = True

        def get_call_template(self, args, kws):
            if _AWAITED:
                _await((self.py_func.__module__, self.py_func.__name__))
            return self.callee.get_call_template(args, kws)

        def compile(self, sig):
            if _AWAITED:  # a Python call's compile: the cache may hold it after the wait
                _await((self.py_func.__module__, self.py_func.__name__))
            return super().compile(sig)

        def get_overload(self, sig):
            return self.callee.get_overload(sig)
else:
    Kernel = None


def kernel(fn=None, *, inline: bool = False, nogil: bool = False):
    """Compile ``fn`` as a cached nopython kernel (a :class:`Kernel` with numba's
    internals, numba's own dispatcher without: :mod:`pneumadrive.jit.door`).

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
        if config.DISABLE_JIT or not door.OPEN:
            return njit(cache=not config.DISABLE_JIT, **options)(f)
        plain = njit(**options)(f)   # numba's own option handling, then its twin class
        disp = Kernel(py_func=f, locals=plain.locals, targetoptions=plain.targetoptions)
        disp.enable_caching()
        return disp

    if fn is None:
        return build
    return build(fn)
