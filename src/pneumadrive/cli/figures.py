"""The command line's figures, drawn in a second process while the first one computes.

Importing matplotlib costs about 0.45 s and drawing a seven-panel figure about 0.4 s,
against about 0.6 s for everything else a warm ``pneumadrive run`` does. On a machine
with more than one core, :class:`Figures` starts ``python -m pneumadrive.cli.figures`` as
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
    from pneumadrive.results.plots import plot_experiment
    from pneumadrive.results.result import Result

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

    def __init__(self, *, parallel: bool | None = None):
        if parallel is None:
            parallel = (os.cpu_count() or 1) > 1 and os.environ.get(
                "PNEUMADRIVE_FIGURES", "").lower() != "inline"
        self._proc = None
        self._queued: list[tuple[Path, Path, str, dict | None, int]] = []
        self._tmp = tempfile.TemporaryDirectory(prefix="pneumadrive-figures-")
        if parallel:
            try:
                # the same interpreter, folder and environment: the same package
                self._proc = subprocess.Popen(
                    [sys.executable, "-m", "pneumadrive.cli.figures"], stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            except OSError:
                self._proc = None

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
        if self._proc is not None:
            try:
                self._proc.stdin.write(json.dumps(
                    {"data": str(data), "png": str(path), "title": title, "metrics": metrics,
                     "dpi": dpi}, default=_plain) + "\n")
                self._proc.stdin.flush()
            except (OSError, ValueError):
                self._stop()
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
    from pneumadrive.results.result import _plain as plain

    return plain(value)


def main() -> int:
    """The drawing process: import matplotlib at once, then draw what stdin asks for."""
    import matplotlib  # noqa: F401

    matplotlib.use("agg")
    from pneumadrive.results import plots  # matplotlib.figure: the import that takes the time

    canvas = plots._experiment_canvas()  # built while the first process computes
    for line in sys.stdin:
        job = json.loads(line)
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
