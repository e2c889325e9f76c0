"""The campaign's append-only store: nothing finished is ever lost.

Each finished run is one JSON line appended to ``runs.jsonl`` in the campaign's folder
and flushed to disk at once (``os.fsync``). A kill -9 can cut at most the last line,
which :func:`read_runs` drops; a run is then simply run again by ``--resume``. The table
of a campaign (``runs.csv``, ``runs.parquet``) is written from the store at the end,
through a temporary file renamed into place.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from pneumadrive.errors import ParameterError

from pneumadrive.io.outfolder import write_atomic  # noqa: F401  (the campaign's files, one way)

STORE = "runs.jsonl"


def read_runs(folder: Path) -> dict[int, dict]:
    """The runs stored so far, by run id (a cut last line is ignored)."""
    path = Path(folder) / STORE
    runs: dict[int, dict] = {}
    if not path.exists():
        return runs
    with path.open(encoding="utf-8") as handle:
        for line in handle:
            if not line.endswith("\n"):
                break  # cut by a kill: that run is run again
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                break
            if not (isinstance(row, dict) and isinstance(row.get("run"), int)
                    and not isinstance(row.get("run"), bool) and row["run"] >= 0):
                raise ParameterError(f"{path}: line {len(runs) + 1} is not a stored run (no "
                                     "integer \"run\"); the campaign's store is damaged: "
                                     "run it again in another folder")
            runs[row["run"]] = row
    return runs


class Store:
    """Appends finished runs to the folder's store, one flushed line each."""

    def __init__(self, folder: Path):
        self.path = Path(folder) / STORE
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._drop_cut_line()
        self._handle = self.path.open("a", encoding="utf-8")

    def _drop_cut_line(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        if data and not data.endswith(b"\n"):
            with self.path.open("r+b") as handle:
                handle.truncate(data.rfind(b"\n") + 1)

    def append(self, rows: list[dict]) -> None:
        for row in rows:
            self._handle.write(json.dumps(row, allow_nan=True) + "\n")
        self._handle.flush()
        os.fsync(self._handle.fileno())

    def close(self) -> None:
        self._handle.close()
