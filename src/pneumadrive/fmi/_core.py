"""What an FMU of pneumadrive does, whatever its FMI version: the scenario from the FMU's
resources, the variables from their table (``variables.py``), the sample clock, the drive
and the controller. ``slaves.py`` (FMI 2.0, pythonfmu) and ``slaves3.py`` (FMI 3.0,
pythonfmu3) only adapt it to their library.

Timing, as in :func:`pneumadrive.simulate` (a zero-order hold of sample time Ts):

- the drive's ``doStep(t, h)`` holds its inputs u_P, u_N over [t, t + h] (h a whole
  number of samples) and its outputs are then the signals at t + h;
- the controller's ``doStep(t, h)`` (h = Ts) reads its inputs, the measurement and the
  reference at t, and outputs the commands to hold over [t, t + h].

So a master that at each sample steps the controller, passes its commands to the drive and
steps the drive (the controller first) runs ``simulate``'s loop, to the bit.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

from pneumadrive._version import __version__
from pneumadrive.errors import ParameterError, SimulationError
from pneumadrive.fmi.variables import Var, controller_variables


class Core:
    """The scenario, the variables' values, the clock."""

    kind = ""

    def __init__(self, resources: str | Path):
        from pneumadrive.experiments.scenario import Scenario

        res = Path(resources)
        self.export = json.loads((res / "export.json").read_text(encoding="utf-8"))
        data = tomllib.loads((res / "scenario.toml").read_text(encoding="utf-8"))
        self.scenario = scn = Scenario.from_dict(data, base=res)
        self.sample_time = scn.sample_time
        self.description = (f"pneumadrive {self.kind} of scenario {scn.name!r} "
                            f"(Ts = {scn.sample_time:g} s); runs the host's Python, "
                            f"which needs pneumadrive {self.export['pneumadrive']} installed")
        self.table = self.variables()
        self.values: dict[str, object] = {}
        for var in self.table:
            self.values[var.name] = var.start if var.start is not None else (
                0 if var.kind == "Integer" else (False if var.kind == "Boolean" else 0.0))
        self.t0, self.stop, self.k = 0.0, None, 0

    def variables(self) -> tuple[Var, ...]:
        raise NotImplementedError

    def version_note(self) -> str | None:
        """A warning when the FMU runs on another pneumadrive than the one it came from."""
        if self.export["pneumadrive"] != __version__:
            return (f"exported by pneumadrive {self.export['pneumadrive']}, run by "
                    f"{__version__}: results may differ from the exporter's")
        return None

    def start(self, start_time: float, stop_time: float | None) -> None:
        self.t0 = float(start_time)
        self.stop = None if stop_time is None else float(stop_time)

    def initialise(self) -> None:
        raise NotImplementedError

    def advance(self, current_time: float, step_size: float) -> None:
        raise NotImplementedError

    def _samples(self, current_time: float, step_size: float) -> int:
        """The whole number of samples in [current_time, current_time + step_size];
        the step must start at this FMU's clock."""
        ts = self.sample_time
        n = step_size / ts
        count = int(round(n))
        if count < 1 or abs(n - count) > 1e-6 * max(1.0, n):
            raise ParameterError(f"communication step {step_size:g} s: must be a whole "
                                 f"number of samples of Ts = {ts:g} s")
        expected = self.t0 + self.k * ts
        if abs(current_time - expected) > 1e-6 * ts + 1e-9 * abs(expected):
            raise ParameterError(f"doStep at t = {current_time:.9g} s: this FMU is at "
                                 f"t = {expected:.9g} s (it cannot go back in time)")
        return count

    def _changed(self) -> dict[str, object]:
        """The parameters set to something else than the exported value."""
        return {v.key: self.values[v.name] for v in self.table
                if v.causality == "parameter" and self.values[v.name] != v.start}


class Adapter:
    """What a slave class of either library does with its core: mixed in before the
    library's slave class, which gives the enumerations (``lib``: the module's
    ``TYPES``, ``CAUSALITY``, ``FIXED``, ``CONTINUOUS``, ``DISCRETE``, ``EXACT``,
    ``STATUS``) and calls :meth:`_adapt` from its ``__init__``."""

    author = "pneumadrive"
    core_class: type[Core] = Core
    lib = None

    def _adapt(self, default_experiment, unit_attribute: bool) -> None:
        from pneumadrive._version import __version__

        self.core = core = self.core_class(Path(self.resources))
        self.description = core.description
        self.version = __version__
        scn = core.scenario
        self.default_experiment = default_experiment(
            start_time=0.0, stop_time=scn.trajectory.end, step_size=scn.sample_time)
        self._before_variables()
        for var in core.table:
            self._register(var, unit_attribute)

    def _before_variables(self) -> None:
        """What a library registers before the table's variables (FMI 3.0: time, units)."""

    def _register(self, var: Var, unit_attribute: bool) -> None:
        lib, name, values = self.lib, var.name, self.core.values
        setter = (None if var.causality == "output"
                  else (lambda value, name=name: values.__setitem__(name, value)))
        extra = ({"unit": var.unit} if unit_attribute and var.kind == "Real" and var.unit != "1"
                 else {})
        if var.causality == "parameter":
            variability = lib.FIXED
        else:
            variability = lib.CONTINUOUS if var.kind == "Real" else lib.DISCRETE
        self.register_variable(lib.TYPES[var.kind](
            name, start=var.start if var.causality != "output" else None,
            causality=lib.CAUSALITY[var.causality], variability=variability,
            initial=lib.EXACT if var.causality == "parameter" else None,
            description=var.doc or None,
            getter=lambda name=name: values[name], setter=setter, **extra), nested=False)

    def _say(self, message: str, status) -> None:
        """Log through the FMI logger, and write the line to the host's stderr too:
        pythonfmu's logger passes nothing, errors included, to the master unless it
        turned debug logging on (pythonfmu's Logger.hpp), so a master that did not would
        fail without a cause."""
        self.log(message, status)
        name = getattr(self, "instance_name", "") or self.core.kind
        sys.stderr.write(f"pneumadrive FMU {name}: {message}\n")
        sys.stderr.flush()

    def enter_initialization_mode(self):
        note = self.core.version_note()
        if note:
            self._say(note, self.lib.STATUS.warning)

    def exit_initialization_mode(self):
        self.core.initialise()

    def do_step(self, current_time, step_size):
        try:
            self.core.advance(current_time, step_size)
        except (ParameterError, SimulationError) as exc:
            self._say(f"{self.core.kind}: {exc}", self.lib.STATUS.error)
            return False
        return True


class DriveCore(Core):
    """The drive: the scenario's bench, sample time, Runge-Kutta steps, measurement
    chain and faults, as :class:`pneumadrive.Drive`."""

    kind = "drive"

    def variables(self):
        from pneumadrive.fmi import drive_variables_for

        return drive_variables_for(self.scenario)

    def initialise(self):
        from pneumadrive.engine.steppable import Drive

        scn = self.scenario
        changed = self._changed()
        changed.pop("initial.position", None)
        seed = changed.pop("sensors.seed", None)
        bench = scn.bench.replace(**changed) if changed else scn.bench
        sensors = scn.sensors if seed is None else scn.sensors.with_seed(int(seed))
        initial = dataclasses.replace(scn.initial, position=float(self.values["initial.position"]))
        samples = None  # known: the buffers are allocated once
        if self.stop is not None:
            samples = max(1, int(round((self.stop - self.t0) / self.sample_time)))
        self.drive = Drive(bench, sample_time=self.sample_time, substeps=scn.substeps,
                           sensors=sensors, initial=initial, samples=samples,
                           faults=scn.faults)
        self._publish(self.drive.measurement)

    def advance(self, current_time, step_size):
        count = self._samples(current_time, step_size)
        u_p, u_n = float(self.values["u_P"]), float(self.values["u_N"])
        m = None
        for _ in range(count):
            m = self.drive.step(u_p, u_n)
            self.k += 1
        self._publish(m)

    def _publish(self, m) -> None:
        now = self.drive.signals()
        for name in ("y", "v", "a", "p_P", "p_N", "T_P", "T_N", "x_P", "x_N", "F_a", "F_f",
                     "mode"):
            self.values[name] = now[name]
        for name, value in zip(("y_meas", "v_meas", "a_meas", "p_P_meas", "p_N_meas"), m):
            self.values[name] = float(value)


class ControllerCore(Core):
    """The scenario's controller (law and supervisor) on its identified control model."""

    kind = "controller"

    def variables(self):
        return controller_variables()

    def initialise(self):
        from pneumadrive.control.base import Measurement, Reference
        from pneumadrive.control.model import identify
        from pneumadrive.experiments.scenario import build_controller

        scn = self.scenario
        model, _ = identify(scn.bench, u_step=scn.identification.u_step,
                            n_p=scn.identification.pressures,
                            allow_poor_fit=scn.identification.allow_poor_fit)
        self.controller = build_controller(scn, model)
        self._started = False
        # the reference of the whole run, as simulate takes it (without a stop time, of
        # the scenario's; later samples are evaluated one by one)
        end = self.stop if self.stop is not None else self.t0 + scn.trajectory.end
        n = max(0, int(round((end - self.t0) / self.sample_time)))
        self._reference = scn.trajectory.evaluate(self.t0 + np.arange(n + 1)
                                                  * self.sample_time).T.tolist()
        # compile the law now, not inside the first communication step: a throwaway copy
        # takes one step from rest
        spare = build_controller(scn, model)
        p_rest = float(scn.bench.supply.atmospheric_pressure)
        m0, r0 = Measurement(0.0, 0.0, 0.0, p_rest, p_rest), Reference(0.0, 0.0, 0.0, 0.0)
        spare.reset(m0, r0)
        spare.step(0.0, m0, r0)

    def _check_first(self, m) -> None:
        """The measurement the controller starts from must be a drive's: a master that
        never read the drive's initial outputs passes zeros, which the laws would take
        as an empty cylinder."""
        bench = self.scenario.bench
        half = bench.cylinder.stroke / 2
        bad = [f"{name} = {value:g} Pa (absolute pressures are > 0)"
               for name, value in (("p_P_meas", m.p_P), ("p_N_meas", m.p_N)) if value <= 0.0]
        if not -half * 1.01 <= m.y <= half * 1.01:
            bad.append(f"y_meas = {m.y:g} m (the stroke is [{-half:g}, {half:g}] m)")
        if bad:
            raise ParameterError("the first measurement is not a drive's: " + "; ".join(bad)
                                 + " (did the master pass the drive's initial outputs "
                                 "before the first step?)")

    def advance(self, current_time, step_size):
        from pneumadrive.control.base import Measurement, Reference

        count = self._samples(current_time, step_size)
        if count != 1:
            raise ParameterError(f"communication step {step_size:g} s: the controller runs "
                                 f"at its sample time Ts = {self.sample_time:g} s")
        v = self.values
        m = Measurement(*(float(v[n]) for n in ("y_meas", "v_meas", "a_meas", "p_P_meas",
                                                "p_N_meas")))
        t = self.t0 + self.k * self.sample_time
        if v["use_scenario_trajectory"]:
            if self.k < len(self._reference):
                r = Reference(*self._reference[self.k])
            else:
                r = Reference(*self.scenario.trajectory.evaluate(np.array([t]))[:, 0].tolist())
        else:
            r = Reference(*(float(v[n]) for n in ("y_d", "v_d", "a_d", "j_d")))
        if not all(math.isfinite(x) for x in m + r):
            raise ParameterError(f"inputs at t = {current_time:.9g} s: not finite ({m}, {r})")
        if not self._started:
            self._check_first(m)
            self.controller.reset(m, r)
            self._started = True
        u_p, u_n = self.controller.step(t, m, r)
        self.k += 1
        v["u_P"], v["u_N"] = float(u_p), float(u_n)
        monitor = getattr(self.controller, "monitor", None)
        mode, p_p_d, p_n_d = monitor() if monitor else (0, 0.0, 0.0)
        v["ctrl_mode"], v["p_P_d"], v["p_N_d"] = int(mode), float(p_p_d), float(p_n_d)
        for name, value in zip(("y_d", "v_d", "a_d", "j_d"), r):
            v[f"reference.{name}"] = value


class LoopCore(Core):
    """Drive, measurement chain and controller in one (``export-fmu closed-loop``): the
    scenario's run, sample by sample, as simulate's loop runs it. At each communication
    point the outputs are that sample's row of run_scenario's Result: the state, its
    measurement, and the command computed from it (applied over the next sample)."""

    kind = "closed-loop"

    def variables(self):
        from pneumadrive.fmi.variables import closed_loop_variables

        scn = self.scenario
        return closed_loop_variables(seeded=not scn.sensors.ideal, seed=scn.sensors.seed)

    def initialise(self):
        from pneumadrive.control.base import Reference
        from pneumadrive.control.model import identify
        from pneumadrive.engine.steppable import Drive
        from pneumadrive.experiments.scenario import build_controller

        scn = self.scenario
        seed = self._changed().pop("sensors.seed", None)
        sensors = scn.sensors if seed is None else scn.sensors.with_seed(int(seed))
        model, _ = identify(scn.bench, u_step=scn.identification.u_step,
                            n_p=scn.identification.pressures,
                            allow_poor_fit=scn.identification.allow_poor_fit)
        self.controller = build_controller(scn, model)
        initial = scn.initial
        if initial.position is None:
            initial = dataclasses.replace(initial, position=float(
                scn.trajectory.evaluate(np.array([self.t0]))[0, 0]))
        end = self.stop if self.stop is not None else self.t0 + scn.trajectory.end
        n = max(1, int(round((end - self.t0) / self.sample_time)))
        self._reference = scn.trajectory.evaluate(self.t0 + np.arange(n + 1)
                                                  * self.sample_time).T.tolist()
        self.drive = Drive(scn.bench, sample_time=self.sample_time, substeps=scn.substeps,
                           sensors=sensors, initial=initial, faults=scn.faults)
        self._Reference = Reference
        self._control(first=True)

    def _control(self, first=False):
        """The command of the current sample, from its measurement, and the outputs."""
        t = self.t0 + self.k * self.sample_time
        m = self.drive.measurement
        if self.k < len(self._reference):
            r = self._Reference(*self._reference[self.k])
        else:
            r = self._Reference(*self.scenario.trajectory.evaluate(np.array([t]))[:, 0].tolist())
        if first:
            self.controller.reset(m, r)
        self.u = tuple(float(x) for x in self.controller.step(t, m, r))
        now = self.drive.signals()
        v = self.values
        for name in ("y", "v", "a", "p_P", "p_N", "T_P", "T_N", "x_P", "x_N", "F_a", "F_f",
                     "mode"):
            v[name] = now[name]
        for name, value in zip(("y_meas", "v_meas", "a_meas", "p_P_meas", "p_N_meas"), m):
            v[name] = float(value)
        v["u_P"], v["u_N"] = self.u
        monitor = getattr(self.controller, "monitor", None)
        mode, p_p_d, p_n_d = monitor() if monitor else (0, 0.0, 0.0)
        v["ctrl_mode"], v["p_P_d"], v["p_N_d"] = int(mode), float(p_p_d), float(p_n_d)
        for name, value in zip(("y_d", "v_d", "a_d", "j_d"), r):
            v[f"reference.{name}"] = float(value)

    def advance(self, current_time, step_size):
        for _ in range(self._samples(current_time, step_size)):
            self.drive.step(*self.u)
            self.k += 1
            self._control()
