"""Recordings of a drive of one's own, read and checked.

A recording is a CSV file (optionally gzip-compressed, ``.csv.gz``) whose header uses the
names and units that ``pneumadrive run`` writes to ``timeseries.csv``:

- a *drive recording*: ``t [s]``, ``u_P [V]``, ``u_N [V]`` and any of ``y_meas [m]``,
  ``v_meas [m/s]``, ``p_P_meas [Pa]``, ``p_N_meas [Pa]``;
- a *friction test*: ``t [s]``, ``y_meas [m]``, ``F_ext_meas [N]`` (the force measured
  on the rod, with the sign of ``load.external_load``) and ``p_P_meas [Pa]``,
  ``p_N_meas [Pa]`` (absolute; a missing chamber column means that chamber is vented to
  the atmosphere).

Other columns (``y_d [m]``, ...) are ignored. Samples may be irregular (loggers drop
samples) and start at any time; time must increase strictly. Anything else is one
:class:`~pneumadrive.errors.ParameterError` line naming the file, the column or line,
and what is allowed.
"""

from __future__ import annotations

import csv
import gzip
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.io.files import check_file

#: the columns a recording may hold, with the one unit each is written in
COLUMNS = {
    "t": "s", "u_P": "V", "u_N": "V",
    "y_meas": "m", "v_meas": "m/s", "p_P_meas": "Pa", "p_N_meas": "Pa",
    "F_ext_meas": "N",
}
#: the measured signals a drive recording is compared on
DRIVE_SIGNALS = ("y_meas", "v_meas", "p_P_meas", "p_N_meas")
#: the most a recording file may hold [bytes] (compressed or not)
LIMIT = 500_000_000
#: the fewest samples a recording must hold
MIN_SAMPLES = 20

_HEADER = re.compile(r"^\s*([A-Za-z_]\w*)\s*\[([^\]]*)\]\s*$")


@dataclass(frozen=True)
class Recording:
    """One recording: its kind (``"drive"`` or ``"friction"``), its sample instants
    ``t`` [s] and its signals in SI units, by name (those of :data:`COLUMNS` present)."""

    path: Path
    kind: str
    t: np.ndarray
    signals: dict = field(repr=False)
    #: the file's line number of each sample (for messages)
    lines: np.ndarray = field(repr=False, default=None)

    @property
    def name(self) -> str:
        """The file's name without ``.csv`` or ``.csv.gz``."""
        name = self.path.name
        for suffix in (".gz", ".csv"):
            name = name.removesuffix(suffix)
        return name

    def __getitem__(self, name: str) -> np.ndarray:
        return self.signals[name]

    def __contains__(self, name: str) -> bool:
        return name in self.signals

    @property
    def duration(self) -> float:
        """The span it covers [s]."""
        return float(self.t[-1] - self.t[0])


def _open_text(path: Path) -> str:
    check_file(path, "recording", LIMIT)
    try:
        raw = path.read_bytes()
        if raw[:2] == b"\x1f\x8b":
            raw = gzip.decompress(raw)
    except (OSError, EOFError, gzip.BadGzipFile) as exc:
        raise ParameterError(f"{path}: cannot read the recording ({exc})") from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ParameterError(f"{path}: not UTF-8 text (byte {exc.start}); a recording is "
                             "a CSV file") from None


def _columns(path: Path, header: list[str]) -> dict[str, int]:
    """name -> column index of the known columns, their units checked."""
    found: dict[str, int] = {}
    for i, cell in enumerate(header):
        m = _HEADER.match(cell)
        if m is None:
            name = cell.strip()
            if name in COLUMNS:
                raise ParameterError(f"{path}: column {i + 1} {cell.strip()!r} has no unit: "
                                     f"write it as '{name} [{COLUMNS[name]}]'")
            continue
        name, unit = m.group(1), m.group(2).strip()
        if name not in COLUMNS:
            close = [k for k in COLUMNS if k.lower() == name.lower()]
            if close:
                raise ParameterError(f"{path}: column {i + 1} {cell.strip()!r}: did you mean "
                                     f"'{close[0]} [{COLUMNS[close[0]]}]'? (names are "
                                     "case-sensitive)")
            continue  # another signal: ignored
        if unit != COLUMNS[name]:
            raise ParameterError(f"{path}: column {cell.strip()!r}: the unit must be "
                                 f"[{COLUMNS[name]}] (as pneumadrive run writes it), "
                                 f"not [{unit}]")
        if name in found:
            raise ParameterError(f"{path}: column {cell.strip()!r} appears twice")
        found[name] = i
    return found


def _kind(path: Path, columns: dict[str, int]) -> str:
    if "t" not in columns:
        raise ParameterError(f"{path}: no column 't [s]'; a recording needs the time")
    drive = "u_P" in columns or "u_N" in columns
    friction = "F_ext_meas" in columns
    if drive and friction:
        raise ParameterError(f"{path}: holds both valve commands (u_P, u_N) and a rod force "
                             "(F_ext_meas); a recording is a drive recording or a friction "
                             "test, not both")
    if drive:
        missing = [n for n in ("u_P", "u_N") if n not in columns]
        if missing:
            raise ParameterError(f"{path}: a drive recording needs both commands: no column "
                                 f"'{missing[0]} [V]'")
        if not any(n in columns for n in DRIVE_SIGNALS):
            raise ParameterError(f"{path}: a drive recording needs a measured signal to "
                                 "compare: one of " + ", ".join(
                                     f"'{n} [{COLUMNS[n]}]'" for n in DRIVE_SIGNALS))
        return "drive"
    if friction:
        if "y_meas" not in columns:
            raise ParameterError(f"{path}: a friction test needs the position: no column "
                                 "'y_meas [m]'")
        return "friction"
    raise ParameterError(f"{path}: neither a drive recording (t [s], u_P [V], u_N [V], ...) "
                         "nor a friction test (t [s], y_meas [m], F_ext_meas [N], ...)")


def read_recording(path: str | Path, *, min_samples: int = MIN_SAMPLES) -> Recording:
    """Read and check one recording (see the module's docstring)."""
    path = Path(path)
    text = _open_text(path)
    rows = csv.reader(io.StringIO(text))
    try:
        header = next(rows)
    except StopIteration:
        raise ParameterError(f"{path}: empty; a recording starts with a header line") from None
    columns = _columns(path, header)
    kind = _kind(path, columns)
    names = list(columns)
    index = [columns[n] for n in names]
    width = len(header)
    data, lines = [], []
    for line, row in enumerate(rows, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != width:
            raise ParameterError(f"{path}: line {line} has {len(row)} fields, the header "
                                 f"{width}")
        values = []
        for name, i in zip(names, index):
            cell = row[i].strip()
            try:
                value = float(cell)
            except ValueError:
                raise ParameterError(f"{path}: line {line}, column '{name} "
                                     f"[{COLUMNS[name]}]': {cell!r} is not a number") from None
            if not math.isfinite(value):
                raise ParameterError(f"{path}: line {line}, column '{name} "
                                     f"[{COLUMNS[name]}]': {cell!r}; a recording holds "
                                     "finite numbers only (drop or fill the sample)")
            values.append(value)
        data.append(values)
        lines.append(line)
    if len(data) < min_samples:
        raise ParameterError(f"{path}: {len(data)} samples; a recording needs at least "
                             f"{min_samples}")
    table = np.array(data, dtype=float)
    signals = {n: np.ascontiguousarray(table[:, j]) for j, n in enumerate(names)}
    t = signals.pop("t")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        k = int(bad[0])
        how = "repeats" if steps[k] == 0.0 else "goes back from"
        raise ParameterError(f"{path}: line {lines[k + 1]}: the time {how} {t[k]:.9g} s "
                             f"(to {t[k + 1]:.9g} s); time must increase from sample to sample")
    for name in ("p_P_meas", "p_N_meas"):
        if name in signals and np.any(signals[name] <= 0.0):
            k = int(np.flatnonzero(signals[name] <= 0.0)[0])
            raise ParameterError(f"{path}: line {lines[k]}, column '{name} [Pa]': "
                                 f"{signals[name][k]:g} Pa; pressures are absolute, above 0")
    return Recording(path=path, kind=kind, t=t, signals=signals, lines=np.array(lines))


def check_commands(recording: Recording, limit: float) -> None:
    """A drive recording's commands inside the valves' range ``[-limit, limit]`` [V]."""
    for name in ("u_P", "u_N"):
        u = recording[name]
        out = np.flatnonzero(np.abs(u) > limit * (1.0 + 1e-12))
        if out.size:
            k = int(out[0])
            line = recording.lines[k] if recording.lines is not None else k + 2
            raise ParameterError(f"{recording.path}: line {line}, column '{name} [V]': "
                                 f"{u[k]:g} V is outside the valve's range "
                                 f"[-{limit:g}, {limit:g}] V")
