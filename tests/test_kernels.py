"""The kernels' dispatcher (pneumadrive.jit.dispatcher.Kernel): a kernel called by a kernel is
compiled without the entry points only Python needs, and that never reaches Python."""

import inspect
import os
import subprocess
import sys
import textwrap

import pytest

import numpy as np

from pneumadrive.jit import door
from pneumadrive.jit.dispatcher import Kernel, await_compiled, kernel

# the twin dispatcher is behind numba's door; with it shut (CI's second leg) kernels are
# numba's own and these tests have nothing to test
pytestmark = pytest.mark.skipif(not door.OPEN, reason="the numba door is shut")


@kernel
def _inner(a, b):
    return a * b + 1.0


@kernel
def _outer(x):
    return _inner(x, 2.0) - 1.0


def _has_python_entry(cres) -> bool:
    return cres.library.get_pointer_to_function(cres.fndesc.llvm_cpython_wrapper_name) != 0


def test_a_kernel_called_by_a_kernel_compiles_its_twin_without_the_python_wrapper():
    assert isinstance(_inner, Kernel) and isinstance(_outer, Kernel)
    # the same two kernels without a disk cache, so that this process compiles them
    # (from a warm cache the caller is loaded whole and no twin is compiled)
    inner = _uncached(_inner.py_func)

    def outer_fn(x):
        return inner(x, 2.0) - 1.0

    outer = _uncached(outer_fn)
    assert outer(3.0) == 6.0
    assert inner.signatures == []           # Python has not called it: only its twin ran
    (twin,) = inner.callee.overloads.values()
    assert not _has_python_entry(twin)
    (compiled,) = outer.overloads.values()
    assert _has_python_entry(compiled)
    # called from Python, it compiles its own entry point, and computes the same
    assert inner(3.0, 2.0) == 7.0
    (own,) = inner.overloads.values()
    assert _has_python_entry(own)
    assert _outer(3.0) == 6.0 and _inner(3.0, 2.0) == 7.0   # the cached ones agree


# the two kernels above, as a module of their own for other processes
MODULE = "from pneumadrive.jit.dispatcher import kernel\n\n\n" + "\n\n".join(
    inspect.getsource(f.py_func) for f in (_inner, _outer))


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_twin_cached_on_disk_is_never_what_a_python_call_loads(tmp_path):
    """A process that compiled only the twin leaves it in the cache; the next process's
    Python call of the same function and signature compiles its own entry point (if it
    loaded the twin's, the call would jump to address 0)."""
    (tmp_path / "twinmod.py").write_text(MODULE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))

    def python(code: str) -> str:
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()

    assert python("import twinmod; print(twinmod._outer(3.0))") == "6.0"
    assert any("_inner__callee" in p.name for p in (tmp_path / "cache").rglob("*.nbi"))
    code = ("import twinmod as m; print(m._inner(3.0, 2.0), m._outer(3.0), "
            "sum(m._inner.stats.cache_hits.values()), "
            "sum(m._outer.stats.cache_hits.values()))")
    assert python(code).split() == ["7.0", "6.0", "0", "1"]  # compiled; loaded from disk


RAISING = """
import numpy as np
from pneumadrive.jit.dispatcher import kernel


@kernel
def checked(x):
    if x > 1.0:
        raise ValueError("too large:", x)  # a dynamic exception: it needs its environment
    a = np.empty(int(x * 3) + 1)
    a[:] = x
    return a.sum()


@kernel
def twice(x):
    return checked(x) * 2.0


@kernel
def thrice(x):
    return checked(x) * 3.0
"""


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_twins_callers_raise_its_errors_compiled_or_loaded_from_the_cache(tmp_path):
    """A caller compiled with a twin, in this process or against the twin loaded from the
    cache in the next, computes what it should and raises the twin's dynamic exception
    (which needs the twin's environment where the caller runs)."""
    (tmp_path / "raising.py").write_text(RAISING)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))

    def python(code: str) -> list[str]:
        done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=env,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stdout.split("\n")[:-1]

    first = python("""
        import numba, raising as m
        m.checked.callee.compile((numba.float64,))
        print(m.twice(0.5))
        try:
            m.twice(2.5)
        except ValueError as e:
            print(e.args)
    """)
    assert first == ["2.0", "('too large:', 2.5)"]
    again = python("""
        import raising as m
        print(m.thrice(0.5), sum(m.checked.callee.stats.cache_hits.values()))
        try:
            m.thrice(2.5)
        except ValueError as e:
            print(e.args)
    """)
    assert again == ["3.0 1", "('too large:', 2.5)"]


def _uncached(fn) -> Kernel:
    """A Kernel with no disk cache, so that every process (and test run) compiles it."""
    return Kernel(py_func=fn, locals={}, targetoptions={"nopython": True})


def test_a_compile_waits_once_for_the_kernels_another_process_compiles():
    leaf = _uncached(lambda a: a + 1.0)
    leaf.py_func.__name__ = "leaf"

    def root(a):
        return leaf(a) * 2.0

    root = _uncached(root)
    calls = []
    await_compiled(__name__, ("leaf", "other"), lambda: calls.append(len(leaf.callee.overloads)))
    assert root(1.0) == 4.0
    assert calls == [0]                       # before the twin was compiled, not after
    assert root(np.float32(2.0)) == 6.0       # another signature: no second wait
    assert calls == [0] and len(leaf.callee.overloads) == 2


def test_python_calls_from_two_threads_both_wait_before_either_compiles():
    """A kernel called from Python, awaited: the first thread waits, and the second,
    calling it meanwhile, waits with it instead of compiling it (the CSV writer's two
    threads on a first run); nothing compiled before the wait ended, once."""
    import threading
    import time

    leaf = _uncached(lambda a: a * 3.0)
    leaf.py_func.__name__ = "threaded_leaf"
    seen = []

    def wait():
        time.sleep(0.3)  # the other process, compiling
        seen.append(len(leaf.overloads))

    await_compiled(__name__, ("threaded_leaf",), wait)
    results = []
    threads = [threading.Thread(target=lambda: results.append(leaf(2.0))) for _ in range(2)]
    for t in threads:
        t.start()
        time.sleep(0.05)
    for t in threads:
        t.join()
    assert results == [6.0, 6.0]
    assert seen == [0] and len(leaf.overloads) == 1


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_integrator_compiled_ahead_is_what_the_closed_loop_loads(tmp_path):
    """compile_plant_ahead types the integrator's kernels as run_closed_loop calls them:
    a process compiling the closed loop afterwards loads them from the cache (a hit for
    each, no miss); if the types differed, it would compile its own (a miss)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))

    def python(code: str) -> str:
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()

    ahead = ("import pneumadrive as pn; from pneumadrive.engine.loop.build import compile_plant_ahead;"
             " print(compile_plant_ahead(pn.load_scenario('paper-fig10').bench))")
    plant = python(ahead)
    loop = textwrap.dedent(f"""
        import sys
        import pneumadrive as pn
        from pneumadrive.engine.loop.build import AHEAD
        pn.run_scenario(pn.load_scenario("paper-fig10"))
        m = sys.modules["{plant}"]
        for name in AHEAD:
            s = getattr(m, name).callee.stats
            print(name, sum(s.cache_hits.values()), sum(s.cache_misses.values()))
    """)
    lines = python(loop).splitlines()
    assert lines == ["rk4_step 1 0", "_advance_with_events 1 0"]
