"""numba's internals behind one door (pneumadrive.jit.door): importing pneumadrive and
running its kernels changes nothing of numba for another library in the process, and
with the door shut the kernels are numba's own and compute the same."""

import os
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.subprocess

FOREIGN = """
import os, sys, numba, numba.core.codegen, numba.core.cpu, numba.np.linalg
before = (numba.config.CACHE_DIR, numba.core.codegen.JITCPUCodegen.set_env,
          numba.core.cpu.CPUContext.get_executable, numba.np.linalg.ensure_blas,
          numba.core.codegen.CPUCodeLibrary._optimize_final_module)
import pneumadrive as pn
from pneumadrive.jit import door
pn.run_scenario(pn.load_scenario("paper-fig10"))   # pneumadrive's kernels ran
after = (numba.config.CACHE_DIR, numba.core.codegen.JITCPUCodegen.set_env,
         numba.core.cpu.CPUContext.get_executable, numba.np.linalg.ensure_blas,
         numba.core.codegen.CPUCodeLibrary._optimize_final_module)
print("door", door.OPEN)
print("same", all(a is b for a, b in zip(before, after)))
import foreign                       # another library's cache=True kernel, decorated now
print("value", foreign.twice(21.0))
print("index", foreign.twice._cache._cache_path)
"""


def _python(code, tmp_path, **env):
    full = {k: v for k, v in os.environ.items()
            if k not in ("NUMBA_CACHE_DIR", "PNEUMADRIVE_CACHE_DIR", "PNEUMADRIVE_NUMBA_DOOR")}
    full.update(env, PYTHONPATH=os.pathsep.join([str(tmp_path), *sys.path]))
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=full,
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    return dict(line.split(" ", 1) for line in done.stdout.splitlines())


@pytest.mark.parametrize("door_setting", ["", "off"])
def test_a_foreign_kernel_is_cached_where_numba_puts_it_and_numba_is_unchanged(
        tmp_path, door_setting):
    (tmp_path / "foreign.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2.0 * x\n")
    ours = tmp_path / "ours"
    out = _python(FOREIGN, tmp_path, PNEUMADRIVE_CACHE_DIR=str(ours),
                  XDG_CACHE_HOME=str(tmp_path / "xdg"), PNEUMADRIVE_NUMBA_DOOR=door_setting)
    assert out["door"] == str(door_setting != "off")
    assert out["same"] == "True"
    assert out["value"] == "42.0"
    # numba's own place for a kernel beside a writable source: its __pycache__
    assert out["index"] == str(tmp_path / "__pycache__")
    assert any((tmp_path / "__pycache__").glob("foreign.twice-*.nbi"))
    if door_setting != "off":
        assert any(ours.rglob("*.nbi"))                  # pneumadrive's went to its folder
        assert not any(ours.rglob("foreign.*"))


def test_with_the_door_shut_a_run_is_the_same_to_the_bit(tmp_path):
    code = """
        import hashlib, numpy as np, pneumadrive as pn
        from pneumadrive.jit import door
        e = pn.run_scenario(pn.load_scenario("paper-fig10"))
        r = e.result
        h = hashlib.sha256()
        for name in ("y", "p_P", "p_N", "u_P", "u_N"):
            h.update(np.ascontiguousarray(r[name]).tobytes())
        print("door", door.OPEN)
        print("digest", h.hexdigest())
        print("slips", e.metrics["slip_events"])
    """
    shut = _python(code, tmp_path, PNEUMADRIVE_NUMBA_DOOR="off",
                   PNEUMADRIVE_CACHE_DIR=str(tmp_path / "a"))
    open_ = _python(code, tmp_path, PNEUMADRIVE_CACHE_DIR=str(tmp_path / "b"))
    assert shut["door"] == "False" and open_["door"] == "True"
    assert shut["digest"] == open_["digest"] and shut["slips"] == open_["slips"]


def test_the_door_says_in_one_line_why_it_is_shut(tmp_path):
    code = """
        import logging
        logging.basicConfig(level=logging.INFO, format="%(message)s")
        from pneumadrive.jit import door
        print("door", door.OPEN)
    """
    full = dict(os.environ, PNEUMADRIVE_NUMBA_DOOR="off")
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=full,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "door False"
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "PNEUMADRIVE_NUMBA_DOOR=off" in lines[0]
