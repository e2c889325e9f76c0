"""The interface of each FMU, declared once: its variables, their units and meaning.

Both the slaves (which register them with pythonfmu) and the exporter (which writes
their units into ``modelDescription.xml``) read these tables; the drive's outputs come
from the recorded signals (``loop/signals.py``), its parameters from the bench's fields
(``params.py``: unit, range, meaning), so a new signal or bench field appears in the FMU
without an edit here.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from pneumadrive.engine.loop.signals import CONTROL_SIGNALS, SIGNALS
from pneumadrive.params import _SECTIONS, Bench, _Section


@dataclass(frozen=True)
class Var:
    """One FMU variable: ``kind`` Real, Integer or Boolean; ``causality`` input, output
    or parameter; ``key`` what the slave reads or writes (a signal, a bench field)."""

    name: str
    kind: str
    causality: str
    unit: str = "1"
    doc: str = ""
    start: float | int | bool | None = None
    lo: float | None = None
    hi: float | None = None
    key: str = ""


_SIGNAL = {s.name: s for s in SIGNALS.slots + CONTROL_SIGNALS.slots}
#: the true signals a drive FMU outputs (every recorded signal but the friction law's
#: internal state and the commands, which are its inputs)
DRIVE_TRUE = tuple(s.name for s in SIGNALS.slots if s.name not in ("z", "u_P", "u_N"))
MEASURED = ("y_meas", "v_meas", "a_meas", "p_P_meas", "p_N_meas")
REFERENCE = ("y_d", "v_d", "a_d", "j_d")
_REFERENCE_DOC = {"j_d": ("m/s^3", "desired jerk")}


def _signal(name: str, causality: str, *, kind: str | None = None, start=None,
            rename: str | None = None) -> Var:
    unit, doc = ((_SIGNAL[name].unit, _SIGNAL[name].doc) if name in _SIGNAL
                 else _REFERENCE_DOC[name])
    if kind is None:
        kind = "Integer" if name in ("mode", "ctrl_mode") else "Real"
    return Var(rename or name, kind, causality, unit, doc, start=start, key=name)


def bench_parameters(bench: Bench) -> tuple[Var, ...]:
    """Every numeric field of the bench as a parameter ``section.field``, with its unit,
    allowed range and meaning; its start value the bench's."""
    out = []

    def walk(section: _Section, prefix: str) -> None:
        for f in fields(section):
            value = getattr(section, f.name)
            if isinstance(value, _Section):
                walk(value, prefix)
                continue
            m = f.metadata
            if "unit" not in m or value is None or isinstance(value, bool):
                continue
            lo, hi = float(m["lo"]), float(m["hi"])
            out.append(Var(f"{prefix}.{f.name}", "Real", "parameter", m["unit"],
                           m.get("doc", ""), start=float(value),
                           lo=lo if lo > -float("inf") else None,
                           hi=hi if hi < float("inf") else None,
                           key=f"{prefix}.{f.name}"))

    for name in _SECTIONS:
        walk(getattr(bench, name), name)
    return tuple(out)


def drive_variables(bench: Bench, *, position: float, seeded: bool, seed: int) -> tuple[Var, ...]:
    """The drive FMU: inputs the commands; outputs the true signals and the measured
    ones; parameters the bench, the initial position and (with the bench's sensors) the
    noise seed."""
    out = [_signal("u_P", "input", start=0.0), _signal("u_N", "input", start=0.0)]
    out += [_signal(n, "output") for n in DRIVE_TRUE + MEASURED]
    out += bench_parameters(bench)
    out.append(Var("initial.position", "Real", "parameter", "m",
                   "initial carriage position, at rest at the rest pressures", start=position,
                   key="initial.position"))
    if seeded:
        out.append(Var("sensors.seed", "Integer", "parameter", "1",
                       "seed of the measurement chain's noise", start=int(seed),
                       key="sensors.seed"))
    return tuple(out)


def controller_variables() -> tuple[Var, ...]:
    """The controller FMU: inputs the measurement (named as the drive FMU's measured
    outputs, to connect by name) and the reference; outputs the commands, the
    supervisor's mode and pressure references, and the reference it used."""
    out = [_signal(n, "input", start=0.0) for n in MEASURED]
    out += [_signal(n, "input", start=0.0) for n in REFERENCE]
    out += [_signal("u_P", "output"), _signal("u_N", "output"),
            _signal("ctrl_mode", "output"),
            _signal("p_P_d", "output"), _signal("p_N_d", "output")]
    out += [_signal(n, "output", rename=f"reference.{n}") for n in REFERENCE]
    out.append(Var("use_scenario_trajectory", "Boolean", "parameter", "1",
                   "true: follow the scenario's trajectory (the reference inputs are "
                   "ignored); false: follow the reference inputs", start=False,
                   key="use_scenario_trajectory"))
    return tuple(out)


def closed_loop_variables(*, seeded: bool, seed: int) -> tuple[Var, ...]:
    """The closed-loop FMU (drive, chain and controller in one): no inputs; outputs the
    drive's true and measured signals, the commands, the supervisor's mode and pressure
    references and the reference; a parameter the noise seed (with the bench's
    sensors)."""
    out = [_signal(n, "output") for n in DRIVE_TRUE + MEASURED]
    out += [_signal("u_P", "output"), _signal("u_N", "output"),
            _signal("ctrl_mode", "output"),
            _signal("p_P_d", "output"), _signal("p_N_d", "output")]
    out += [_signal(n, "output", rename=f"reference.{n}") for n in REFERENCE]
    if seeded:
        out.append(Var("sensors.seed", "Integer", "parameter", "1",
                       "seed of the measurement chain's noise", start=int(seed),
                       key="sensors.seed"))
    return tuple(out)


# --- SI base units of the unit spellings, for FMI's UnitDefinitions ---------------------
_BASE = {
    "m": {"m": 1}, "kg": {"kg": 1}, "s": {"s": 1}, "K": {"K": 1}, "A": {"A": 1},
    "Pa": {"kg": 1, "m": -1, "s": -2}, "N": {"kg": 1, "m": 1, "s": -2},
    "J": {"kg": 1, "m": 2, "s": -2}, "W": {"kg": 1, "m": 2, "s": -3}, "Hz": {"s": -1},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
}


def base_units(unit: str) -> dict[str, int]:
    """The SI base exponents of a unit spelt as in params.py: ``"N s/m"`` ->
    {kg: 1, s: -1}; ``"m^3/(s Pa)"``, ``"J/(kg K)"``, ``"1/s"``, ``"1"`` (dimensionless).
    Raises ValueError for a symbol it does not know."""
    num, _, den = unit.partition("/")
    exps: dict[str, int] = {}
    for part, sign in ((num, 1), (den, -1)):
        for token in part.replace("(", " ").replace(")", " ").split():
            sym, _, power = token.partition("^")
            if sym == "1" and not power:
                continue
            if sym not in _BASE:
                raise ValueError(f"unit {unit!r}: unknown symbol {sym!r}")
            p = int(power) if power else 1
            for base, e in _BASE[sym].items():
                exps[base] = exps.get(base, 0) + sign * p * e
    return {k: v for k, v in exps.items() if v}
