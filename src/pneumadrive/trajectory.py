"""Desired trajectories: C3 point-to-point moves, sines and chirps, and static phases.

Each move follows the 7th-degree polynomial s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6
- 20 tau^7, whose velocity, acceleration and jerk are zero at both ends: y_d, v_d, a_d
and j_d = da_d/dt are continuous (C3), as the position law (Eq. 19) needs. A wave (a
sine, or a chirp whose frequency sweeps linearly) oscillates about the position it
starts from, faded in and out by the same polynomial over ``ramp`` seconds, so that it
too is C3: the excitation a calibration test wants across frequencies. Outside moves
and waves the trajectory is static (v_d = 0 exactly).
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
class Wave:
    """A sine (``frequency_end`` None) or a linear chirp from ``frequency`` to
    ``frequency_end`` [Hz] of ``amplitude`` [m] about the position it starts from, over
    [``start``, ``start + duration``] [s], faded in and out over ``ramp`` [s]."""

    start: float
    duration: float
    amplitude: float
    frequency: float
    frequency_end: float | None = None
    ramp: float = 0.5

    def _window(self, t):
        """The fade w(t) and its first three derivatives: the moves' polynomial s(tau),
        rising over [start, start + ramp] (tau = (t - start) / ramp), falling over
        [end - ramp, end] (tau = (end - t) / ramp), 1 between."""
        w = np.zeros((4, t.size))
        w[0] = 1.0
        r = self.ramp
        for edge, sign in ((self.start, 1.0), (self.start + self.duration, -1.0)):
            tau = sign * (t - edge) / r
            inside = (tau >= 0.0) & (tau < 1.0)
            x = tau[inside]
            w[0, inside] = x**4 * (35 - 84 * x + 70 * x**2 - 20 * x**3)
            w[1, inside] = sign * x**3 * (140 - 420 * x + 420 * x**2 - 140 * x**3) / r
            w[2, inside] = x**2 * (420 - 1680 * x + 2100 * x**2 - 840 * x**3) / r**2
            w[3, inside] = sign * x * (840 - 5040 * x + 8400 * x**2 - 4200 * x**3) / r**3
        return w

    def evaluate(self, t) -> np.ndarray:
        """The wave's (y, v, a, j) at times t inside it (shape (4, t.size))."""
        f0 = self.frequency
        f1 = f0 if self.frequency_end is None else self.frequency_end
        tt = t - self.start
        k = (f1 - f0) / self.duration
        phase = 2 * np.pi * (f0 * tt + 0.5 * k * tt**2)
        d1 = 2 * np.pi * (f0 + k * tt)        # phase rate
        d2 = 2 * np.pi * k * np.ones_like(tt)
        sn, cs = np.sin(phase), np.cos(phase)
        g = np.stack([sn, cs * d1, -sn * d1**2 + cs * d2,
                      -cs * d1**3 - 3 * sn * d1 * d2])   # sin(phase) and its derivatives
        w = self._window(t)
        a = self.amplitude
        return a * np.stack([w[0] * g[0],
                             w[1] * g[0] + w[0] * g[1],
                             w[2] * g[0] + 2 * w[1] * g[1] + w[0] * g[2],
                             w[3] * g[0] + 3 * w[2] * g[1] + 3 * w[1] * g[2] + w[0] * g[3]])

    def peak_speed(self) -> float:
        """An upper bound of the speed ``|v|`` [m/s]: ``A (2 pi f_max + 35 / (16 ramp))``."""
        f = max(self.frequency, self.frequency if self.frequency_end is None
                else self.frequency_end)
        return abs(self.amplitude) * (2 * np.pi * f + PEAK_RATE / self.ramp)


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
    waves: tuple[Wave, ...] = ()

    def __post_init__(self) -> None:
        # a tuple whatever sequence was given: a Trajectory is frozen, hence a cache key
        object.__setattr__(self, "moves", tuple(self.moves))
        object.__setattr__(self, "waves", tuple(self.waves))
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
        self._check_waves()

    def _check_waves(self) -> None:
        spans = sorted([(m.start, m.start + m.duration, "a move") for m in self.moves]
                       + [(w.start, w.start + w.duration, f"waves[{i}]")
                          for i, w in enumerate(self.waves)])
        for (a0, a1, an), (b0, b1, bn) in zip(spans, spans[1:]):
            if b0 < a1:
                raise ParameterError(f"trajectory: {bn} starts at {b0:g} s, before {an} "
                                     f"ends at {a1:g} s (moves and waves may not overlap)")
        for i, w in enumerate(self.waves):
            name = f"trajectory.waves[{i}]"
            for key in ("duration", "frequency", "ramp"):
                if not getattr(w, key) > 0:
                    raise ParameterError(f"{name}.{key} = {getattr(w, key):g}: must be > 0")
            if w.frequency_end is not None and not w.frequency_end > 0:
                raise ParameterError(f"{name}.frequency_end = {w.frequency_end:g} Hz: must "
                                     "be > 0")
            if not 2 * w.ramp <= w.duration:
                raise ParameterError(f"{name}.ramp = {w.ramp:g} s: at most half the "
                                     f"duration ({w.duration / 2:g} s)")
            if w.start < 0 or w.start + w.duration > self.end:
                raise ParameterError(f"{name}: [{w.start:g}, {w.start + w.duration:g}] s is "
                                     f"outside [0, trajectory.end = {self.end:g}] s")
            centre = float(self._baseline(np.array([w.start]))[0, 0])
            self._in_stroke(f"{name}: its top", centre + abs(w.amplitude))
            self._in_stroke(f"{name}: its bottom", centre - abs(w.amplitude))
            if w.peak_speed() > self.max_speed:
                raise ParameterError(
                    f"{name}: peak speed up to {w.peak_speed():.3g} m/s exceeds "
                    f"trajectory.max_speed = {self.max_speed:g} m/s (a smaller amplitude or "
                    "frequency, or a longer ramp)")

    def _in_stroke(self, name: str, y: float) -> None:
        if abs(y) > self.half_stroke:
            raise ParameterError(f"{name} = {y:g} m: outside the stroke "
                                 f"[{-self.half_stroke:g}, {self.half_stroke:g}] m")

    def evaluate(self, t) -> np.ndarray:
        """(y_d, v_d, a_d, j_d) at times t [s]: an array of shape (4,) + t.shape (the
        moves, and each wave added inside its span)."""
        out = self._baseline(t)
        if self.waves:
            flat = np.asarray(t, float).ravel()
            view = out.reshape(4, -1)
            for w in self.waves:
                inside = (flat > w.start) & (flat < w.start + w.duration)
                if inside.any():
                    view[:, inside] += w.evaluate(flat[inside])
        return out

    def _baseline(self, t) -> np.ndarray:
        """(y_d, v_d, a_d, j_d) of the moves alone at times t [s].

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
        spans = sorted([(m.start, m.start + m.duration, m.target) for m in self.moves]
                       + [(w.start, w.start + w.duration, None) for w in self.waves])
        for start, end, target in spans:
            if start > t0:
                phases.append((t0, start, y))
            t0, y = end, (y if target is None else target)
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
                           "to": format_quantity(m.target, "m")} for m in self.moves],
                **({"waves": [{k: v for k, v in (
                    ("start", format_quantity(w.start, "s")),
                    ("duration", format_quantity(w.duration, "s")),
                    ("amplitude", format_quantity(w.amplitude, "m")),
                    ("frequency", format_quantity(w.frequency, "Hz")),
                    ("frequency_end", None if w.frequency_end is None
                     else format_quantity(w.frequency_end, "Hz")),
                    ("ramp", format_quantity(w.ramp, "s"))) if v is not None}
                    for w in self.waves]} if self.waves else {})}

    @classmethod
    def from_dict(cls, data: dict, *, half_stroke: float) -> "Trajectory":
        """Read ``{start, end, max_speed, moves = [{start, duration, to}, ...]}`` (TOML)."""
        allowed = {"start", "end", "max_speed", "moves", "waves"}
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
        waves = []
        keys = {"start", "duration", "amplitude", "frequency", "frequency_end", "ramp"}
        for i, w in enumerate(data.get("waves", [])):
            name = f"trajectory.waves[{i}]"
            if not isinstance(w, dict) or not {"start", "duration", "amplitude",
                                               "frequency"} <= set(w) <= keys:
                raise ParameterError(f"{name}: expected the keys start, duration, amplitude, "
                                     "frequency and optionally frequency_end (a chirp), ramp")
            waves.append(Wave(
                parse_quantity(f"{name}.start", w["start"], "s"),
                parse_quantity(f"{name}.duration", w["duration"], "s"),
                parse_quantity(f"{name}.amplitude", w["amplitude"], "m"),
                parse_quantity(f"{name}.frequency", w["frequency"], "Hz"),
                None if "frequency_end" not in w else
                parse_quantity(f"{name}.frequency_end", w["frequency_end"], "Hz"),
                parse_quantity(f"{name}.ramp", w.get("ramp", 0.5), "s")))
        return cls(start_position=parse_quantity("trajectory.start", data["start"], "m"),
                   moves=tuple(moves), end=parse_quantity("trajectory.end", data["end"], "s"),
                   max_speed=parse_quantity("trajectory.max_speed", data["max_speed"], "m/s"),
                   half_stroke=half_stroke, waves=tuple(waves))
