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

import errno
import os
import re
import shutil
from pathlib import Path

from pneumadrive.errors import ParameterError

#: the files a pneumadrive command writes in an output folder (and in a compare's
#: per-scenario subfolders)
OWN_FILES = {"timeseries.csv", "timeseries.npz", "timeseries.parquet", "events.csv",
             "metrics.json", "figure.png", "seeds.json", "simulation.png",
             "control_model.json", "identification.png",
             "bench.toml", "calibration.json", "friction-curve.png", "report.html",
             "pneumadrive_controller.c", "pneumadrive_controller.h", "README.md"}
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


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process: alive
        return True
    return True


def remove_stale(path: Path) -> list[Path]:
    """Remove the partial and set-aside folders of ``path`` left by processes that died
    (a kill -9): ``.NAME.partial-PID``, ``.NAME.old-PID`` whose PID no longer runs."""
    pattern = re.compile(rf"^\.{re.escape(path.name)}\.(partial|old)-(\d+)$")
    removed = []
    try:
        entries = list(path.parent.iterdir())
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m and int(m.group(2)) != os.getpid() and not _alive(int(m.group(2))):
            shutil.rmtree(entry, ignore_errors=True)
            removed.append(entry)
    return removed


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
        self.overwrite = overwrite
        self.option, self.text = option, text
        self.tmp = self.path.parent / f".{self.path.name}.partial-{os.getpid()}"
        self._made: list[Path] = []  # the parent folders this one created

    def __enter__(self) -> Path:
        """Create the hidden partial folder (nothing is created before: a command refused
        between its checks and its writing leaves nothing behind)."""
        try:
            missing = [p for p in (self.path.parent, *self.path.parent.parents)
                       if not p.exists()]
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._made = missing
            remove_stale(self.path)
            if self.tmp.exists():
                shutil.rmtree(self.tmp)
            self.tmp.mkdir()
        except OSError as exc:
            raise ParameterError(f"{self.option} {self.text}: cannot be written "
                                 f"({exc.strerror or exc})") from None
        return self.tmp

    def __exit__(self, kind, value, tb) -> None:
        if kind is None:
            try:
                self.commit()
                return
            except BaseException:
                self._discard()
                raise
        self._discard()

    def _discard(self) -> None:
        shutil.rmtree(self.tmp, ignore_errors=True)
        for folder in self._made:  # innermost first
            try:
                folder.rmdir()
            except OSError:
                break

    def commit(self) -> None:
        """Put the written folder in place, checking again at that moment: a folder that
        another command filled while this one ran is never replaced without
        ``overwrite``, and one holding foreign files never."""
        if not self.overwrite:
            try:
                # a rename onto a folder that is not empty fails: the check and the
                # putting in place are one step, whatever else runs
                os.rename(self.tmp, self.path)
            except OSError as exc:
                if exc.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR):
                    raise ParameterError(
                        f"{self.option} {self.text}: was filled by another command while "
                        "this one ran; nothing of it was replaced (--overwrite to replace "
                        "it)") from None
                raise
            self._made = []
            return
        old = None
        if self.path.exists():
            foreign = _foreign(self.path) if self.path.is_dir() else [self.path.name]
            if foreign:
                raise ParameterError(f"{self.option} {self.text}: now holds files pneumadrive "
                                     f"did not write ({', '.join(foreign[:3])}); not replaced")
            old = self.path.parent / f".{self.path.name}.old-{os.getpid()}"
            os.replace(self.path, old)
        os.replace(self.tmp, self.path)
        self._made = []
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)

    def final(self, written: Path) -> Path:
        """Where a file written under the temporary folder will be once committed."""
        return self.path / Path(written).relative_to(self.tmp)
