"""Desired trajectories: C3 point-to-point moves and static phases.

Each move follows the 7th-degree polynomial s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6
- 20 tau^7, whose velocity, acceleration and jerk are zero at both ends: y_d, v_d, a_d
and j_d = da_d/dt are continuous (C3), as the position law (Eq. 19) needs. Between
moves the trajectory is static (v_d = 0 exactly).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.units import format_quantity, parse_quantity

# the profile's peak of ds/dtau, at tau = 1/2
PEAK_RATE = 35.0 / 16.0


@dataclass(frozen=True)
class Move:
    """A point-to-point move starting at ``start`` [s], lasting ``duration`` [s], to ``target`` [m]."""

    start: float
    duration: float
    target: float


@dataclass(frozen=True)
class Trajectory:
    """A start position [m], a sequence of moves and an end time [s].

    Refused (ParameterError): a move that overlaps the previous one or ends after
    ``end``, a position outside ``[-half_stroke, half_stroke]``, a peak speed above
    ``max_speed`` [m/s].
    """

    start_position: float
    moves: tuple[Move, ...]
    end: float
    max_speed: float
    half_stroke: float

    def __post_init__(self) -> None:
        # a tuple whatever sequence was given: a Trajectory is frozen, hence a cache key
        object.__setattr__(self, "moves", tuple(self.moves))
        if not self.end > 0:
            raise ParameterError(f"trajectory.end = {self.end:g} s: must be > 0")
        if not self.max_speed > 0:
            raise ParameterError(f"trajectory.max_speed = {self.max_speed:g} m/s: must be > 0")
        y, t_free = self.start_position, 0.0
        self._in_stroke("trajectory.start", y)
        for i, m in enumerate(self.moves):
            name = f"trajectory.moves[{i}]"
            if not m.duration > 0:
                raise ParameterError(f"{name}.duration = {m.duration:g} s: must be > 0")
            if m.start < t_free:
                raise ParameterError(f"{name}.start = {m.start:g} s: must be >= {t_free:g} s "
                                     "(moves may not overlap, nor start before t = 0)")
            if m.start + m.duration > self.end:
                raise ParameterError(f"{name}: ends at {m.start + m.duration:g} s, after "
                                     f"trajectory.end = {self.end:g} s")
            self._in_stroke(f"{name}.to", m.target)
            speed = PEAK_RATE * abs(m.target - y) / m.duration
            if speed > self.max_speed:
                raise ParameterError(
                    f"{name}: peak speed {speed:.3g} m/s exceeds trajectory.max_speed = "
                    f"{self.max_speed:g} m/s (lengthen the move to >= "
                    f"{PEAK_RATE * abs(m.target - y) / self.max_speed:.3g} s)")
            y, t_free = m.target, m.start + m.duration

    def _in_stroke(self, name: str, y: float) -> None:
        if abs(y) > self.half_stroke:
            raise ParameterError(f"{name} = {y:g} m: outside the stroke "
                                 f"[{-self.half_stroke:g}, {self.half_stroke:g}] m")

    def evaluate(self, t) -> np.ndarray:
        """(y_d, v_d, a_d, j_d) at times t [s]: an array of shape (4,) + t.shape.

        Linear in the number of times plus the number of moves: each move fills only the
        times inside it and the rest until the next move, found by bisection on the sorted
        times."""
        shape = np.shape(t)
        t = np.asarray(t, float).ravel()
        order = None
        if t.size > 1 and not np.all(t[1:] >= t[:-1]):
            order = np.argsort(t, kind="stable")
            t = t[order]
        out = np.zeros((4, t.size))
        out[0] = self.start_position
        y0 = self.start_position
        starts = [np.searchsorted(t, m.start, side="right") for m in self.moves] + [t.size]
        for k, m in enumerate(self.moves):
            d = m.target - y0
            end = m.start + m.duration
            # inside: m.start < t < end; after: t >= end, until the next move begins
            i0 = starts[k]
            i1 = np.searchsorted(t, end, side="left")
            out[0][i1:max(i1, starts[k + 1])] = m.target
            tau = (t[i0:i1] - m.start) / m.duration
            out[0][i0:i1] = y0 + d * tau**4 * (35 - 84 * tau + 70 * tau**2 - 20 * tau**3)
            out[1][i0:i1] = d / m.duration * tau**3 * (140 - 420 * tau + 420 * tau**2
                                                       - 140 * tau**3)
            out[2][i0:i1] = d / m.duration**2 * tau**2 * (420 - 1680 * tau + 2100 * tau**2
                                                          - 840 * tau**3)
            out[3][i0:i1] = d / m.duration**3 * tau * (840 - 5040 * tau + 8400 * tau**2
                                                       - 4200 * tau**3)
            y0 = m.target
        if order is not None:
            back = np.empty_like(out)
            back[:, order] = out
            out = back
        return out.reshape((4,) + shape)

    def static_phases(self) -> list[tuple[float, float, float]]:
        """The static phases as (t_start, t_end, y) [s, s, m]."""
        phases, t0, y = [], 0.0, self.start_position
        for m in self.moves:
            if m.start > t0:
                phases.append((t0, m.start, y))
            t0, y = m.start + m.duration, m.target
        if self.end > t0:
            phases.append((t0, self.end, y))
        return phases

    @property
    def total_displacement(self) -> float:
        """The largest single move [m]."""
        ys = [self.start_position] + [m.target for m in self.moves]
        return max((abs(b - a) for a, b in zip(ys, ys[1:])), default=0.0)

    def to_dict(self) -> dict:
        """The trajectory as the data :meth:`from_dict` reads (values with units)."""
        return {"start": format_quantity(self.start_position, "m"),
                "end": format_quantity(self.end, "s"),
                "max_speed": format_quantity(self.max_speed, "m/s"),
                "moves": [{"start": format_quantity(m.start, "s"),
                           "duration": format_quantity(m.duration, "s"),
                           "to": format_quantity(m.target, "m")} for m in self.moves]}

    @classmethod
    def from_dict(cls, data: dict, *, half_stroke: float) -> "Trajectory":
        """Read ``{start, end, max_speed, moves = [{start, duration, to}, ...]}`` (TOML)."""
        allowed = {"start", "end", "max_speed", "moves"}
        if not isinstance(data, dict):
            raise ParameterError("[trajectory]: expected a table")
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ParameterError(f"trajectory.{unknown[0]}: unknown key; allowed: "
                                 f"{', '.join(sorted(allowed))}")
        for key in ("start", "end", "max_speed"):
            if key not in data:
                raise ParameterError(f"trajectory.{key}: missing value")
        moves = []
        for i, m in enumerate(data.get("moves", [])):
            name = f"trajectory.moves[{i}]"
            if not isinstance(m, dict) or set(m) != {"start", "duration", "to"}:
                raise ParameterError(f"{name}: expected exactly the keys start, duration, to")
            moves.append(Move(parse_quantity(f"{name}.start", m["start"], "s"),
                              parse_quantity(f"{name}.duration", m["duration"], "s"),
                              parse_quantity(f"{name}.to", m["to"], "m")))
        return cls(start_position=parse_quantity("trajectory.start", data["start"], "m"),
                   moves=tuple(moves), end=parse_quantity("trajectory.end", data["end"], "s"),
                   max_speed=parse_quantity("trajectory.max_speed", data["max_speed"], "m/s"),
                   half_stroke=half_stroke)
