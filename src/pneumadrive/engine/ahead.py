"""A first run's compile, shared with a forked copy of this process.

On an empty cache a run compiles about 60 kernels, each of numba's Python-side work (type
inference, lowering) plus LLVM's; one interpreter does that on one core. Where the system
can fork, :class:`Ahead` forks this process once the scenario is loaded: the copy has
every module imported already and compiles at once, with the same types this process
would, into the disk cache: the rest state's friction mode
(:func:`pneumadrive.engine.loop.build.compile_rest_mode_ahead`), the integrator's kernels
(:func:`pneumadrive.engine.loop.build.compile_plant_ahead`), then the CSV writer's; then it
ends. Meanwhile this process identifies the model and compiles the sensors, the
controller and the closed loop's body; where it reaches a kernel the copy is compiling,
it waits for it (:func:`pneumadrive.jit.dispatcher.await_compiled`) and loads it from the
cache. Nothing else is shared: the copy writes only cache entries, each whole (numba
writes them to a temporary name and renames them), and marker files.

Forked only when asked, with ``PNEUMADRIVE_AHEAD=fork`` (see :func:`_can_fork` for why),
from a process with one Python thread, on Linux (macOS's system libraries are not
fork-safe), with a second core. Otherwise, or if the copy fails, this process
compiles everything itself, as it would without it: the same kernels either way.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
from pathlib import Path


#: the environment variable that turns the forked compile on
SWITCH = "PNEUMADRIVE_AHEAD"


def _can_fork() -> bool:
    """Whether to fork: only when asked (``PNEUMADRIVE_AHEAD=fork``), on Linux, with a
    second core, numba's internals in use (:mod:`pneumadrive.jit.door`: the wait needs
    its dispatcher) and one Python thread.

    It is opt-in because no check can show a fork safe here: by the time a scenario is
    loaded, NumPy's BLAS and numba's compiler have started native threads of their own
    (three threads in all, counted in ``/proc/self/task``), and a lock one of them held
    at the fork stays locked in the copy. ``pneumadrive warmup`` compiles everything
    ahead of a first run instead, which is the documented way for images and workers.
    """
    if os.environ.get(SWITCH, "").strip().lower() != "fork":
        return False
    from pneumadrive.jit import door

    return (hasattr(os, "fork") and sys.platform.startswith("linux")
            and (os.cpu_count() or 1) > 1 and threading.active_count() == 1
            and door.OPEN)


class Ahead:
    """A forked copy compiling this bench's rest mode and integrator and the CSV writer,
    on a first run.

    ``start(bench)`` forks if anything is to compile (returns whether it did); ``close()``
    ends the copy if it still runs and reaps it. Use as a context manager.
    """

    #: how long a compile waits for the copy at most [s] (then compiles it itself)
    LIMIT = 60.0

    def __init__(self) -> None:
        self._pid: int | None = None
        self._status: int | None = None
        self._folder: tempfile.TemporaryDirectory | None = None

    def __enter__(self) -> "Ahead":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self, bench) -> bool:
        if self._pid is not None or not _can_fork():
            return False
        from pneumadrive.jit.dispatcher import _TWIN, await_compiled
        from pneumadrive.jit.codegen import is_cached
        from pneumadrive.engine.loop.build import AHEAD, plant_module
        from pneumadrive.plant.drive import plant_plugins

        plant = plant_module(*plant_plugins(bench))
        integrator = not all(is_cached(plant, name + _TWIN) for name in AHEAD)
        small = _uncached()
        if not integrator and not small:
            return False  # the usual case: a warm cache
        self._folder = tempfile.TemporaryDirectory(prefix="pneumadrive-ahead-")
        rest_done = Path(self._folder.name) / "rest"
        done = Path(self._folder.name) / "integrator"
        small_done = Path(self._folder.name) / "small"
        for stream in (sys.stdout, sys.stderr):  # not written twice by the copy
            stream.flush()
        pid = os.fork()
        if pid == 0:  # the copy: compile, say so, end without running this one's exit
            _compile_in_copy(bench if integrator else None, rest_done, done, small_done)
        self._pid = pid
        if integrator:
            await_compiled(plant.__name__, ("start_mode",),
                           lambda: self._wait_for(rest_done))
            await_compiled(plant.__name__, AHEAD, lambda: self._wait_for(done))
        for name in small:
            module, _, kernel = name.rpartition(".")
            await_compiled(module, (kernel,),
                           lambda: self._wait_for(small_done))
        return True

    def _ended(self) -> bool:
        if self._pid is None or self._status is not None:
            return True
        try:
            pid, status = os.waitpid(self._pid, os.WNOHANG)
        except ChildProcessError:
            pid, status = self._pid, -1
        if pid:
            self._status = status
        return bool(pid)

    def _wait_for(self, marker: Path) -> None:
        """Wait until the copy has written ``marker``, has ended, or LIMIT has passed."""
        end = time.monotonic() + self.LIMIT
        while not marker.exists() and not self._ended() and time.monotonic() < end:
            time.sleep(0.005)

    def close(self) -> None:
        """End the copy if it still runs (this run no longer needs it) and reap it."""
        if self._pid is not None and not self._ended():
            import signal

            try:
                os.kill(self._pid, signal.SIGKILL)
                os.waitpid(self._pid, 0)
            except (ProcessLookupError, ChildProcessError):
                pass
            self._status = -9
        if self._folder is not None:
            self._folder.cleanup()
            self._folder = None


# the kernels a run calls after its closed loop (the CSV writer's), compiled by the copy
# after the integrator, while this process compiles the loop itself (1.2 s on this
# machine); the metrics are NumPy passes, with nothing to compile
_SMALL = ("pneumadrive.io.csvformat._format_rows",)


def _uncached(names=_SMALL) -> list[str]:
    """Those of the kernels ``names`` (of _SMALL) the cache does not hold (a file search,
    no numba)."""
    from pneumadrive.jit.cache import cache_dir

    folder = Path(cache_dir())
    return [n for n in names
            if not any(folder.glob(f"**/{n.split('.')[-2]}.{n.split('.')[-1]}-*.nbi"))]


def compile_small_kernels(names=_SMALL) -> None:
    """Compile those of the kernels ``names`` (of _SMALL) the cache does not hold."""
    names = _uncached(names)
    if not names:
        return
    import numpy as np

    if "pneumadrive.io.csvformat._format_rows" in names:
        from pneumadrive.io.csvformat import _format_rows

        _format_rows(np.zeros((2, 3)), np.empty(128, np.uint8))


def _compile_in_copy(bench, rest_done: Path, done: Path, small_done: Path) -> None:
    """The forked copy's whole life: never returns."""
    status = 1
    try:
        import signal

        # Ctrl-C or a SIGTERM to the command ends the copy at once, quietly
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        # none of this process's pipes and files stay open in the copy (the drawing
        # process sees the end of its input when the first process closes it)
        fds = [int(f) for f in os.listdir("/proc/self/fd")] if os.path.isdir(
            "/proc/self/fd") else list(range(3, 256))
        for fd in fds:
            if fd > 2 and fd != null:
                try:
                    os.close(fd)
                except OSError:
                    pass
        from pneumadrive.engine.loop.build import compile_plant_ahead, compile_rest_mode_ahead

        try:  # first what this process calls first: the rest state's friction mode
            if bench is not None:
                compile_rest_mode_ahead(bench)
        finally:
            rest_done.touch()
        try:
            if bench is not None:
                compile_plant_ahead(bench)
        finally:
            done.touch()
        try:
            compile_small_kernels()
        finally:
            small_done.touch()
        status = 0
    finally:
        os._exit(status)
