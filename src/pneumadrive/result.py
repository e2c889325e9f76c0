"""The result of a simulation: named, unit-labelled time series, and the events."""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class Event:
    """A discrete event of the plant: ``kind`` at time ``t`` [s].

    Kinds: ``breakaway+`` / ``breakaway-`` (stick -> slip), ``stick`` (slip -> stick),
    ``reversal`` (the velocity changed sign without sticking), ``impact+`` / ``impact-``
    (an end stop was hit).
    """

    t: float
    kind: str


@dataclass(frozen=True)
class Result:
    """Time series sampled at the controller's instants ``t`` [s], with their units.

    ``signals[name]`` has the shape of ``t``; ``units[name]`` is its unit. The friction
    ``mode`` is +1 (slipping, v > 0), 0 (stuck, v exactly 0) or -1 (slipping, v < 0).
    """

    t: np.ndarray
    signals: dict[str, np.ndarray]
    units: dict[str, str]
    events: list[Event] = field(default_factory=list)
    sample_time: float = 1e-3
    info: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.signals[name]
        except KeyError:
            raise KeyError(f"no signal {name!r}; signals: {', '.join(self.signals)}") from None

    @property
    def names(self) -> list[str]:
        return list(self.signals)

    def events_of(self, *kinds: str) -> list[Event]:
        """The events whose kind is one of ``kinds``."""
        return [e for e in self.events if e.kind in kinds]

    def to_csv(self, path: str | Path) -> Path:
        """Write ``t`` and every signal, one column each, headed ``name [unit]``."""
        path = Path(path)
        names = self.names
        header = ",".join(["t [s]"] + [f"{n} [{self.units[n]}]" for n in names])
        with path.open("w", newline="", encoding="utf-8") as handle:
            handle.write(header + "\r\n")
            # in blocks of rows, so that a long run never holds its whole table twice
            block = 20_000
            for i in range(0, self.t.size, block):
                rows = np.column_stack([self.t[i:i + block]]
                                       + [self.signals[n][i:i + block] for n in names])
                np.savetxt(handle, rows, fmt="%.10g", delimiter=",", newline="\r\n")
        return path

    def events_to_csv(self, path: str | Path) -> Path:
        """Write the events as ``t [s],kind``."""
        path = Path(path)
        with path.open("w", newline="", encoding="utf-8") as handle:
            w = csv.writer(handle)
            w.writerow(["t [s]", "kind"])
            for e in self.events:
                w.writerow([f"{e.t:.12g}", e.kind])
        return path
