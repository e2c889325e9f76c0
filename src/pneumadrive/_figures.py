"""The command line's figures, drawn in a second process while the first one computes.

Importing matplotlib costs about 0.45 s and drawing a seven-panel figure about 0.4 s,
against about 0.6 s for everything else a warm ``pneumadrive run`` does. On a machine
with more than one core, :class:`Figures` starts ``python -m pneumadrive._figures`` as
the command starts: it imports matplotlib while the first process loads numba and
simulates, then draws each figure it is sent (the Result as an ``.npz`` file) while the
first process writes the time series. With one core, or ``PNEUMADRIVE_FIGURES=inline``,
or if the drawing process fails, the figures are drawn in the process itself: the files
are the same either way.

Every figure is written to a temporary name and renamed into place, never half a file.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path


def _draw(result_npz: Path, png: Path, title: str, metrics: dict | None, dpi: int,
          canvas=None) -> None:
    from .plots import plot_experiment
    from .result import Result

    result = Result.from_npz(result_npz)
    fig = plot_experiment(result, title=title, metrics=metrics, _canvas=canvas)
    tmp = png.with_name(f".{png.name}.{os.getpid()}.tmp")
    try:
        # zlib level 3: 12 % larger than the default 6, 25 ms less to encode
        fig.savefig(tmp, dpi=dpi, format="png", pil_kwargs={"compress_level": 3})
        os.replace(tmp, png)
    finally:
        if tmp.exists():
            tmp.unlink()


class Figures:
    """Figures of experiments, drawn by a second process where there is a core for it.

    ``experiment(result, path, title=..., metrics=...)`` queues one; ``finish()`` waits
    for all and returns their paths. Use as a context manager.
    """

    def __init__(self, *, parallel: bool | None = None, ahead: bool = False):
        if parallel is None:
            parallel = (os.cpu_count() or 1) > 1 and os.environ.get(
                "PNEUMADRIVE_FIGURES", "").lower() != "inline"
        self._proc = None
        self._queued: list[tuple[Path, Path, str, dict | None, int]] = []
        self._tmp = tempfile.TemporaryDirectory(prefix="pneumadrive-figures-")
        self._ahead = ahead
        if parallel:
            try:
                # the same interpreter, folder and environment: the same package
                self._proc = subprocess.Popen(
                    [sys.executable, "-m", "pneumadrive._figures"]
                    + (["--ahead"] if ahead else []), stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            except OSError:
                self._proc = None

    def compile_ahead(self, bench) -> bool:
        """Made with ``ahead=True``, this is its first message: on a first run (the
        bench's integrator not in the disk cache) the second process compiles it
        (:func:`pneumadrive.loop.build.compile_plant_ahead`) while this one identifies
        the model and compiles the controller, and this process's compile of the closed
        loop waits for it where it reaches those kernels, then loads them. Returns
        whether it does."""
        if not self._ahead:
            return False
        self._ahead = False
        job = None
        if self._proc is not None:
            from ._compile import await_compiled
            from .codegen import is_cached
            from .loop.build import AHEAD, plant_module
            from .plant.drive import plant_plugins

            plant = plant_module(*plant_plugins(bench))
            if not all(is_cached(plant, f"{name}__callee") for name in AHEAD):
                import pickle

                data = Path(self._tmp.name) / "bench.pickle"
                data.write_bytes(pickle.dumps(bench))
                done = Path(self._tmp.name) / "compiled-ahead"
                job = {"bench": str(data), "done": str(done)}
                await_compiled(plant.__name__, AHEAD, lambda: self._wait_for(done))
        self._send({"ahead": job})
        return job is not None

    def _wait_for(self, done: Path, limit: float = 60.0) -> None:
        """Wait until the second process has written ``done`` (or has ended)."""
        import time

        end = time.monotonic() + limit
        while (not done.exists() and self._proc is not None and self._proc.poll() is None
               and time.monotonic() < end):
            time.sleep(0.005)

    def _send(self, message: dict) -> None:
        if self._proc is not None:
            try:
                self._proc.stdin.write(json.dumps(message, default=_plain) + "\n")
                self._proc.stdin.flush()
            except (OSError, ValueError):
                self._stop()

    def __enter__(self) -> "Figures":
        return self

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.finish()
        else:
            self.close()

    def experiment(self, result, path: Path, *, title: str, metrics: dict | None = None,
                   dpi: int = 100, thinned: bool = False) -> Path:
        """Queue the figure of an experiment (plots.plot_experiment) to ``path``
        (``thinned``: result is already the figure's copy, a streamed run's)."""
        path = Path(path).resolve()
        data = Path(self._tmp.name) / f"result-{len(self._queued)}.npz"
        # a long run is drawn from a copy keeping every bucket's extremes (Result.thinned)
        if not thinned:
            extra = tuple(result[a] - result["y_d"] for a in ("y", "y_meas")
                          if a in result.signals and "y_d" in result.signals)
            result = result.thinned(2000, also=extra)
        result.to_npz(data)
        job = (data, path, title, metrics, dpi)
        self._queued.append(job)
        if self._ahead:  # no first message was sent: the second process waits for one
            self._send({"ahead": None})
            self._ahead = False
        self._send({"data": str(data), "png": str(path), "title": title, "metrics": metrics,
                    "dpi": dpi})
        return path

    def finish(self) -> list[Path]:
        """Wait for every queued figure; draw here any the second process did not."""
        done: set[str] = set()
        if self._proc is not None:
            try:
                self._proc.stdin.close()
                for line in self._proc.stdout:
                    reply = json.loads(line)
                    if reply.get("ok"):
                        done.add(reply["png"])
                self._proc.wait()
            except (OSError, ValueError):
                pass
            self._stop()
        paths = []
        for data, path, title, metrics, dpi in self._queued:
            if str(path) not in done:
                _draw(data, path, title, metrics, dpi)
            paths.append(path)
        self._queued = []
        self.close()
        return paths

    def _stop(self) -> None:
        if self._proc is not None:
            if self._proc.poll() is None:
                self._proc.kill()
                self._proc.wait()
            for pipe in (self._proc.stdin, self._proc.stdout):
                try:
                    pipe.close()
                except (OSError, ValueError):
                    pass
            self._proc = None

    def close(self) -> None:
        """Stop the second process and remove the temporary files (figures not finished
        are not written)."""
        self._stop()
        self._tmp.cleanup()


def _plain(value):
    from .result import _plain as plain

    return plain(value)


# the kernels a run calls after its closed loop: on a first run (an empty cache), the
# drawing process compiles them while the first one compiles the loop, and the first one
# then loads them from the cache instead of compiling them (2.8 s on this machine)
_SMALL = ("_csvformat._format_rows", "metrics._statistics", "metrics._bursts")
_METRICS = _SMALL[1:]


def _compile_small_kernels(names=_SMALL) -> None:
    """Compile those of the kernels ``names`` (of _SMALL) the cache does not hold."""
    from ._cachepath import cache_dir

    folder = Path(cache_dir())
    names = [n for n in names if not any(folder.glob(f"**/{n}-*.nbi"))]
    if not names:
        return  # the usual case: nothing to compile, numba is never imported here
    import numpy as np

    from . import _compile  # noqa: F401  (numba, configured as the first process has it)

    x = np.zeros(4)
    if "_csvformat._format_rows" in names:
        from ._csvformat import _format_rows

        _format_rows(np.zeros((2, 3)), np.empty(128, np.uint8))
    if "metrics._statistics" in names:
        from .metrics import _statistics

        _statistics(x, x, x, x, x, x, x, x, np.zeros((1, 2), np.int64), 0, 1, 0.0, 1.0)
    if "metrics._bursts" in names:
        from .metrics import _bursts

        _bursts(x, 0, 4, 1.0, 1, 1)


def _cold_cache() -> bool:
    """Whether no integrator at all is in the kernel cache (a file search, no numba)."""
    from ._cachepath import cache_dir

    folder = Path(cache_dir())
    return not any(folder.glob("**/pneumadrive_plant_*.rk4_step__callee-*.nbi"))


def _compile_ahead(job: dict) -> None:
    """Compile the integrator for the pickled bench of ``job``, then say so (a file)."""
    import pickle

    from .loop.build import compile_plant_ahead

    try:
        compile_plant_ahead(pickle.loads(Path(job["bench"]).read_bytes()))
    finally:  # done or failed, the first process stops waiting (and compiles what is not)
        Path(job["done"]).touch()


def main() -> int:
    """The drawing process: import matplotlib at once, then draw what stdin asks for.

    With ``--ahead`` the first line is {"ahead": job or null}; a job (a first run) is
    compiled at once (:meth:`Figures.compile_ahead`) by the thread that reads stdin:
    before matplotlib is imported if the cache holds no integrator at all, else while it
    is; the small kernels are compiled after it, so that two compiles never share one
    interpreter lock."""
    import queue
    import threading

    jobs: queue.Queue = queue.Queue()
    ahead_done = threading.Event()
    if "--ahead" not in sys.argv[1:]:
        ahead_done.set()

    def read() -> None:
        try:
            for line in sys.stdin:
                job = json.loads(line)
                if not ahead_done.is_set() and "ahead" in job:
                    if job["ahead"]:
                        try:
                            _compile_ahead(job["ahead"])
                        except Exception:  # the first process compiles it itself
                            pass
                    ahead_done.set()
                    continue
                jobs.put(job)
        finally:
            ahead_done.set()
            jobs.put(None)

    cold = not ahead_done.is_set() and _cold_cache()
    if cold:
        from . import _compile  # noqa: F401  (numba, loaded as the first process loads it)
    threading.Thread(target=read, name="pneumadrive-figures-stdin", daemon=True).start()
    small = _SMALL
    if cold:
        # a first run on an empty cache: the integrator's compile is what the first
        # process will wait for, so it goes first, and matplotlib after (the figure is
        # wanted seconds later); then what the first process calls next, the metrics'
        # kernels (the CSV writer's it reaches before this process could compile it, so
        # it compiles that one itself)
        ahead_done.wait()
        _compile_small_kernels(_METRICS)
        small = _METRICS

    import matplotlib  # noqa: F401

    matplotlib.use("agg")
    from . import plots  # matplotlib.figure: the import that takes the time

    canvas = plots._experiment_canvas()  # built while the first process computes
    ahead_done.wait()
    _compile_small_kernels(small)

    for job in iter(jobs.get, None):
        try:
            _draw(Path(job["data"]), Path(job["png"]), job["title"], job["metrics"],
                  int(job["dpi"]), canvas)
            reply = {"ok": True, "png": job["png"]}
        except Exception as exc:  # the parent draws it again and reports what fails
            reply = {"ok": False, "png": job["png"], "error": f"{type(exc).__name__}: {exc}"}
        sys.stdout.write(json.dumps(reply) + "\n")
        sys.stdout.flush()
        canvas = plots._experiment_canvas()  # for the next one, while it is computed
    # every figure is written and renamed: nothing is left to finalise, and the
    # interpreter's teardown of matplotlib would cost the waiting parent 0.1 s
    os._exit(0)


if __name__ == "__main__":
    sys.exit(main())
