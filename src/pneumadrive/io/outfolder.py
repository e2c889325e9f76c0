"""A command's output folder: whole or absent, never half written, never another run's
files mixed with this one's.

The command writes into a hidden sibling (``.NAME.partial-PID``) and :meth:`OutputFolder.commit`
renames it into place when everything is written: an interruption (SIGINT, SIGTERM, an
error, a full disk) removes the partial folder, and a kill -9 leaves only a hidden folder
whose name says it is partial. A folder that already holds files is refused, unless
``overwrite``: then it is replaced whole, and only if everything in it is what pneumadrive
writes (a typo in ``--out`` must not delete someone's documents).
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from pneumadrive.errors import ParameterError

#: the files a pneumadrive command writes in an output folder (and in a compare's
#: per-scenario subfolders)
OWN_FILES = {"timeseries.csv", "timeseries.npz", "timeseries.parquet", "events.csv",
             "metrics.json", "figure.png", "seeds.json", "simulation.png",
             "control_model.json", "identification.png",
             "bench.toml", "calibration.json", "friction-curve.png"}
#: the file names a command writes that carry a recording's or scenario's name
OWN_PATTERNS = ("fit-*.png",)
#: subfolders whose files are the command's, by pattern (calibrate's predictions)
OWN_SUBFOLDERS = {"validation": "*.csv"}


def write_atomic(path: Path, write) -> Path:
    """Call ``write(tmp_path)`` and rename the result into place: never half a file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _foreign(folder: Path, depth: int = 1) -> list[str]:
    """The entries of ``folder`` pneumadrive did not write (a subfolder of its own files,
    one level down, is its own)."""
    out = []
    for entry in sorted(folder.iterdir()):
        if entry.is_file() and (entry.name in OWN_FILES
                                or any(entry.match(p) for p in OWN_PATTERNS)):
            continue
        if entry.is_dir() and depth > 0 and not entry.is_symlink():
            pattern = OWN_SUBFOLDERS.get(entry.name)
            if pattern is not None and all(f.is_file() and f.match(pattern)
                                           for f in entry.iterdir()):
                continue
            if not _foreign(entry, 0):
                continue
        out.append(entry.name)
    return out


class OutputFolder:
    """``with OutputFolder(path, overwrite=...) as tmp:`` write into ``tmp``; on a clean
    exit the folder is renamed to ``path``; on an exception it is removed."""

    def __init__(self, path: str | os.PathLike, *, overwrite: bool = False,
                 option: str = "--out"):
        text = os.fspath(path)
        if not text.strip():
            raise ParameterError(f"{option} '': give a folder name")
        self.path = Path(text).expanduser().resolve()
        here = Path.cwd().resolve()
        if (self.path == here or self.path in here.parents or self.path == Path.home()
                or self.path.parent == self.path):
            raise ParameterError(f"{option} {text}: names the current folder, one above it, "
                                 "the home folder or a root; give a folder of its own")
        if self.path.exists() and not self.path.is_dir():
            raise ParameterError(f"{option} {text}: is a file, not a folder")
        if self.path.is_dir() and any(self.path.iterdir()):
            foreign = _foreign(self.path)
            if foreign:
                raise ParameterError(
                    f"{option} {text}: holds files pneumadrive did not write "
                    f"({', '.join(foreign[:3])}{' ...' if len(foreign) > 3 else ''}); "
                    "give another folder")
            if not overwrite:
                raise ParameterError(f"{option} {text}: holds an earlier run; give another "
                                     "folder, or --overwrite to replace it whole")
        self.tmp = self.path.parent / f".{self.path.name}.partial-{os.getpid()}"
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.tmp.exists():
                shutil.rmtree(self.tmp)
            self.tmp.mkdir()
        except OSError as exc:
            raise ParameterError(f"{option} {text}: cannot be written "
                                 f"({exc.strerror or exc})") from None

    def __enter__(self) -> Path:
        return self.tmp

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            self.commit()
        else:
            shutil.rmtree(self.tmp, ignore_errors=True)

    def commit(self) -> None:
        """Put the written folder in place (replacing an earlier run's whole)."""
        old = None
        if self.path.exists():
            old = self.path.parent / f".{self.path.name}.old-{os.getpid()}"
            os.replace(self.path, old)
        os.replace(self.tmp, self.path)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def final(self, written: Path) -> Path:
        """Where a file written under the temporary folder will be once committed."""
        return self.path / Path(written).relative_to(self.tmp)
