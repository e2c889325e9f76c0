"""Experiments described in TOML: bench, trajectory, controller, simulation, metrics.

A scenario is a file or the name of one shipped with the package (``paper-fig9``,
``paper-fig10``). Its tables: ``[controller]`` (law and gains), ``[trajectory]``,
optional ``[sensors]`` (``chain = "bench"`` or ``"ideal"``, and the chain's parameters),
``[simulation]``, ``[identification]``, ``[metrics]``, ``[initial]`` and ``[paper]``
(the values the paper reports, for comparison); ``bench`` names a bench file (relative
to the scenario) or ``"default"``.
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

from .control.laws import POSITION_LAWS, PositionGains
from .control.model import ControlModel, identify
from .control.supervisors import SwitchingParams, SwitchingSupervisor
from .errors import ParameterError
from .metrics import MetricOptions, compute_metrics
from .params import Bench, default_bench
from .result import Result
from .sensing.sensors import SensorChain
from .simulate import DEFAULT_SUBSTEPS, InitialState, simulate
from .trajectory import Trajectory
from .units import parse_quantity

LAWS = ("position", "switching")
_TOP = {"name", "title", "description", "bench", "controller", "trajectory", "simulation",
        "identification", "metrics", "initial", "paper", "sensors"}
CHAINS = ("bench", "ideal")


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the package."""
    folder = resources.files("pneumadrive") / "data" / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    bench: Bench
    trajectory: Trajectory
    controller: dict
    sample_time: float = 1e-3
    substeps: int = DEFAULT_SUBSTEPS
    identification: dict = field(default_factory=dict)
    metrics: MetricOptions = field(default_factory=MetricOptions)
    initial: InitialState = field(default_factory=InitialState)
    paper: dict = field(default_factory=dict)
    sensors: SensorChain = field(default_factory=SensorChain.ideal_sensors)

    def with_bench(self, bench: Bench) -> "Scenario":
        import dataclasses

        return dataclasses.replace(self, bench=bench)

    def with_controller(self, **changes) -> "Scenario":
        import dataclasses

        return dataclasses.replace(self, controller={**self.controller, **changes})

    def with_sensors(self, sensors: SensorChain) -> "Scenario":
        import dataclasses

        return dataclasses.replace(self, sensors=sensors)


def _table(data: dict, key: str, allowed: set[str], where: str) -> dict:
    table = data.get(key, {})
    if not isinstance(table, dict):
        raise ParameterError(f"{where}[{key}]: expected a table")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ParameterError(f"{key}.{unknown[0]}: unknown key; allowed: {', '.join(sorted(allowed))}")
    return table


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
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError(f"{path}: cannot read the scenario ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"{path}: not valid TOML ({exc})") from None
    try:
        return _parse(data, path.resolve().parent, path.stem)
    except ParameterError as exc:
        raise ParameterError(f"{path}: {exc}") from None


def _parse(data: dict, base: Path, stem: str) -> Scenario:
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ParameterError(f"{unknown[0]}: unknown key; allowed: {', '.join(sorted(_TOP))}")
    bench_ref = data.get("bench", "default")
    bench = default_bench() if bench_ref == "default" else Bench.from_toml(base / bench_ref)
    if "trajectory" not in data:
        raise ParameterError("[trajectory]: missing table")
    traj = Trajectory.from_dict(data["trajectory"], half_stroke=bench.cylinder.stroke / 2)
    ctrl = data.get("controller", {})
    if not isinstance(ctrl, dict):
        raise ParameterError("[controller]: expected a table")
    if ctrl.get("law") not in LAWS:
        raise ParameterError(f"controller.law = {ctrl.get('law')!r}: must be one of {LAWS}")
    position_law = ctrl.get("position_law", "linearising")
    if position_law not in POSITION_LAWS:
        raise ParameterError(f"controller.position_law = {position_law!r}: must be one of "
                             f"{tuple(POSITION_LAWS)}")
    allowed = {"law", "position_law"} | set(_law_keys(position_law))
    if position_law == "linearising":
        allowed.add("poles")
    if ctrl["law"] == "switching":
        allowed |= _SWITCHING_KEYS
    every = {"poles"} | _SWITCHING_KEYS | {k for name in POSITION_LAWS for k in _law_keys(name)}
    for key in sorted(ctrl):
        if key in allowed:
            continue
        if key in every:
            raise ParameterError(f"controller.{key}: not a gain of position_law = "
                                 f"{position_law!r} with law = {ctrl['law']!r}")
        raise ParameterError(f"controller.{key}: unknown key; allowed: "
                             f"{', '.join(sorted(allowed))}")
    sim = _table(data, "simulation", {"sample_time", "substeps"}, "")
    ident = _table(data, "identification", {"u_step", "pressures"}, "")
    met = _table(data, "metrics", {"settling_time", "detect_speed", "detect_still"}, "")
    ini = _table(data, "initial", {"position", "pressure_p", "pressure_n"}, "")
    paper = _table(data, "paper", {"max_dynamic_error", "mean_static_error", "slip_events",
                                   "figure"}, "")
    sensors = _sensors(data.get("sensors", {"chain": "ideal"}))
    substeps = sim.get("substeps", DEFAULT_SUBSTEPS)
    if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
        raise ParameterError(f"simulation.substeps = {substeps!r}: expected an integer >= 1")
    return Scenario(
        name=str(data.get("name", stem)),
        title=str(data.get("title", data.get("name", stem))),
        bench=bench,
        trajectory=traj,
        controller=dict(ctrl),
        sample_time=parse_quantity("simulation.sample_time", sim.get("sample_time", 1e-3), "s"),
        substeps=substeps,
        identification={
            "u_step": parse_quantity("identification.u_step", ident.get("u_step", 0.5), "V"),
            "n_p": int(ident.get("pressures", 25)),
        },
        metrics=MetricOptions(
            settling_time=parse_quantity("metrics.settling_time", met.get("settling_time", 0.5), "s"),
            detect_speed=parse_quantity("metrics.detect_speed", met.get("detect_speed", 2e-3), "m/s"),
            detect_still=parse_quantity("metrics.detect_still", met.get("detect_still", 0.05), "s"),
        ),
        initial=InitialState(
            position=(parse_quantity("initial.position", ini["position"], "m")
                      if "position" in ini else None),
            pressure_p=(parse_quantity("initial.pressure_p", ini["pressure_p"], "Pa")
                        if "pressure_p" in ini else None),
            pressure_n=(parse_quantity("initial.pressure_n", ini["pressure_n"], "Pa")
                        if "pressure_n" in ini else None),
        ),
        paper=dict(paper),
        sensors=sensors,
    )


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


_SWITCHING_KEYS = {f.name for f in dataclasses.fields(SwitchingParams)}


def _law_keys(name: str) -> dict[str, str]:
    """A law's keys in a scenario file -> its gains' field names."""
    gains = POSITION_LAWS[name].plugin.extra["gains"]
    names = {f.name for f in dataclasses.fields(gains) if "unit" in f.metadata}
    keys = {k: v for k, v in gains.aliases.items() if v in names}
    keys.update({n: n for n in names if n not in keys.values()})
    return keys


def build_controller(scn: Scenario, model: ControlModel):
    """The scenario's controller, on the identified model."""
    c = scn.controller
    name = c.get("position_law", "linearising")
    cls = POSITION_LAWS[name]
    keys = _law_keys(name)
    gains_cls = cls.plugin.extra["gains"]
    if "poles" in c:
        if any(k in c for k in ("k_y", "k_v", "k_a")):
            raise ParameterError("controller: give either poles or k_y, k_v, k_a, not both")
        gains = PositionGains.from_poles([parse_quantity("controller.poles", p, "1/s")
                                          for p in c["poles"]])
    else:
        gains = gains_cls.from_dict({keys[k]: c[k] for k in keys if k in c})
    position = cls(scn.bench, model, gains, sample_time=scn.sample_time)
    if c["law"] == "position":
        return position
    params = SwitchingParams.from_dict({k: c[k] for k in _SWITCHING_KEYS if k in c})
    return SwitchingSupervisor(position, **{f.name: getattr(params, f.name)
                                            for f in dataclasses.fields(params)})


@dataclass(frozen=True)
class Experiment:
    scenario: Scenario
    model: ControlModel
    result: Result
    metrics: dict


def run_scenario(scn: Scenario, *, compiled: bool = True) -> Experiment:
    """Identify the control model, build the controller, simulate, measure."""
    model, _ = identify(scn.bench, u_step=scn.identification.get("u_step", 0.5),
                        n_p=scn.identification.get("n_p", 25))
    controller = build_controller(scn, model)
    result = simulate(scn.bench, controller, trajectory=scn.trajectory,
                      sample_time=scn.sample_time, substeps=scn.substeps, initial=scn.initial,
                      sensors=scn.sensors, compiled=compiled)
    return Experiment(scn, model, result, compute_metrics(result, scn.metrics))
