"""Faults injected into a closed-loop run, and the guard that detects implausible
measurements (MODEL.md section 7).

A scenario's ``[[faults]]`` array of tables lists them; each has a ``target`` (what
fails), a ``shape`` (how), a ``start`` time and an optional ``end`` (a fault is present
on the samples k Ts in [start, end)):

============  =====================  =======================================================
target        shapes                 meaning (fields)
============  =====================  =======================================================
supply        drop, ramp, loss       P_S falls to ``level`` [Pa] at once (drop), linearly
                                     over ``duration`` [s] (ramp), or to P_E (loss, over
                                     ``duration``, default at once); needs an analytic flow
                                     map (a measured map holds one supply pressure)
position,     stuck, dropout, spike, the sensor's reading: frozen at its value at the start
velocity,     drift, noise           (stuck); the reading of 0 V (dropout: the
pressure_p,                          potentiometer's low end, 0 m/s, 0 Pa); plus ``level``
pressure_n                           one sample every ``period`` [s] (spike); plus ``rate``
                                     times the time since the start (drift); plus ``level``
                                     times a standard normal draw of (``seed``, sample)
                                     (noise). The acceleration is differentiated from the
                                     faulty velocity (bench chain).
valve_p,      stuck, blocked         the spool seizes where it is (stuck: commands no
valve_n                              longer move it); the line to the chamber is blocked (no
                                     flow in or out, leakage included)
load          step                   an external force ``level`` [N] along +y on the
                                     carriage
============  =====================  =======================================================

The faults act inside the compiled kernels (:mod:`pneumadrive.faults.kernels`), on every
path (the compiled loop, the generic path, an open-loop run, the stepped Drive, a drive
FMU): the plant's record is changed at the sample (P_S, F_ext, a chamber's flow gain),
the spool's state at a seizure, the readings inside the measurement chain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.layout import Record, Slot
from pneumadrive.units import parse_quantity

SENSOR_SHAPES = ("stuck", "dropout", "spike", "drift", "noise")
#: target -> its shapes (the codes of the kernels are the indices)
TARGETS = {
    "supply": ("drop", "ramp", "loss"),
    "position": SENSOR_SHAPES,
    "velocity": SENSOR_SHAPES,
    "pressure_p": SENSOR_SHAPES,
    "pressure_n": SENSOR_SHAPES,
    "valve_p": ("stuck", "blocked"),
    "valve_n": ("stuck", "blocked"),
    "load": ("step",),
}
TARGET_CODE = {name: i for i, name in enumerate(TARGETS)}
#: the unit of a sensor's reading (level of a spike or noise; rate of a drift per second)
SENSOR_UNIT = {"position": "m", "velocity": "m/s", "pressure_p": "Pa", "pressure_n": "Pa"}
_RATE_UNIT = {"position": "m/s", "velocity": "m/s^2", "pressure_p": "Pa/s",
              "pressure_n": "Pa/s"}
_KEYS = ("target", "shape", "start", "end", "level", "rate", "duration", "period", "seed")

FAULT = Record("fault", (
    Slot("target", "1", "TARGETS' index", kind="i8"),
    Slot("shape", "1", "the index of the shape in TARGETS[target]", kind="i8"),
    Slot("k_start", "1", "first sample with the fault", kind="i8"),
    Slot("k_end", "1", "first sample without it again", kind="i8"),
    Slot("level", "1", "supply level [Pa], spike or noise [the reading's unit], load [N]"),
    Slot("rate", "1", "a drift's rate [the reading's unit / s]"),
    Slot("ramp_samples", "1", "a supply ramp's length in samples", kind="i8"),
    Slot("period_samples", "1", "samples between spikes", kind="i8"),
    Slot("seed", "1", "a noise fault's seed", kind="i8"),
    Slot("base", "1", "the target's nominal value (P_S [Pa], F_ext [N])"),
    Slot("low", "1", "a sensor's reading at 0 V"),
    Slot("on", "1", "the fault acted at the last sample", kind="?"),
    Slot("held", "1", "a stuck sensor's reading or a seized spool's position"),
))


@dataclass(frozen=True)
class Fault:
    """One injected fault (see the module's table)."""

    target: str
    shape: str
    start: float
    end: float = math.inf
    level: float | None = None
    rate: float | None = None
    duration: float = 0.0
    period: float = 0.1
    seed: int = 0

    @classmethod
    def from_dict(cls, data: dict, index: int = 0) -> "Fault":
        """A fault from its TOML table (``faults[index]`` in the messages)."""
        where = f"faults[{index}]"
        if not isinstance(data, dict):
            raise ParameterError(f"{where}: expected a table with target, shape, start")
        unknown = sorted(set(data) - set(_KEYS))
        if unknown:
            raise ParameterError(f"{where}.{unknown[0]}: unknown key; allowed: "
                                 f"{', '.join(_KEYS)}")
        target = data.get("target")
        if not isinstance(target, str) or target not in TARGETS:
            raise ParameterError(f"{where}.target = {target!r}: must be one of "
                                 f"{', '.join(TARGETS)}")
        shape = data.get("shape")
        if not isinstance(shape, str) or shape not in TARGETS[target]:
            raise ParameterError(f"{where}.shape = {shape!r}: a {target} fault is one of "
                                 f"{', '.join(TARGETS[target])}")
        if "start" not in data:
            raise ParameterError(f"{where}.start: missing (the fault's start time [s])")
        start = parse_quantity(f"{where}.start", data["start"], "s")
        end = parse_quantity(f"{where}.end", data["end"], "s") if "end" in data else math.inf
        if not (math.isfinite(start) and start >= 0.0):
            raise ParameterError(f"{where}.start = {start!r} s: must be finite and >= 0")
        if not end > start:
            raise ParameterError(f"{where}.end = {end!r} s: must be > start = {start:g} s")
        level = rate = None
        duration, period = 0.0, 0.1
        if target == "supply":
            if shape != "loss":
                level = _need(data, where, "level", "Pa", target, shape)
            if shape in ("ramp", "loss"):
                duration = parse_quantity(f"{where}.duration", data.get("duration", 0.0), "s")
                if not (math.isfinite(duration) and duration >= 0.0) or (
                        shape == "ramp" and duration <= 0.0):
                    raise ParameterError(f"{where}.duration = {duration!r} s: must be finite "
                                         f"and {'> 0' if shape == 'ramp' else '>= 0'}")
        elif target == "load":
            level = _need(data, where, "level", "N", target, shape)
        elif target in SENSOR_UNIT:
            unit = SENSOR_UNIT[target]
            if shape in ("spike", "noise"):
                level = _need(data, where, "level", unit, target, shape)
                if shape == "noise" and level < 0.0:
                    raise ParameterError(f"{where}.level = {level!r} {unit}: a noise's "
                                         "standard deviation must be >= 0")
            if shape == "spike":
                period = parse_quantity(f"{where}.period", data.get("period", 0.1), "s")
                if not (math.isfinite(period) and period > 0.0):
                    raise ParameterError(f"{where}.period = {period!r} s: must be finite and > 0")
            if shape == "drift":
                rate = _need(data, where, "rate", _RATE_UNIT[target], target, shape)
        seed = data.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ParameterError(f"{where}.seed = {seed!r}: expected an integer in [0, 2^63)")
        given = {k for k in data if k not in ("target", "shape", "start", "end", "seed")}
        used = {"level": level is not None, "rate": rate is not None,
                "duration": shape in ("ramp", "loss"), "period": shape == "spike"}
        for key in sorted(given):
            if not used[key]:
                raise ParameterError(f"{where}.{key}: not a field of a {target} {shape} fault")
        return cls(target, shape, start, end, level, rate, duration, period, seed)

    def to_dict(self) -> dict:
        """The fault as its TOML table (what :meth:`from_dict` reads back)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None or (f.name == "end" and value == math.inf):
                continue
            if f.name in ("duration", "period", "seed") and value == f.default:
                continue
            out[f.name] = value
        return out

    def describe(self) -> str:
        """A short label: ``"position stuck at 3 s"``."""
        text = f"{self.target} {self.shape} at {self.start:g} s"
        return text + (f" until {self.end:g} s" if math.isfinite(self.end) else "")


def _need(data, where, key, unit, target, shape) -> float:
    if key not in data:
        raise ParameterError(f"{where}.{key}: missing; a {target} {shape} fault needs it [{unit}]")
    value = parse_quantity(f"{where}.{key}", data[key], unit)
    if not math.isfinite(value):
        raise ParameterError(f"{where}.{key} = {value!r} {unit}: must be finite")
    return value


def parse_faults(value) -> tuple[Fault, ...]:
    """The ``[[faults]]`` array of a scenario."""
    if value is None:
        return ()
    if isinstance(value, dict):
        value = [value]
    if not isinstance(value, list):
        raise ParameterError(f"faults = {value!r}: expected an array of tables ([[faults]])")
    if len(value) > 64:
        raise ParameterError(f"faults: {len(value)} faults; at most 64")
    return tuple(Fault.from_dict(item, i) for i, item in enumerate(value))


def check_faults(faults, bench, flow_name: str) -> None:
    """Refuse what is not a Fault, and what the bench cannot carry: a supply fault on a
    measured flow map, a supply level outside [P_E, P_S]."""
    for i, f in enumerate(faults):
        if not isinstance(f, Fault):
            raise ParameterError(f"faults[{i}]: expected a Fault (pneumadrive.Fault, "
                                 f"pneumadrive.fault_case), got {type(f).__name__}")
    su = bench.supply
    for i, f in enumerate(faults):
        if f.target != "supply":
            continue
        if flow_name == "table":
            raise ParameterError(f"faults[{i}]: a supply fault needs an analytic flow model; "
                                 "a measured flow map (flow.map_file) holds one supply pressure")
        if f.level is not None and not su.exhaust_pressure <= f.level <= su.supply_pressure:
            raise ParameterError(f"faults[{i}].level = {f.level:g} Pa: a supply fault's level "
                                 f"must be in [{su.exhaust_pressure:g}, {su.supply_pressure:g}] Pa "
                                 "(supply.exhaust_pressure to supply_pressure)")


def _samples(t: float, sample_time: float) -> int:
    """The first sample k with k Ts >= t (t a little below a sample is that sample)."""
    if math.isinf(t):
        return 2**62
    return int(math.ceil(t / sample_time - 1e-9))


def pack_faults(faults, bench, sample_time: float) -> np.ndarray:
    """The faults as the kernels read them: an array of FAULT records."""
    table = np.zeros(len(faults), dtype=FAULT.dtype)
    su = bench.supply
    for i, f in enumerate(faults):
        row = table[i]
        row["target"] = TARGET_CODE[f.target]
        row["shape"] = TARGETS[f.target].index(f.shape)
        row["k_start"] = _samples(f.start, sample_time)
        row["k_end"] = max(_samples(f.end, sample_time), row["k_start"] + 1)
        level = f.level
        if f.target == "supply":
            row["base"] = su.supply_pressure
            if f.shape == "loss":
                level = su.exhaust_pressure
        elif f.target == "load":
            row["base"] = bench.external_force
        row["level"] = 0.0 if level is None else level
        row["rate"] = 0.0 if f.rate is None else f.rate
        row["ramp_samples"] = int(round(f.duration / sample_time))
        row["period_samples"] = max(1, int(round(f.period / sample_time)))
        row["seed"] = f.seed
        row["low"] = -bench.cylinder.stroke / 2.0 if f.target == "position" else 0.0
    return table


#: the faults of a run without any: the kernels are then compiled without their hooks
NO_FAULTS = None

#: one case of every target and shape, for the fault tests and the README's table: each
#: a ``[[faults]]`` table without its start (given when a case is used)
CASES = {
    "supply drop to 4 bar": {"target": "supply", "shape": "drop", "level": "4 bar"},
    "supply ramp to 3 bar in 2 s": {"target": "supply", "shape": "ramp", "level": "3 bar",
                                    "duration": "2 s"},
    "supply loss": {"target": "supply", "shape": "loss"},
    "valve P stuck": {"target": "valve_p", "shape": "stuck"},
    "valve P blocked": {"target": "valve_p", "shape": "blocked"},
    "valve N stuck": {"target": "valve_n", "shape": "stuck"},
    "valve N blocked": {"target": "valve_n", "shape": "blocked"},
    "load step 200 N": {"target": "load", "shape": "step", "level": "200 N"},
}
_SENSOR_CASES = {
    "position": {"spike": "5 mm", "drift": "1 mm/s", "noise": "0.5 mm"},
    "velocity": {"spike": "0.2 m/s", "drift": "0.05 m/s^2", "noise": "0.02 m/s"},
    "pressure_p": {"spike": "1 bar", "drift": "20 kPa/s", "noise": "10 kPa"},
    "pressure_n": {"spike": "1 bar", "drift": "20 kPa/s", "noise": "10 kPa"},
}
for _target, _values in _SENSOR_CASES.items():
    for _shape in SENSOR_SHAPES:
        _case = {"target": _target, "shape": _shape}
        if _shape in ("spike", "noise"):
            _case["level"] = _values[_shape]
        elif _shape == "drift":
            _case["rate"] = _values["drift"]
        CASES[f"{_target.replace('_', ' ')} {_shape}"] = _case


def case(name: str, start: float | str, **more) -> Fault:
    """The fault of :data:`CASES` ``name`` starting at ``start`` [s] (``more``: other
    fields, e.g. ``end``)."""
    if not isinstance(name, str) or name not in CASES:
        raise ParameterError(f"fault case {name!r}: must be one of {', '.join(CASES)}")
    return Fault.from_dict({**CASES[name], "start": start, **more})


fault_case = case  # the public name (pneumadrive.fault_case)

from pneumadrive.faults.guard import GUARD_REASONS, Guard, pack_guard  # noqa: E402

__all__ = ["CASES", "FAULT", "Fault", "case", "fault_case", "GUARD_REASONS", "Guard", "NO_FAULTS", "SENSOR_SHAPES", "TARGETS",
           "check_faults", "pack_faults", "pack_guard", "parse_faults"]
