"""Desired trajectories: C3 point-to-point moves, constant-speed ramps, sines and chirps,
and static phases.

Each move follows the 7th-degree polynomial s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6
- 20 tau^7, whose velocity, acceleration and jerk are zero at both ends: y_d, v_d, a_d
and j_d = da_d/dt are continuous (C3), as the position law (Eq. 19) needs. A ramp (a move
with a ``blend``) runs at constant speed between a start and a stop of ``blend`` seconds
each, over which the *velocity* follows s: one point of a Stribeck curve per ramp. A
reference read from a CSV file (:class:`RecordedReference`) holds its samples' static
phases exactly and interpolates between them by a 7th-degree spline with v, a, j zero at
each end: C3 too. A wave (a
sine, or a chirp whose frequency sweeps linearly) oscillates about the position it
starts from, faded in and out by the same polynomial over ``ramp`` seconds, so that it
too is C3: the excitation a calibration test wants across frequencies. Outside moves
and waves the trajectory is static (v_d = 0 exactly).
"""

from __future__ import annotations

import csv
import gzip
import hashlib
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.io.files import check_file
from pneumadrive.units import format_quantity, parse_quantity

# the profile's peak of ds/dtau, at tau = 1/2
PEAK_RATE = 35.0 / 16.0


@dataclass(frozen=True)
class Move:
    """A point-to-point move starting at ``start`` [s], lasting ``duration`` [s], to
    ``target`` [m]: the polynomial s over the whole move, or with ``blend`` [s] a
    constant-speed ramp, the velocity rising by s over ``blend``, constant, and falling by
    s over the last ``blend`` (speed ``|target - y0| / (duration - blend)``)."""

    start: float
    duration: float
    target: float
    blend: float | None = None

    def speed(self, y0: float) -> float:
        """The peak speed [m/s] of the move from y0 (a ramp's cruise speed)."""
        d = abs(self.target - y0)
        if self.blend is None:
            return PEAK_RATE * d / self.duration
        return d / (self.duration - self.blend)

    def evaluate(self, t, y0: float) -> np.ndarray:
        """(y, v, a, j) at times t inside the move (start < t < start + duration), from y0."""
        d = self.target - y0
        if self.blend is None:
            tau = (t - self.start) / self.duration
            T = self.duration
            return np.stack([
                y0 + d * tau**4 * (35 - 84 * tau + 70 * tau**2 - 20 * tau**3),
                d / T * tau**3 * (140 - 420 * tau + 420 * tau**2 - 140 * tau**3),
                d / T**2 * tau**2 * (420 - 1680 * tau + 2100 * tau**2 - 840 * tau**3),
                d / T**3 * tau * (840 - 5040 * tau + 8400 * tau**2 - 4200 * tau**3)])
        T, speed = self.blend, d / (self.duration - self.blend)
        tt = t - self.start
        out = np.empty((4, tt.size))
        out[0] = y0 + speed * (tt - 0.5 * T)   # cruising
        out[1] = speed
        out[2:] = 0.0
        for inside, tau, sign, base in (
                (tt < T, tt / T, 1.0, y0),
                (tt > self.duration - T, (self.duration - tt) / T, -1.0, self.target)):
            x = tau[inside]
            # the velocity speed s(x); the position its integral 7x^5 - 14x^6 + 10x^7 - 2.5x^8
            out[0, inside] = base + sign * speed * T * x**5 * (7 - 14 * x + 10 * x**2
                                                                - 2.5 * x**3)
            out[1, inside] = speed * x**4 * (35 - 84 * x + 70 * x**2 - 20 * x**3)
            out[2, inside] = sign * speed / T * x**3 * (140 - 420 * x + 420 * x**2
                                                        - 140 * x**3)
            out[3, inside] = speed / T**2 * x**2 * (420 - 1680 * x + 2100 * x**2
                                                    - 840 * x**3)
        return out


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


#: a recorded reference's samples within this of a hold's first are held [m]: 0, a held
#: setpoint repeats exactly (a tolerance would end each hold a few samples late, where
#: a move's polynomial rises as tau^4)
HOLD_TOLERANCE = 0.0
#: a hold shorter than this is part of the motion, not a static phase [s]
MIN_HOLD = 0.05
#: a recorded reference's spline has a knot every this many samples (a least-squares fit
#: through them: the samples' last bits do not become jerk)
KNOT_SAMPLES = 10
#: the largest reference file read [bytes]
REFERENCE_LIMIT = 200 * 2**20


class RecordedReference:
    """A desired position read from a CSV file (optionally gzip-compressed) whose header
    has ``t [s]`` and ``y_d [m]`` (the names ``pneumadrive run`` writes: a run's
    ``timeseries.csv`` is one; other columns are ignored).

    Times are shifted to start at 0 and must increase. The file starts and ends at rest:
    where the samples stay within :data:`HOLD_TOLERANCE` of a value for at least
    :data:`MIN_HOLD` the reference is static at that value exactly (v_d = a_d = j_d = 0);
    between such holds it is a 7th-degree B-spline from hold to hold with v, a and j zero
    at both ends, fitted to the samples by least squares on a knot every
    :data:`KNOT_SAMPLES` samples, so that y_d is C3 as the position law needs and the
    samples' last bits do not become jerk. After the file it holds its last value.
    """

    def __init__(self, path: str | Path, times=None, values=None):
        self.path = str(path)
        if times is None:
            times, values = _read_reference(Path(path))
        t = np.asarray(times, float)
        y = np.asarray(values, float)
        self.times, self.values = t - t[0], y
        self.digest = hashlib.sha256(self.times.tobytes() + y.tobytes()).hexdigest()
        self._segment()

    def _segment(self) -> None:
        t, y = self.times, self.values
        holds, i, n = [], 0, t.size
        while i < n:  # maximal runs within the tolerance of their first sample
            j = i
            while j + 1 < n and abs(y[j + 1] - y[i]) <= HOLD_TOLERANCE:
                j += 1
            if t[j] - t[i] >= MIN_HOLD and j > i:
                holds.append((i, j))
            i = j + 1
        where = f"trajectory.file = {self.path!r}"
        if not holds or holds[0][0] != 0:
            raise ParameterError(f"{where}: the reference must start at rest (its first "
                                 f"{MIN_HOLD:g} s at one value)")
        if holds[-1][1] != n - 1:
            raise ParameterError(f"{where}: the reference must end at rest (its last "
                                 f"{MIN_HOLD:g} s at one value)")
        self.static = [(float(t[a]), float(t[b]), float(y[a])) for a, b in holds]
        spacing = KNOT_SAMPLES * float(np.median(np.diff(t)))
        self.splines = []  # (t0, t1, BSpline) of each motion between holds
        for (a0, b0), (a1, _) in zip(holds, holds[1:]):
            self.splines.append(_motion_spline(t[b0:a1 + 1], y[b0:a1 + 1], y[a0], y[a1],
                                               spacing))

    def evaluate(self, t) -> np.ndarray:
        """(y, v, a, j) at times t (shape (4,) + t.shape)."""
        shape = np.shape(t)
        t = np.asarray(t, float).ravel()
        out = np.zeros((4, t.size))
        starts = np.array([p[0] for p in self.static])
        index = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(starts) - 1)
        out[0] = np.array([p[2] for p in self.static])[index]  # the last hold begun
        for t0, t1, spline in self.splines:
            inside = (t > t0) & (t < t1)
            if inside.any():
                x = t[inside]
                for d in range(4):
                    out[d, inside] = spline(x, nu=d)
        return out.reshape((4,) + shape)

    def peak_speed(self) -> float:
        """The largest ``|v_d|`` [m/s], on a grid four times finer than the samples."""
        peak = 0.0
        for t0, t1, spline in self.splines:
            grid = np.linspace(t0, t1, 4 * max(2, int(np.sum((self.times >= t0)
                                                              & (self.times <= t1)))))
            peak = max(peak, float(np.abs(spline(grid, nu=1)).max()))
        return peak

    def extent(self) -> tuple[float, float]:
        """(lowest, highest) y_d [m], the splines' overshoot included."""
        lo, hi = float(self.values.min()), float(self.values.max())
        for t0, t1, spline in self.splines:
            grid = spline(np.linspace(t0, t1, 4 * 64))
            lo, hi = min(lo, float(grid.min())), max(hi, float(grid.max()))
        return lo, hi

    def __eq__(self, other) -> bool:
        return isinstance(other, RecordedReference) and other.digest == self.digest

    def __hash__(self) -> int:
        return hash(self.digest)

    def __repr__(self) -> str:
        return (f"RecordedReference({self.path!r}: {self.times.size} samples over "
                f"{self.times[-1]:g} s)")


def _motion_spline(t, y, y0: float, y1: float, spacing: float):
    """(t0, t1, spline): the 7th-degree B-spline over [t[0], t[-1]], knots about
    ``spacing`` apart, that starts at y0 and ends at y1 with v, a and j zero (its first and
    last four coefficients equal to y0 and y1: at a clamped end the first three derivatives
    depend only on those) and fits the samples y(t) by least squares between. One knot
    interval is the moves' own polynomial step from y0 to y1."""
    from scipy.interpolate import BSpline
    from scipy.sparse.linalg import spsolve

    k = 7
    t0, t1 = float(t[0]), float(t[-1])
    pieces = max(1, int(round((t1 - t0) / spacing)))
    inner = np.linspace(t0, t1, pieces + 1)[1:-1]
    knots = np.concatenate([[t0] * (k + 1), inner, [t1] * (k + 1)])
    n = knots.size - k - 1
    coef = np.empty(n)
    coef[:4], coef[-4:] = y0, y1
    free = n - 8
    if free > 0:
        A = BSpline.design_matrix(np.clip(t, t0, t1), knots, k).tocsc()
        fixed = A[:, :4] @ coef[:4] + A[:, -4:] @ coef[-4:]
        B = A[:, 4:n - 4]
        normal = (B.T @ B).tocsc()
        coef[4:n - 4] = spsolve(normal, B.T @ (y - fixed))
    return t0, t1, BSpline(knots, coef, k, extrapolate=False)


def _read_reference(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """The (t, y_d) columns of a reference CSV, or a one-line error naming the file, the
    line and the column."""
    check_file(path, "reference", REFERENCE_LIMIT)
    raw = path.read_bytes()
    try:
        if raw[:2] == b"\x1f\x8b":
            raw = gzip.decompress(raw)
        text = raw.decode("utf-8")
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{path}: cannot read the reference ({exc})") from None
    rows = csv.reader(io.StringIO(text))
    header = [c.strip() for c in next(rows, [])]
    want = {"t [s]": None, "y_d [m]": None}
    for i, cell in enumerate(header):
        if cell in want:
            want[cell] = i
        elif cell.split(" [")[0] in ("t", "y_d"):
            raise ParameterError(f"{path}: column {cell!r}: expected "
                                 f"'{cell.split(' [')[0]} [{'s' if cell[0] == 't' else 'm'}]'")
    missing = [k for k, v in want.items() if v is None]
    if missing:
        raise ParameterError(f"{path}: no column '{missing[0]}'; a reference has the "
                             "columns 't [s]' and 'y_d [m]'")
    ti, yi = want["t [s]"], want["y_d [m]"]
    t, y = [], []
    for line, row in enumerate(rows, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        for name, i, into in (("t [s]", ti, t), ("y_d [m]", yi, y)):
            cell = row[i].strip() if i < len(row) else ""
            try:
                value = float(cell)
            except ValueError:
                raise ParameterError(f"{path}: line {line}, column '{name}': {cell!r} is "
                                     "not a number") from None
            if not math.isfinite(value):
                raise ParameterError(f"{path}: line {line}, column '{name}': {cell} is not "
                                     "finite")
            into.append(value)
        if len(t) > 1 and not t[-1] > t[-2]:
            raise ParameterError(f"{path}: line {line}: t = {t[-1]!r} s does not increase "
                                 f"(the line before has {t[-2]!r} s)")
    if len(t) < 3:
        raise ParameterError(f"{path}: {len(t)} samples; a reference needs at least 3")
    return np.array(t), np.array(y)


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
    recorded: RecordedReference | None = None  #: a reference read from a file

    def __post_init__(self) -> None:
        # a tuple whatever sequence was given: a Trajectory is frozen, hence a cache key
        object.__setattr__(self, "moves", tuple(self.moves))
        object.__setattr__(self, "waves", tuple(self.waves))
        if not self.end > 0:
            raise ParameterError(f"trajectory.end = {self.end:g} s: must be > 0")
        if not self.max_speed > 0:
            raise ParameterError(f"trajectory.max_speed = {self.max_speed:g} m/s: must be > 0")
        if self.recorded is not None:
            self._check_recorded()
            return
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
            if m.blend is not None and not 0.0 < m.blend <= m.duration / 2:
                raise ParameterError(f"{name}.blend = {m.blend:g} s: must be in (0, "
                                     f"duration / 2 = {m.duration / 2:g}] s")
            speed = m.speed(y)
            if speed > self.max_speed:
                least = (PEAK_RATE * abs(m.target - y) / self.max_speed if m.blend is None
                         else abs(m.target - y) / self.max_speed + m.blend)
                raise ParameterError(
                    f"{name}: peak speed {speed:.3g} m/s exceeds trajectory.max_speed = "
                    f"{self.max_speed:g} m/s (lengthen the move to >= {least:.3g} s)")
            y, t_free = m.target, m.start + m.duration
        self._check_waves()

    def _check_recorded(self) -> None:
        rec, where = self.recorded, f"trajectory.file = {self.recorded.path!r}"
        if self.moves or self.waves:
            raise ParameterError(f"{where}: a reference from a file has no moves or waves "
                                 "besides")
        if self.start_position != rec.static[0][2]:
            raise ParameterError(f"trajectory.start = {self.start_position:g} m: a "
                                 f"reference from a file starts at its first y_d, "
                                 f"{rec.static[0][2]:g} m")
        lo, hi = rec.extent()
        self._in_stroke(f"{where}: its lowest y_d", lo)
        self._in_stroke(f"{where}: its highest y_d", hi)
        speed = rec.peak_speed()
        if speed > self.max_speed:
            raise ParameterError(f"{where}: peak speed {speed:.3g} m/s exceeds "
                                 f"trajectory.max_speed = {self.max_speed:g} m/s")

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
        if self.recorded is not None:
            return self.recorded.evaluate(t)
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
            end = m.start + m.duration
            # inside: m.start < t < end; after: t >= end, until the next move begins
            i0 = starts[k]
            i1 = np.searchsorted(t, end, side="left")
            out[0][i1:max(i1, starts[k + 1])] = m.target
            out[:, i0:i1] = m.evaluate(t[i0:i1], y0)
            y0 = m.target
        if order is not None:
            back = np.empty_like(out)
            back[:, order] = out
            out = back
        return out.reshape((4,) + shape)

    def static_phases(self) -> list[tuple[float, float, float]]:
        """The static phases as (t_start, t_end, y) [s, s, m]."""
        if self.recorded is not None:  # its holds, the last until the end
            holds = list(self.recorded.static)
            first, last, y = holds[-1]
            holds[-1] = (first, max(last, self.end), y)
            return [(a, min(b, self.end), y) for a, b, y in holds if a < self.end]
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
        """The largest single move [m] (from a file: between two static phases)."""
        ys = [self.start_position] + [m.target for m in self.moves]
        if self.recorded is not None:
            ys = [p[2] for p in self.recorded.static]
        return max((abs(b - a) for a, b in zip(ys, ys[1:])), default=0.0)

    def to_dict(self) -> dict:
        """The trajectory as the data :meth:`from_dict` reads (values with units)."""
        if self.recorded is not None:
            return {"file": str(Path(self.recorded.path).resolve()),
                    "end": format_quantity(self.end, "s"),
                    "max_speed": format_quantity(self.max_speed, "m/s")}
        return {"start": format_quantity(self.start_position, "m"),
                "end": format_quantity(self.end, "s"),
                "max_speed": format_quantity(self.max_speed, "m/s"),
                "moves": [{"start": format_quantity(m.start, "s"),
                           "duration": format_quantity(m.duration, "s"),
                           "to": format_quantity(m.target, "m"),
                           **({} if m.blend is None else
                              {"blend": format_quantity(m.blend, "s")})}
                          for m in self.moves],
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
    def from_dict(cls, data: dict, *, half_stroke: float,
                  base: Path | None = None) -> "Trajectory":
        """Read ``{start, end, max_speed, moves = [{start, duration, to}, ...], waves}``
        (TOML). A move with ``blend`` is a constant-speed ramp, given its ``duration`` or
        its ``speed`` (the duration is then ``|to - y0| / speed + blend``). Or
        ``{file, max_speed, end}``: a :class:`RecordedReference` (a path relative to
        ``base``; ``end`` defaults to the file's last time)."""
        allowed = {"start", "end", "max_speed", "moves", "waves"}
        if not isinstance(data, dict):
            raise ParameterError("[trajectory]: expected a table")
        if "file" in data:
            unknown = sorted(set(data) - {"file", "end", "max_speed"})
            if unknown:
                raise ParameterError(f"trajectory.{unknown[0]}: not with trajectory.file "
                                     "(a reference from a file has file, max_speed, end)")
            if not isinstance(data["file"], str):
                raise ParameterError(f"trajectory.file = {data['file']!r}: expected a path")
            if "max_speed" not in data:
                raise ParameterError("trajectory.max_speed: missing value")
            path = Path(data["file"])
            rec = RecordedReference((base or Path.cwd()) / path if not path.is_absolute()
                                    else path)
            end = (parse_quantity("trajectory.end", data["end"], "s") if "end" in data
                   else float(rec.times[-1]))
            return cls(start_position=rec.static[0][2], moves=(), end=end,
                       max_speed=parse_quantity("trajectory.max_speed", data["max_speed"],
                                                "m/s"),
                       half_stroke=half_stroke, recorded=rec)
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ParameterError(f"trajectory.{unknown[0]}: unknown key; allowed: "
                                 f"{', '.join(sorted(allowed))}")
        for key in ("start", "end", "max_speed"):
            if key not in data:
                raise ParameterError(f"trajectory.{key}: missing value")
        moves = []
        y0 = parse_quantity("trajectory.start", data["start"], "m")
        for i, m in enumerate(data.get("moves", [])):
            name = f"trajectory.moves[{i}]"
            keys = set(m) if isinstance(m, dict) else set()
            if keys not in ({"start", "duration", "to"}, {"start", "duration", "to", "blend"},
                            {"start", "speed", "to", "blend"}):
                raise ParameterError(
                    f"{name}: expected the keys start, duration, to (a move), and blend for "
                    "a constant-speed ramp (or start, speed, to, blend)")
            target = parse_quantity(f"{name}.to", m["to"], "m")
            blend = (parse_quantity(f"{name}.blend", m["blend"], "s") if "blend" in m
                     else None)
            if "speed" in m:
                speed = parse_quantity(f"{name}.speed", m["speed"], "m/s")
                if not speed > 0:
                    raise ParameterError(f"{name}.speed = {speed:g} m/s: must be > 0")
                duration = abs(target - y0) / speed + blend
            else:
                duration = parse_quantity(f"{name}.duration", m["duration"], "s")
            moves.append(Move(parse_quantity(f"{name}.start", m["start"], "s"), duration,
                              target, blend))
            y0 = target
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
