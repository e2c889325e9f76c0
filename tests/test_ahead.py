"""A first run's compile shared with a forked copy (pneumadrive.engine.ahead): the copy compiles
the integrator and the CSV writer, the command compiles the rest and loads those, the
files are those of a warm run; a copy that fails or is not needed costs no wait."""

import json
import os
import subprocess
import sys
import threading
import time

import pytest

from pneumadrive.engine import ahead as _ahead
from pneumadrive.engine.ahead import Ahead

pytestmark = pytest.mark.subprocess

FORKS = hasattr(os, "fork") and sys.platform.startswith("linux")

# a `pneumadrive run` that prints, last, the kernels numba compiled in its own process
# (not in the copy: it inherits the listener, but its list dies with it)
WATCHED = """
import os, sys
from numba.core import event
me, names = os.getpid(), []
class Seen(event.Listener):
    def on_start(self, e):
        if os.getpid() == me:
            names.append(e.data['dispatcher'].py_func.__qualname__)
    def on_end(self, e):
        pass
event.register('numba:compile', Seen())
from pneumadrive.cli.commands import main
sys.argv = ['pneumadrive'] + sys.argv[1:]
status = main()
print('compiled:', *names)
sys.exit(status)
"""


def _env(tmp_path, **extra):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",
                                                             "PNEUMADRIVE_AHEAD")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    env.update(extra)
    return env


def _run(tmp_path, out, **extra):
    done = subprocess.run([sys.executable, "-c", WATCHED, "run", "paper-fig10", "--out",
                           str(tmp_path / out)], env=_env(tmp_path, **extra),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    line = [x for x in done.stdout.splitlines() if x.startswith('compiled:')][-1]
    return done.stderr, line.split()[1:]


def _same_files(a, b):
    for name in ("metrics.json", "timeseries.csv", "events.csv"):
        x, y = a / name, b / name
        if name == "metrics.json":
            assert json.loads(x.read_text()) == json.loads(y.read_text())
        else:
            assert x.read_bytes() == y.read_bytes(), name
    assert (a / "figure.png").stat().st_size > 10_000


@pytest.mark.skipif(not FORKS, reason="the copy is forked on Linux only")
@pytest.mark.slow
def test_a_first_run_leaves_the_integrator_and_the_csv_writer_to_its_copy(tmp_path):
    """On an empty cache the command compiles the closed loop but not the integrator's
    kernels nor the CSV writer (the copy did, and the command loaded them), says so, and
    writes what a warm run writes."""
    err, compiled = _run(tmp_path, "first", PNEUMADRIVE_AHEAD="fork")
    assert "its integrator in a second process" in err
    assert "run_closed_loop" in compiled
    for name in ("rk4_step__callee", "_advance_with_events__callee", "_format_rows"):
        assert name not in compiled, name
    err, compiled = _run(tmp_path, "again")
    assert "compiling" not in err and compiled == []
    _same_files(tmp_path / "first", tmp_path / "again")


@pytest.mark.slow
def test_without_the_copy_the_command_compiles_everything_and_writes_the_same(tmp_path):
    """Without PNEUMADRIVE_AHEAD=fork (the default) one process compiles all; the same
    files."""
    err, compiled = _run(tmp_path, "alone")
    assert "second process" not in err
    assert {"rk4_step__callee", "_advance_with_events__callee", "_format_rows",
            "run_closed_loop"} <= set(compiled)
    _run(tmp_path, "again")
    _same_files(tmp_path / "alone", tmp_path / "again")


def _with_copy(life) -> tuple[Ahead, int]:
    """An Ahead whose copy is a forked child that runs ``life()`` and exits with what it
    returns."""
    ahead = Ahead()
    pid = os.fork()
    if pid == 0:
        os._exit(life())
    ahead._pid = pid
    return ahead, pid


@pytest.mark.skipif(not FORKS, reason="fork")
def test_a_copy_that_ends_without_its_marker_ends_the_wait(tmp_path):
    ahead, _ = _with_copy(lambda: 3)
    t0 = time.monotonic()
    ahead._wait_for(tmp_path / "never-written")
    assert time.monotonic() - t0 < 10.0  # not the 60 s limit
    assert ahead._status is not None and os.WEXITSTATUS(ahead._status) == 3
    ahead.close()


@pytest.mark.skipif(not FORKS, reason="fork")
def test_closing_ends_a_copy_still_compiling_and_reaps_it(tmp_path):
    ahead, pid = _with_copy(lambda: time.sleep(60) or 0)
    t0 = time.monotonic()
    ahead.close()
    assert time.monotonic() - t0 < 10.0
    with pytest.raises(ChildProcessError):  # reaped: no zombie left
        os.waitpid(pid, os.WNOHANG)


def test_no_fork_from_a_process_with_a_second_thread():
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        assert not _ahead._can_fork()
    finally:
        stop.set()
        other.join()


@pytest.mark.slow
def test_the_small_kernels_compile_once_into_the_cache(tmp_path):
    """With an empty cache folder, compile_small_kernels writes the CSV writer's entry;
    with it there, it does not even import numba."""
    code = ("import sys; from pneumadrive.engine.ahead import compile_small_kernels as c; c(); "
            "print('numba' in sys.modules)")

    def python():
        return subprocess.run([sys.executable, "-c", code], env=_env(tmp_path),
                              capture_output=True, text=True, timeout=300,
                              check=True).stdout.split()

    first, again = python(), python()
    names = {p.name.split("-")[0] for p in (tmp_path / "cache").glob("**/*.nbi")}
    assert "csvformat._format_rows" in names
    assert first == ["True"] and again == ["False"]
