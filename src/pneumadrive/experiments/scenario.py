"""Experiments described in TOML: bench, trajectory, controller, simulation, metrics.

A scenario is a file or the name of one shipped with the package (``paper-fig9``,
``paper-fig10``, ...). Its tables: ``[controller]`` (law and gains), ``[trajectory]``,
optional ``[sensors]`` (``chain = "bench"`` or ``"ideal"``, and the chain's parameters),
``[simulation]``, ``[identification]``, ``[metrics]``, ``[initial]`` and ``[paper]``
(the values the paper reports, for comparison); ``bench`` names a bench file (relative
to the scenario), ``"default"``, or is a table of the bench's sections.

A :class:`Scenario` is parsed and validated whole when it is loaded; it round-trips
through :meth:`Scenario.to_dict` / :meth:`Scenario.from_dict` and TOML, and
:meth:`Scenario.replace` changes any dotted parameter (``"bench.friction.static_force_pos"``,
``"controller.eps1"``, ``"sensors.seed"``, ``"trajectory.end"``, ``"metrics.settling_time"``,
...), with units. Every default is the one of its dataclass.
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

from pneumadrive.control.laws import LawGains, PositionGains, position_laws
from pneumadrive.control.model import ControlModel, IdentificationGrid, identify
from pneumadrive.control.supervisors import RobustParams, RobustSwitching, SwitchingParams
from pneumadrive.errors import ParameterError
from pneumadrive.faults import Fault, Guard, parse_faults
from pneumadrive.results.metrics import MetricOptions, compute_metrics
from pneumadrive.params import Bench, _q, _Section, default_bench
from pneumadrive.results.result import Result
from pneumadrive.sensing.sensors import SensorChain
from pneumadrive.engine.simulate import DEFAULT_SAMPLE_TIME, DEFAULT_SUBSTEPS, InitialState, simulate
from pneumadrive.io.tomlwrite import toml_text as _toml
from pneumadrive.trajectory import Trajectory
from pneumadrive.units import format_quantity, parse_quantity

def supervised_laws() -> dict[str, type]:
    """The supervised laws a scenario names with ``law``, by their class's ``name``
    (``switching``, ``robust``, ``settle``, and any registered supervisor with a class):
    the supervisor class, whose ``params_class`` gives the ``[controller]`` keys."""
    from pneumadrive.plugins import _REGISTRY, _load_builtins

    _load_builtins()
    return {p.extra["cls"].name: p.extra["cls"] for p in _REGISTRY["supervisor"].values()
            if "cls" in p.extra}


def _laws() -> tuple[str, ...]:
    """Every ``law`` a scenario may give: position control alone, or a supervised law."""
    return ("position",) + tuple(supervised_laws())


def _keys(law: str) -> tuple[str, ...]:
    """A supervised law's keys in ``[controller]``."""
    return tuple(f.name for f in fields(supervised_laws()[law].params_class))


def _switching_keys() -> tuple[str, ...]:
    """Every supervised law's keys."""
    return tuple(dict.fromkeys(k for law in supervised_laws() for k in _keys(law)))

_NAME = re.compile(r"[A-Za-z0-9._-]{1,100}")
CHAINS = ("bench", "ideal")
_TOP = ("name", "title", "description", "bench", "controller", "trajectory", "simulation",
        "identification", "metrics", "initial", "paper", "sensors", "faults", "guard",
        "plugins")


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files("pneumadrive") / "data" / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


# --- the controller -------------------------------------------------------------------

def _gain_fields(gains_cls: type[LawGains]) -> list[str]:
    return [f.name for f in fields(gains_cls) if "unit" in f.metadata]


def _law_keys(name: str) -> dict[str, str]:
    """A law's keys in a scenario file -> its gains' field names."""
    gains = position_laws()[name].plugin.extra["gains"]
    names = _gain_fields(gains)
    keys = {k: v for k, v in gains.aliases.items() if v in names}
    keys.update({n: n for n in names if n not in keys.values()})
    return keys


_BENCH_SECTIONS = tuple(f.name for f in fields(Bench) if f.name != "base_dir")


@dataclass(frozen=True)
class ControllerSpec:
    """The ``[controller]`` table, typed: the law, the position law and its gains, and
    the supervisor's parameters (``law = "switching"``: the paper's, SwitchingParams;
    ``law = "robust"``: RobustParams)."""

    law: str = "position"
    position_law: str = "linearising"
    gains: LawGains = field(default_factory=PositionGains)
    switching: SwitchingParams | RobustParams | None = None

    def __post_init__(self) -> None:
        if self.law not in _laws():
            raise ParameterError(f"controller.law = {self.law!r}: must be one of {_laws()}")
        laws = position_laws()
        if self.position_law not in laws:
            raise ParameterError(f"controller.position_law = {self.position_law!r}: must be "
                                 f"one of {tuple(laws)}")
        gains_cls = laws[self.position_law].plugin.extra["gains"]
        if not isinstance(self.gains, gains_cls):
            raise ParameterError(f"controller gains: expected {gains_cls.__name__} for "
                                 f"position_law = {self.position_law!r}")
        supervised = supervised_laws()
        if self.law in supervised:
            params_class = supervised[self.law].params_class
            if self.switching is None:
                object.__setattr__(self, "switching", params_class())
            elif not isinstance(self.switching, params_class):
                raise ParameterError(f"controller: law = {self.law!r} takes "
                                     f"{params_class.__name__}")
        if self.law == "position" and self.switching is not None:
            raise ParameterError("controller: switching parameters need a supervised law "
                                 f"({', '.join(supervised)})")

    @classmethod
    def from_dict(cls, table: dict) -> "ControllerSpec":
        if not isinstance(table, dict):
            raise ParameterError("[controller]: expected a table")
        law = table.get("law")
        if law not in _laws():
            raise ParameterError(f"controller.law = {law!r}: must be one of {_laws()}")
        name = table.get("position_law", "linearising")
        laws = position_laws()
        if name not in laws:
            raise ParameterError(f"controller.position_law = {name!r}: must be one of "
                                 f"{tuple(laws)} (a law of your own: register it, and list "
                                 "its module in plugins = [...] or an entry point)")
        keys = _law_keys(name)
        allowed = {"law", "position_law"} | set(keys)
        if name == "linearising":
            allowed.add("poles")
        supervised = supervised_laws()
        if law in supervised:
            allowed |= set(_keys(law))
        every = {"poles"} | set(_switching_keys()) | {k for n in laws for k in _law_keys(n)}
        for key in sorted(table):
            if key in allowed:
                continue
            if key in every:
                raise ParameterError(f"controller.{key}: not a gain of position_law = "
                                     f"{name!r} with law = {law!r}")
            raise ParameterError(f"controller.{key}: unknown key; allowed: "
                                 f"{', '.join(sorted(allowed))}")
        gains_cls = laws[name].plugin.extra["gains"]
        if "poles" in table:
            if any(k in table for k in ("k_y", "k_v", "k_a")):
                raise ParameterError("controller: give either poles or k_y, k_v, k_a, not both")
            gains = PositionGains.from_poles([parse_quantity("controller.poles", p, "1/s")
                                              for p in table["poles"]])
        else:
            gains = gains_cls.from_dict({keys[k]: table[k] for k in keys if k in table})
        switching = None
        if law in supervised:
            switching = supervised[law].params_class.from_dict(
                {k: table[k] for k in _keys(law) if k in table})
        return cls(law=law, position_law=name, gains=gains, switching=switching)

    def to_dict(self) -> dict:
        out: dict[str, Any] = {"law": self.law, "position_law": self.position_law}
        back = {v: k for k, v in _law_keys(self.position_law).items()}
        for key, value in self.gains.to_dict().items():
            out[back[key]] = value
        if self.switching is not None:
            out.update(self.switching.to_dict())
        return out

    def with_changes(self, **changes) -> "ControllerSpec":
        """A copy with keys of the ``[controller]`` table changed (validated)."""
        table = self.to_dict()
        if "position_law" in changes and changes["position_law"] != self.position_law:
            table = {k: v for k, v in table.items() if k in ("law",) + _switching_keys()}
        if "law" in changes and changes["law"] != self.law:
            keep = _keys(changes["law"]) if changes["law"] in supervised_laws() else ()
            switching = _switching_keys()
            table = {k: v for k, v in table.items() if k not in switching or k in keep}
        if "poles" in changes:
            table = {k: v for k, v in table.items() if k not in ("k_y", "k_v", "k_a")}
        if "eps1" in changes and "eps_back" not in changes \
                and isinstance(self.switching, SwitchingParams) \
                and self.switching.eps_back == 10.0 * self.switching.eps1:
            table.pop("eps_back", None)  # eps_back stays at its default, 10 eps1
        table.update(changes)
        return ControllerSpec.from_dict(table)

    def build(self, bench: Bench, model: ControlModel, sample_time: float):
        """The controller on the identified model."""
        position = position_laws()[self.position_law](bench, model, self.gains,
                                                    sample_time=sample_time)
        if self.law == "position":
            return position
        cls = supervised_laws()[self.law]
        params = {f.name: getattr(self.switching, f.name) for f in fields(cls.params_class)}
        if issubclass(cls, RobustSwitching):  # counts its windows in samples
            params["sample_time"] = sample_time
        return cls(position, **params)


# --- the other tables -----------------------------------------------------------------

@dataclass(frozen=True)
class PaperValues(_Section):
    """What the paper reports for the experiment (``[paper]``), for comparison."""

    section: ClassVar[str] = "paper"
    figure: str | None = None
    max_dynamic_error: float | None = _q("m", 0.0, 1.0, default=None)
    mean_static_error: float | None = _q("m", 0.0, 1.0, default=None)
    slip_events: tuple[float, ...] | None = None

    @classmethod
    def from_dict(cls, data: dict) -> "PaperValues":
        data = dict(data)
        slips = data.pop("slip_events", None)
        base = super(PaperValues, cls).from_dict(data)
        if slips is None:
            return base
        if not isinstance(slips, list):
            raise ParameterError("paper.slip_events: expected a list of times")
        return dataclasses.replace(base, slip_events=tuple(
            parse_quantity("paper.slip_events", x, "s") for x in slips))

    def to_dict(self) -> dict:
        out = {k: v for k, v in super().to_dict().items() if k != "slip_events"}
        if self.slip_events is not None:
            out["slip_events"] = [format_quantity(t, "s") for t in self.slip_events]
        return out


_INITIAL_UNITS = {"position": "m", "velocity": "m/s", "pressure_p": "Pa", "pressure_n": "Pa",
                  "temperature_p": "K", "temperature_n": "K"}


def _initial(table: dict) -> InitialState:
    if not isinstance(table, dict):
        raise ParameterError("[initial]: expected a table")
    for key in table:
        if key not in _INITIAL_UNITS:
            raise ParameterError(f"initial.{key}: unknown key; allowed: "
                                 f"{', '.join(_INITIAL_UNITS)}")
    return InitialState(**{k: parse_quantity(f"initial.{k}", v, _INITIAL_UNITS[k])
                           for k, v in table.items()})


def _initial_dict(initial: InitialState) -> dict:
    defaults = InitialState()
    return {f.name: format_quantity(getattr(initial, f.name), _INITIAL_UNITS[f.name])
            for f in fields(initial) if getattr(initial, f.name) != getattr(defaults, f.name)}


def _sensors(table) -> SensorChain:
    if not isinstance(table, dict):
        raise ParameterError("[sensors]: expected a table")
    table = dict(table)
    chain = table.pop("chain", "bench")
    if chain not in CHAINS:
        raise ParameterError(f"sensors.chain = {chain!r}: must be one of {CHAINS}")
    if "ideal" in table:
        raise ParameterError("sensors.ideal: use chain = \"ideal\" or \"bench\"")
    if chain == "ideal":
        if set(table) - {"seed"}:
            raise ParameterError(f"sensors.{sorted(set(table) - {'seed'})[0]}: not used with "
                                 "chain = \"ideal\"")
        return SensorChain.ideal_sensors()
    return SensorChain.from_dict(table)


def _sensors_dict(chain: SensorChain) -> dict:
    if chain.ideal:
        return {"chain": "ideal"}
    out = {"chain": "bench"}
    out.update({k: v for k, v in chain.to_dict().items() if k != "ideal"})
    out["seed"] = chain.seed
    return out


def _table(data: dict, key: str) -> dict:
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise ParameterError(f"[{key}]: expected a table")
    return table


# --- the scenario ---------------------------------------------------------------------

@dataclass(frozen=True)
class Scenario:
    """One experiment: the bench, the trajectory, the controller, the measurement chain,
    the simulation's sample time and step, the identification grid, the metrics' options,
    the initial state, and what the paper reports."""

    name: str
    title: str
    bench: Bench
    trajectory: Trajectory
    controller: ControllerSpec
    sample_time: float = DEFAULT_SAMPLE_TIME
    substeps: int = DEFAULT_SUBSTEPS
    identification: IdentificationGrid = field(default_factory=IdentificationGrid)
    metrics: MetricOptions = field(default_factory=MetricOptions)
    initial: InitialState = field(default_factory=InitialState)
    paper: PaperValues = field(default_factory=PaperValues)
    sensors: SensorChain = field(default_factory=SensorChain.ideal_sensors)
    description: str = ""
    faults: tuple[Fault, ...] = ()
    guard: Guard = field(default_factory=Guard)
    #: plug-in modules imported before the controller is read (module names, or .py
    #: files with absolute paths): :func:`pneumadrive.plugins.load_plugins`
    plugins: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        # the name becomes a folder under --out: a plain name, never a path
        if not (isinstance(self.name, str) and _NAME.fullmatch(self.name)
                and self.name not in (".", "..")):
            raise ParameterError(f"name = {self.name!r}: expected a plain name of letters, "
                                 "digits, '.', '_' and '-' (it names the run's folder)")
        import numbers

        if isinstance(self.sample_time, numbers.Real) and not isinstance(self.sample_time, bool):
            object.__setattr__(self, "sample_time", float(self.sample_time))  # np.float32 too
        if not (isinstance(self.sample_time, float) and 0.0 < self.sample_time <= 0.1):
            raise ParameterError(f"simulation.sample_time = {self.sample_time!r} s: allowed "
                                 "range (0, 0.1] s")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) \
                or not 1 <= self.substeps <= 10_000:
            raise ParameterError(f"simulation.substeps = {self.substeps!r}: expected an "
                                 "integer in [1, 10000]")
        if not isinstance(self.controller, ControllerSpec):
            raise ParameterError("controller: expected a ControllerSpec")

    # -- changes --
    def with_bench(self, bench: Bench) -> "Scenario":
        return dataclasses.replace(self, bench=bench)

    def with_controller(self, **changes) -> "Scenario":
        """A copy with ``[controller]`` keys changed, validated (``eps1="0.5 mm"``)."""
        return dataclasses.replace(self, controller=self.controller.with_changes(**changes))

    def with_sensors(self, sensors: SensorChain) -> "Scenario":
        return dataclasses.replace(self, sensors=sensors)

    def replace(self, **changes) -> "Scenario":
        """A copy with dotted parameters changed, values with or without units.

        None restores a table key's default; a bench section may drop its ``bench.``.

        Examples
        --------
        .. code-block:: python

            scn.replace(**{"bench.friction.static_force_pos": "160 N",
                           "controller.eps1": "0.5 mm", "sensors.seed": 3,
                           "trajectory.end": "30 s", "metrics.settling_time": "1 s"})
        """
        data = self.to_dict()
        bench_changes, controller_changes, fault_case = {}, {}, {}
        for dotted, value in changes.items():
            head, _, rest = dotted.partition(".")
            if head == "bench" and rest:
                bench_changes[rest] = value
            elif head in _BENCH_SECTIONS and rest:  # "friction.x" is "bench.friction.x"
                bench_changes[dotted] = value
            elif head == "controller" and rest and "." not in rest:
                controller_changes[rest] = value
            elif head in ("name", "title", "description") and not rest:
                data[head] = value
            elif head == "trajectory" and rest.startswith("moves"):
                _change_moves(data, dotted, value)
            elif head == "faults" and rest in ("case", "start"):
                fault_case[rest] = value
            elif dotted in ("guard.enabled", "guard.clamp") and isinstance(value, str):
                data.setdefault("guard", {})[rest] = _boolean(dotted, value)
            elif head in ("trajectory", "simulation", "identification", "metrics", "initial",
                          "paper", "sensors", "guard") and rest and "." not in rest:
                if value is None:  # back to the default
                    data.get(head, {}).pop(rest, None)
                else:
                    data.setdefault(head, {})[rest] = value
            else:
                raise ParameterError(f"{dotted}: unknown parameter; give a dotted name under "
                                     f"{', '.join(_TOP + _BENCH_SECTIONS)}")
        if fault_case:
            data["faults"] = _fault_case(fault_case, data.get("faults", []))
        if controller_changes:  # validated as a whole (eps_back's default, the law's keys)
            data["controller"] = self.controller.with_changes(**controller_changes).to_dict()
        if changes.get("sensors.chain") == "ideal":
            data["sensors"] = {"chain": "ideal"}
        bench = self.bench.replace(**bench_changes) if bench_changes else self.bench
        data.pop("bench")
        return _parse(data, bench=bench, base=self.bench.base_dir)

    # -- data --
    def to_dict(self) -> dict:
        """The scenario as plain data (a dict a TOML file holds), values with units."""
        sim = {"sample_time": format_quantity(self.sample_time, "s"), "substeps": self.substeps}
        out = {"name": self.name, "title": self.title}
        if self.description:
            out["description"] = self.description
        if self.plugins:
            out["plugins"] = list(self.plugins)
        out.update({
            "bench": self.bench.to_dict(),
            "controller": self.controller.to_dict(),
            "trajectory": self.trajectory.to_dict(),
            "simulation": sim,
            "identification": self.identification.to_dict(),
            "metrics": self.metrics.to_dict(),
            "sensors": _sensors_dict(self.sensors),
        })
        initial = _initial_dict(self.initial)
        if initial:
            out["initial"] = initial
        paper = self.paper.to_dict()
        if paper:
            out["paper"] = paper
        if self.faults:
            out["faults"] = [f.to_dict() for f in self.faults]
        guard = self.guard.to_dict()
        if self.guard != Guard():
            out["guard"] = guard
        return out

    @classmethod
    def from_dict(cls, data: dict, *, base: Path | None = None) -> "Scenario":
        """A scenario from plain data (what :meth:`to_dict` gives or a TOML file holds);
        ``base`` is the folder a bench file name is relative to."""
        return _parse(data, base=base)

    def to_toml(self, path: str | Path | None = None) -> str:
        """The scenario as TOML text, self-contained (the bench inline)."""
        text = _toml(self.to_dict())
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read a scenario file, or a shipped scenario by name."""
    path = Path(name_or_path)
    if not path.suffix and not path.exists():
        if str(name_or_path) not in builtin_scenarios():
            raise ParameterError(f"scenario {str(name_or_path)!r}: no such file, nor a built-in "
                                 f"scenario (built-in: {', '.join(builtin_scenarios())})")
        ref = resources.files("pneumadrive") / "data" / "scenarios" / f"{name_or_path}.toml"
        with resources.as_file(ref) as p:
            return _read(p)
    return _read(path)


def _read(path: Path) -> Scenario:
    from pneumadrive.io.files import read_text

    text = read_text(path, "scenario file")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None
    try:
        data.setdefault("name", path.stem)
        return _parse(data, base=path.resolve().parent)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def _bench(ref, base: Path | None) -> Bench:
    """``bench = "default"`` or a file name; or a ``[bench]`` table: a whole bench
    inline (every section), or sections laid over the default bench or over the bench
    file its ``file`` key names (``[bench.friction]`` with ``static_force_pos = "150
    N"``: that one value changed)."""
    if ref == "default":
        return default_bench()
    if isinstance(ref, dict):
        table = dict(ref)
        start = table.pop("file", None)
        if start is None and set(_BENCH_SECTIONS) <= set(table):
            return Bench.from_dict(table, base_dir=base)
        if start is not None and not isinstance(start, str):
            raise ParameterError(f"bench.file = {start!r}: expected \"default\" or a file name")
        bench = _bench(start or "default", base)
        changes = {}
        for section, values in table.items():
            if section not in _BENCH_SECTIONS:
                raise ParameterError(f"bench.{section}: unknown key; allowed: file, "
                                     f"{', '.join(_BENCH_SECTIONS)}")
            if not isinstance(values, dict):
                raise ParameterError(f"[bench.{section}]: expected a table of its values")
            changes.update({f"{section}.{key}": value for key, value in values.items()})
        return bench.replace(**changes) if changes else bench
    if isinstance(ref, str):
        return Bench.from_toml((base or Path.cwd()) / ref)
    raise ParameterError(f"bench = {ref!r}: expected \"default\", a file name or a table")


_MOVE = re.compile(r"trajectory\.moves(?:\[(\d+)\])?\.(start|duration|to|blend)")


def _change_moves(data: dict, dotted: str, value) -> None:
    """``trajectory.moves[i].KEY`` (one move) or ``trajectory.moves.KEY`` (every move),
    KEY start, duration or to."""
    match = _MOVE.fullmatch(dotted)
    moves = data.get("trajectory", {}).get("moves", [])
    if match is None:
        raise ParameterError(f"{dotted}: expected trajectory.moves[i].KEY or "
                             "trajectory.moves.KEY, KEY one of start, duration, to")
    index, key = match.groups()
    if index is not None and int(index) >= len(moves):
        raise ParameterError(f"{dotted}: the trajectory has {len(moves)} moves "
                             f"(index 0 to {len(moves) - 1})")
    targets = [moves[int(index)]] if index is not None else moves
    for move in targets:
        move[key] = value


def _boolean(dotted: str, value: str) -> bool:
    if value.strip().lower() in ("true", "1", "yes", "on"):
        return True
    if value.strip().lower() in ("false", "0", "no", "off"):
        return False
    raise ParameterError(f"{dotted} = {value!r}: expected true or false")


def _fault_case(changes: dict, current: list) -> list:
    """``faults.case`` (a name of :data:`pneumadrive.faults.CASES`, or ``none``) and
    ``faults.start`` [s]: the scenario's faults replaced by that one case (a campaign
    sweeps faults by name), or every fault's start moved."""
    from pneumadrive.faults import CASES

    name = changes.get("case")
    if name is None:
        if not current:
            raise ParameterError("faults.start: the scenario has no fault; give faults.case too")
        return [{**f, "start": changes["start"]} for f in current]
    if name == "none":
        return []
    if not isinstance(name, str) or name not in CASES:
        raise ParameterError(f"faults.case = {name!r}: must be none or one of "
                             f"{', '.join(CASES)}")
    if "start" not in changes:
        raise ParameterError("faults.case: give faults.start too (the fault's start time)")
    return [{**CASES[name], "start": changes["start"]}]


def _parse(data: dict, *, base: Path | None, bench: Bench | None = None) -> Scenario:
    if not isinstance(data, dict):
        raise ParameterError("scenario: expected a table")
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise ParameterError(f"{unknown[0]}: unknown key; allowed: {', '.join(sorted(_TOP))}")
    bench = bench or _bench(data.get("bench", "default"), base)
    if "trajectory" not in data:
        raise ParameterError("[trajectory]: missing table")
    if "controller" not in data:
        raise ParameterError("[controller]: missing table")
    sim = _table(data, "simulation")
    for key in sim:
        if key not in ("sample_time", "substeps"):
            raise ParameterError(f"simulation.{key}: unknown key; allowed: sample_time, substeps")
    name = str(data.get("name", "scenario"))
    plugins = _plugins(data.get("plugins", []), base)  # before the controller names them
    return Scenario(
        name=name,
        title=str(data.get("title", name)),
        description=str(data.get("description", "")),
        bench=bench,
        trajectory=Trajectory.from_dict(data["trajectory"], half_stroke=bench.cylinder.stroke / 2,
                                        base=base),
        controller=ControllerSpec.from_dict(data["controller"]),
        sample_time=parse_quantity("simulation.sample_time",
                                   sim.get("sample_time", DEFAULT_SAMPLE_TIME), "s"),
        substeps=sim.get("substeps", DEFAULT_SUBSTEPS),
        identification=IdentificationGrid.from_dict(_table(data, "identification")),
        metrics=MetricOptions.from_dict(_table(data, "metrics")),
        initial=_initial(_table(data, "initial")),
        paper=PaperValues.from_dict(_table(data, "paper")),
        sensors=_sensors(data.get("sensors", {"chain": "ideal"})),
        faults=parse_faults(data.get("faults")),
        guard=Guard.from_dict(_table(data, "guard")),
        plugins=plugins,
    )


def _plugins(names, base) -> tuple[str, ...]:
    """Import a scenario's plug-in modules; its .py files kept with absolute paths (the
    scenario then reads the same from anywhere: an FMU's copy, a campaign's folder)."""
    from pneumadrive.plugins import load_plugins

    load_plugins(names, base)
    out = []
    for name in names:
        if name.endswith(".py"):
            path = Path(name)
            name = str((path if path.is_absolute() or base is None else Path(base) / path)
                       .resolve())
        out.append(name)
    return tuple(out)


def build_controller(scn: Scenario, model: ControlModel):
    """The scenario's controller, on the identified model."""
    return scn.controller.build(scn.bench, model, scn.sample_time)


@dataclass(frozen=True)
class Experiment:
    """A run scenario: the scenario, its identified control model, its Result and
    metrics."""

    scenario: Scenario
    model: ControlModel
    result: Result
    metrics: dict

    def report(self, path, *, overwrite: bool = False):
        """Write the run's interactive HTML report (:meth:`Result.report`, with the
        metrics and the scenario)."""
        return self.result.report(path, metrics=self.metrics, scenario=self.scenario.to_dict(),
                                  overwrite=overwrite)


#: the fewest kept samples within metrics.settling_time: the metrics find the static
#: phases, and which slips fall in them, from the kept samples
MIN_SAMPLES_SETTLING = 5


def check_record_every(scn: Scenario, record_every) -> None:
    """Refuse a ``record_every`` too coarse for the scenario's metrics: with fewer than
    :data:`MIN_SAMPLES_SETTLING` kept samples in the settling time, the static phases (and
    the slips and errors in them) cannot be found from the kept samples."""
    import numbers

    if isinstance(record_every, bool) or not isinstance(record_every, numbers.Integral):
        return  # simulate's own check names it
    most = max(1, int(scn.metrics.settling_time / (MIN_SAMPLES_SETTLING * scn.sample_time)
                      + 1e-9))
    if record_every > most:
        raise ParameterError(
            f"record_every = {record_every}: keeps one sample every "
            f"{record_every * scn.sample_time:g} s, too coarse for the metrics (the static "
            f"phases are found from the kept samples, at least {MIN_SAMPLES_SETTLING} in "
            f"metrics.settling_time = {scn.metrics.settling_time:g} s); at most {most} here")


def run_scenario(scn: Scenario, *, compiled: bool = True, record_every: int = 1,
                 stream=None) -> Experiment:
    """Identify the control model, build the controller, simulate, measure (on the kept
    samples: every ``record_every``-th, see :func:`pneumadrive.simulate`). ``scn`` is a
    Scenario, or a built-in scenario's name or a scenario file."""
    if isinstance(scn, (str, Path)):
        scn = load_scenario(scn)
    from pneumadrive.errors import expect

    expect(scn, Scenario, "scn", "a Scenario, a built-in scenario's name or a file")
    check_record_every(scn, record_every)
    model, _ = identify(scn.bench, u_step=scn.identification.u_step,
                        n_p=scn.identification.pressures,
                        allow_poor_fit=scn.identification.allow_poor_fit)
    controller = build_controller(scn, model)
    result = simulate(scn.bench, controller, trajectory=scn.trajectory,
                      sample_time=scn.sample_time, substeps=scn.substeps, initial=scn.initial,
                      sensors=scn.sensors, compiled=compiled, record_every=record_every,
                      faults=scn.faults, guard=scn.guard, stream=stream)
    return Experiment(scn, model, result, compute_metrics(result, scn.metrics))
