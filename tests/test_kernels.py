"""The kernels' dispatcher (pneumadrive._compile.Kernel): a kernel called by a kernel is
compiled without the entry points only Python needs, and that never reaches Python."""

import os
import subprocess
import sys
import textwrap

from pneumadrive._compile import Kernel, kernel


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
    assert _outer(3.0) == 6.0
    assert _inner.signatures == []          # Python has not called it: only its twin ran
    (twin,) = _inner.callee.overloads.values()
    assert not _has_python_entry(twin)
    (outer,) = _outer.overloads.values()
    assert _has_python_entry(outer)
    # called from Python, it compiles its own entry point, and computes the same
    assert _inner(3.0, 2.0) == 7.0
    (own,) = _inner.overloads.values()
    assert _has_python_entry(own)


MODULE = '''
from pneumadrive._compile import kernel

@kernel
def inner(a, b):
    return a * b + 1.0

@kernel
def outer(x):
    return inner(x, 2.0) - 1.0
'''


def test_a_twin_cached_on_disk_is_never_what_a_python_call_loads(tmp_path):
    """A process that compiled only the twin leaves it in the cache; the next process's
    Python call of the same function and signature compiles its own entry point (if it
    loaded the twin's, the call would jump to address 0)."""
    (tmp_path / "twinmod.py").write_text(textwrap.dedent(MODULE))
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))

    def python(code: str) -> str:
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stdout.strip()

    assert python("import twinmod; print(twinmod.outer(3.0))") == "6.0"
    assert any("inner__callee" in p.name for p in (tmp_path / "cache").rglob("*.nbi"))
    code = ("import twinmod as m; print(m.inner(3.0, 2.0), m.outer(3.0), "
            "sum(m.inner.stats.cache_hits.values()), sum(m.outer.stats.cache_hits.values()))")
    assert python(code).split() == ["7.0", "6.0", "0", "1"]  # compiled; loaded from disk
