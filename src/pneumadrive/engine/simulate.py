"""The sampled-data loop: at every sample t = k Ts the controller reads the measurement
and the reference and sets the two valve commands, held (zero-order hold) while the
plant is integrated to the next sample in compiled code.

The one entry point is :func:`simulate`: open loop (commands per sample) or closed loop
(a controller and a trajectory). Built-in laws run inside the compiled loop; any other
controller runs through a generic path that calls its Python ``step`` every sample
around the same compiled plant.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from pneumadrive.control.base import Controller, Measurement, Reference
from pneumadrive.errors import ParameterError, SimulationError
from pneumadrive.engine.loop.build import loop_module, plant_module
from pneumadrive.jit.codegen import is_cached
from pneumadrive.layout import cell
from pneumadrive.engine.loop.signals import CONTROL_SIGNALS, SIGNALS
from pneumadrive.params import Bench
from pneumadrive.plant.drive import pack, plant_plugins
from pneumadrive.plant.equilibrium import rest_pressures
from pneumadrive.plant.state import (DISCRETE, EVENT_BUFFER_FULL, EVENT_NAMES,
                                     EVENT_NOT_LOCATED, MAX_EVENTS_PER_STEP, NON_FINITE,
                                     NON_POSITIVE_PRESSURE, NX, OK, PN, PP, STATE, TH_N, TH_P,
                                     TOO_MANY_EVENTS, XN, XN1, XN2, XP, XP1, XP2, V, Y)
from pneumadrive.spare import Spare
from pneumadrive.results.result import Event, Result
from pneumadrive.faults import (NO_FAULTS, SENSOR_UNIT, Guard, check_faults, pack_faults,
                                pack_guard)
from pneumadrive.faults.guard import GUARD_MODE, trip_report
from pneumadrive.sensing.sensors import SENSOR_MEMORY, SensorChain, noise_table, pack_sensors
from pneumadrive.trajectory import Trajectory

_log = logging.getLogger("pneumadrive")

DEFAULT_SAMPLE_TIME = 1e-3
# Integration steps per sample. One already meets the accuracy bound of the open-loop
# check (1 um, 100 Pa against a tight-tolerance reference: 0.26 um, 0.7 Pa); two keep it
# close in violent cases too (a full-open valve driving the carriage into an end stop,
# against steps of Ts/8: 7 um, 100 Pa with one, 0.25 um, 3 Pa with two). Scenarios may
# declare their own.
DEFAULT_SUBSTEPS = 2
#: h |lambda| below which the classical Runge-Kutta scheme is stable for the drive's
#: fastest poles (its stability region reaches 2.78 on the real axis, about 2.6 towards
#: the valves' damped pair)
RK4_LIMIT = 2.5


def status_message(status: int, bench: Bench, sample_time: float, substeps: int) -> str:
    """The failure of a run, with the likely cause and its remedy for a state gone
    non-finite: a pole too fast for the integration step."""
    text = _STATUS[status]
    if status not in (NON_FINITE, NON_POSITIVE_PRESSURE):
        return text
    h = sample_time / substeps
    c = bench.cylinder
    # the air spring on the carriage at its stiffest (a chamber at its dead volume)
    spring = bench.air.polytropic_index * bench.supply.supply_pressure * max(
        c.area_p ** 2 / c.dead_volume_p, c.area_n ** 2 / c.dead_volume_n)
    poles = [("the valves' spool dynamics (valve.bandwidth)", 2.0 * math.pi * bench.valve.bandwidth),
             ("the air spring on the carriage (load.mass, the dead volumes)",
              math.sqrt(spring / bench.load.mass))]
    fr = bench.friction
    if fr.model == "lugre":  # the bristle, sliding: dz/dt = v - sigma0 |v| z / g(v)
        o = fr.options
        speed = 0.5  # [m/s], the paper's moves' peak speed
        poles.append((f"LuGre's bristle sliding at {speed:g} m/s "
                      "(friction.bristle_stiffness)",
                      o.bristle_stiffness * speed / min(fr.coulomb_force_pos,
                                                        fr.coulomb_force_neg)))
    name, pole = max(poles, key=lambda p: p[1])
    if h * pole < RK4_LIMIT:
        return text
    need = math.ceil(sample_time * pole / RK4_LIMIT)
    return (f"{text}: likely {name}, a pole at {pole:.3g} rad/s, too fast for the step "
            f"Ts / substeps = {h:.3g} s (Runge-Kutta 4 is stable for h |pole| < "
            f"{RK4_LIMIT}); give substeps >= {need} (or a shorter sample time)")


_STATUS = {
    NON_FINITE: "the state became non-finite (NaN or inf)",
    NON_POSITIVE_PRESSURE: "a chamber pressure fell to zero or below",
    TOO_MANY_EVENTS: f"more than {MAX_EVENTS_PER_STEP} friction or end-stop events in one "
                     "integration step (Zeno behaviour; try a smaller step)",
    EVENT_BUFFER_FULL: "the event buffer is full",
    EVENT_NOT_LOCATED: "an event could not be located within the time tolerance",
}


@dataclass(frozen=True)
class InitialState:
    """Initial state of the drive; spools start centred and at rest.

    Pressures default to the rest pressures (:func:`~pneumadrive.plant.equilibrium.
    rest_pressures`: zero flow in both chambers under a push-pull command, zero applied
    force); temperatures default to T_S. Values are SI numbers or strings with a unit
    (``pressure_p="4.5 bar"``, absolute).
    """

    def __post_init__(self) -> None:
        from pneumadrive.units import parse_quantity

        for name, unit in (("position", "m"), ("velocity", "m/s"), ("pressure_p", "Pa"),
                           ("pressure_n", "Pa"), ("temperature_p", "K"),
                           ("temperature_n", "K")):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, parse_quantity(f"initial.{name}", value, unit))

    position: float | None = None  # [m], in [-l/2, l/2]; default 0 (closed loop: y_d(0))
    velocity: float = 0.0          # [m/s]
    pressure_p: float | None = None  # [Pa] absolute
    pressure_n: float | None = None  # [Pa] absolute
    temperature_p: float | None = None  # [K]
    temperature_n: float | None = None  # [K]
    spool_p: float | tuple = 0.0    # [V] spool P's position, at rest; or (x [V], x' [V/s],
    spool_n: float | tuple = 0.0    # x'' [V/s^2]) (a replay restarted mid-run)


def initial_vector(bench: Bench, initial: InitialState, *, position: float = 0.0):
    """Validate an initial state; return (x0, discrete state D, plant record P, flow
    table T, the compiled plant module).

    ``position`` [m] is used when the initial state leaves it unset.
    """
    half = bench.cylinder.stroke / 2.0
    su = bench.supply
    if initial.position is None:
        initial = dataclasses.replace(initial, position=position)
    if (isinstance(initial.position, bool) or not isinstance(initial.position, (int, float))
            or not -half <= initial.position <= half):
        raise ParameterError(f"initial.position = {initial.position!r} m: outside the stroke "
                             f"[{-half:g}, {half:g}] m")
    if (isinstance(initial.velocity, bool) or not isinstance(initial.velocity, (int, float))
            or not np.isfinite(initial.velocity) or abs(initial.velocity) > 100.0):
        raise ParameterError(f"initial.velocity = {initial.velocity!r} m/s: allowed range "
                             "[-100, 100] m/s")
    p_rest = None
    pressures = []
    for name in ("pressure_p", "pressure_n"):
        p = getattr(initial, name)
        if p is None:
            p_rest = rest_pressures(bench)[:2] if p_rest is None else p_rest
            p = p_rest[0 if name == "pressure_p" else 1]
            if not su.exhaust_pressure <= p <= su.supply_pressure:
                raise ParameterError(
                    f"the bench's rest pressures (zero applied force, the default initial "
                    f"pressures) fall outside [{su.exhaust_pressure:g}, "
                    f"{su.supply_pressure:g}] Pa: initial.{name} would be {p:g} Pa; check "
                    "load.external_load and supply.atmospheric_pressure, or give "
                    "initial pressures")
        if not su.exhaust_pressure <= p <= su.supply_pressure:
            raise ParameterError(f"initial.{name} = {p:g} Pa: outside the allowed range "
                                 f"[{su.exhaust_pressure:g}, {su.supply_pressure:g}] Pa")
        pressures.append(float(p))
    temps = []
    for name in ("temperature_p", "temperature_n"):
        t = getattr(initial, name)
        t = su.supply_temperature if t is None else t
        if not 100.0 <= t <= 600.0:
            raise ParameterError(f"initial.{name} = {t:g} K: outside the allowed range "
                                 "[100, 600] K")
        temps.append(float(t))
    limit = bench.valve.command_limit
    spools = []
    for name in ("spool_p", "spool_n"):
        s = getattr(initial, name)
        s = tuple(s) if isinstance(s, (tuple, list)) else (s, 0.0, 0.0)
        if (len(s) != 3 or any(isinstance(c, bool) or not isinstance(c, (int, float))
                               or not math.isfinite(c) for c in s)
                or not -limit * (1 + 1e-9) <= s[0] <= limit * (1 + 1e-9)):
            raise ParameterError(f"initial.{name} = {getattr(initial, name)!r}: a position "
                                 f"in the valve's range [{-limit:g}, {limit:g}] V, or (x [V], "
                                 "x' [V/s], x'' [V/s^2]) with x in it")
        spools.append(tuple(float(c) for c in s))
    P, T = pack(bench, temps[0], temps[1])
    plant = plant_module(*plant_plugins(bench))
    x0 = np.zeros(NX)
    x0[Y], x0[V], x0[PP], x0[PN] = initial.position, initial.velocity, pressures[0], pressures[1]
    (x0[XP], x0[XP1], x0[XP2]), (x0[XN], x0[XN1], x0[XN2]) = spools
    x0[TH_P] = x0[TH_N] = 1.0
    stop = 1 if initial.position == half else (-1 if initial.position == -half else 0)
    if initial.velocity != 0.0:
        mode = 1 if initial.velocity > 0 else -1
        if mode == stop:
            raise ParameterError(f"initial.velocity = {initial.velocity:g} m/s: points into "
                                 "the end stop the carriage starts at")
        stop = 0
    else:
        mode = int(plant.start_mode(P, x0, stop))
    return (x0, DISCRETE.pack(mode=mode, stop=stop, u_in_p=spools[0][0], u_in_n=spools[1][0]),
            P, T, plant)


def check_run(bench, sample_time, substeps) -> None:
    """The checks every run of the plant makes of its bench, sample time and step."""
    from pneumadrive.errors import expect

    expect(bench, Bench, "bench")
    import numbers

    if isinstance(sample_time, bool) or not isinstance(sample_time, numbers.Real):
        raise ParameterError(f"sample_time = {sample_time!r}: expected a number of seconds")
    if not 0.0 < float(sample_time) <= 0.1:
        raise ParameterError(f"sample_time = {sample_time!r} s: allowed range (0, 0.1] s")
    if (isinstance(substeps, bool) or not isinstance(substeps, numbers.Integral)
            or not 1 <= substeps <= 10_000):
        raise ParameterError(f"substeps = {substeps!r}: expected an integer in [1, 10000]")


def _commands_array(commands, duration, sample_time) -> np.ndarray:
    if callable(commands):
        if duration is None:
            raise ParameterError("duration: required when commands is a function of time")
        n = int(round(duration / sample_time))
        rows = []
        for k in range(n):
            value = commands(k * sample_time)
            try:
                rows.append(np.broadcast_to(np.asarray(value, float), (2,)))
            except (TypeError, ValueError):
                raise ParameterError(f"commands: the function gave {value!r} at t = "
                                     f"{k * sample_time:g} s; expected (u_P, u_N) [V], two "
                                     "numbers") from None
        arr = np.array(rows, dtype=float).reshape(n, 2)
    else:
        try:
            arr = np.asarray(commands, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError(f"commands: expected an array of shape (n, 2) of numbers "
                                 f"[V] (u_P, u_N per sample), a function of time or a "
                                 f"controller, got {type(commands).__name__}") from None
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ParameterError(f"commands: expected an array of shape (n, 2) [V] (u_P, u_N "
                                 f"per sample), got shape {arr.shape}")
        if duration is not None:
            n = int(round(duration / sample_time))
            if n != arr.shape[0]:
                raise ParameterError(f"duration = {duration:g} s: {n} samples, but commands "
                                     f"has {arr.shape[0]} rows")
    if arr.shape[0] < 1:
        raise ParameterError("commands: at least one sample is needed")
    if not np.all(np.isfinite(arr)):
        k = int(np.argwhere(~np.isfinite(arr))[0, 0])
        raise ParameterError(f"commands: non-finite value at sample {k} (t = {k * sample_time:g} s)")
    return np.ascontiguousarray(arr)


def simulate(bench: Bench, inputs: Controller | np.ndarray | Callable[[float], tuple[float, float]],
             *, trajectory: Trajectory | None = None, duration: float | None = None,
             sample_time: float = DEFAULT_SAMPLE_TIME, substeps: int = DEFAULT_SUBSTEPS,
             initial: InitialState | None = None, sensors: SensorChain | None = None,
             compiled: bool = True, max_events: int = 100_000,
             record_every: int = 1, faults=(), guard=None, stream=None) -> Result:
    """Simulate the drive in open loop or under a controller.

    Parameters
    ----------
    bench : Bench
        The drive's parameters (the plant).
    inputs : Controller, array of shape (n, 2), or callable
        A controller (see :mod:`pneumadrive.control.base`), or open-loop (u_P, u_N) [V]
        per sample, or a function of t [s] giving them. Commands saturate at the valve's
        command limit.
    trajectory : Trajectory
        The desired trajectory; required with a controller.
    duration : float, optional
        [s]; required with a command function, checked against a command array;
        defaults to the trajectory's end in closed loop.
    sample_time : float
        Ts [s] of the zero-order hold, in (0, 0.1].
    substeps : int
        Runge-Kutta steps per sample, >= 1.
    initial : InitialState, optional
        Defaults: at rest at y_d(0) (or 0), at the rest pressures, at T_S.
    sensors : SensorChain, optional
        The measurement chain between plant and controller (closed loop); default:
        ideal sensors (the exact states, sampled).
    compiled : bool
        Run a built-in law inside the compiled loop (True) or through the generic
        Python path (False; same result, slower). Other controllers always use the
        generic path.
    record_every : int
        Keep every Nth sample only (a built-in law on the compiled path): the run is
        the same, cut into chunks of about 131 072 samples whose every Nth sample is
        kept, so memory stays flat in a long run; the Result's sample_time is then
        N Ts (the controller's stays Ts, in info) and n must be a multiple of N.
    faults : sequence of Fault
        Faults injected into the run (:mod:`pneumadrive.faults`), on any path; in open
        loop the plant's only (supply, valves, load: nothing is measured).
    guard : Guard, optional
        The guard on the measurements (:class:`pneumadrive.faults.Guard`), closed loop;
        off by default. What it did is in ``info["guard"]``.
    stream : Stream, optional
        Stream the time series chunk by chunk (:class:`pneumadrive.engine.stream.Stream`: its
        CSV file, the figure's copy); the Result then holds only the signals the metrics
        read. A built-in controller on the compiled path, every sample kept.

    Returns
    -------
    Result
        Signals at t = k Ts, k = 0..n, and the plant's events.

    Raises
    ------
    ParameterError
        Bad input. SimulationError: the state went non-finite or non-physical.
    """
    check_run(bench, sample_time, substeps)
    sample_time, substeps = float(sample_time), int(substeps)  # NumPy scalars: plain ones
    if (isinstance(record_every, bool) or not isinstance(record_every, (int, np.integer))
            or not 1 <= record_every <= 10**6):
        raise ParameterError(f"record_every = {record_every!r}: expected an integer in "
                             "[1, 1000000]")
    record_every = int(record_every)
    if duration is not None and not (isinstance(duration, (int, float)) and duration > 0):
        raise ParameterError(f"duration = {duration!r} s: must be > 0")
    closed = hasattr(inputs, "step") and hasattr(inputs, "reset")
    initial = initial or InitialState()
    ev_t = np.empty(max_events)
    ev_kind = np.empty(max_events, dtype=np.int64)
    ev_count = np.zeros(1, dtype=np.int64)
    friction, flow, chamber = plant_plugins(bench)
    internal_state = bool(friction.extra.get("internal_state"))  # z recorded
    info = {"substeps": substeps, "sample_time": sample_time,
            "plug-ins": {"friction": friction.name, "flow": flow.name, "chamber": chamber.name},
            "stiction_band": (-bench.friction.static_force_neg, bench.friction.static_force_pos)}
    if record_every > 1 and not closed:
        raise ParameterError("record_every: only in closed loop (an open-loop run records "
                             "every sample)")
    faults = tuple(faults or ())
    if guard is not None and not isinstance(guard, Guard):
        raise ParameterError(f"guard: expected a Guard, got {type(guard).__name__}")
    check_faults(faults, bench, flow.name)
    if faults:
        info["faults"] = [f.to_dict() for f in faults]
    if not closed:
        if trajectory is not None:
            raise ParameterError("trajectory: only used with a controller (inputs has no step())")
        sensed = [f.describe() for f in faults if f.target in SENSOR_UNIT]
        if sensed or (guard is not None and guard.enabled):
            raise ParameterError(f"{'faults: ' + sensed[0] if sensed else 'guard'}: an "
                                 "open-loop run measures nothing; sensor faults and the "
                                 "guard need a controller")
        if duration is not None and not isinstance(inputs, np.ndarray):
            check_memory(int(round(duration / sample_time)) + 1, len(SIGNALS.slots) + 3,
                         f"duration = {duration:g} s")
        cmds = _commands_array(inputs, duration, sample_time)
        x, D, P, T, plant = initial_vector(bench, initial)
        out = SIGNALS.empty(cmds.shape[0] + 1)
        S = pack_sensors(SensorChain.ideal_sensors(), bench.cylinder.stroke, sample_time, substeps)
        if faults:
            status, k = _open_loop_faulted(plant, P, T, S, x, D, cmds, float(sample_time),
                                           substeps, out, ev_t, ev_kind, ev_count,
                                           pack_faults(faults, bench, float(sample_time)))
        else:
            status, k = plant.run_open_loop(P, T, S, SENSOR_MEMORY.zeros(), x, D, cmds,
                                            float(sample_time), substeps, out, ev_t, ev_kind,
                                            ev_count)
        ctl = None
    else:
        if not isinstance(trajectory, Trajectory):
            raise ParameterError("trajectory: a Trajectory is required with a controller")
        if trajectory.half_stroke > bench.cylinder.stroke / 2 + 1e-12:
            raise ParameterError(f"trajectory: made for a half stroke of {trajectory.half_stroke:g} m, "
                                 f"the bench's is {bench.cylinder.stroke / 2:g} m")
        end = trajectory.end if duration is None else duration
        n = int(round(end / sample_time))
        if n < 1:
            raise ParameterError(f"duration = {end:g} s: shorter than one sample")
        every = record_every
        if n % every:
            raise ParameterError(f"record_every = {every}: the run's {n} samples must be a "
                                 f"multiple of it (duration a multiple of {every} Ts)")
        chain = sensors if isinstance(sensors, SensorChain) else None
        noisy = chain is not None and not chain.ideal
        # kept: the signals, the controller's and t; a chunk also holds the reference
        # (4) and the noise (4)
        kept = len(SIGNALS.slots) + len(CONTROL_SIGNALS.slots) + 1
        work = 4 + (4 if noisy else 0)
        if every == 1 and n + 1 <= _CHUNK and stream is None:
            check_memory(n + 1, kept + work, f"a run of {end:g} s at Ts = {sample_time:g} s")
        elif every == 1:  # a long run in chunks: the reference and noise of one at a time
            # streamed, only the metrics' signals and t stay in memory
            rows = kept if stream is None else len(stream.kept_names) + 1
            check_memory(n + 1, rows, f"a run of {end:g} s at Ts = {sample_time:g} s",
                         extra=_CHUNK * (kept + work))
        else:
            check_memory(n // every + 1, kept, f"a run of {end:g} s at Ts = {sample_time:g} s "
                         f"keeping every {every}th sample",
                         extra=min(n + 1, _CHUNK) * (kept + work))
        chain = sensors or SensorChain.ideal_sensors()
        if not isinstance(chain, SensorChain):
            raise ParameterError(f"sensors: expected a SensorChain, got {type(chain).__name__}")
        S = pack_sensors(chain, bench.cylinder.stroke, float(sample_time), substeps)
        SM = SENSOR_MEMORY.zeros()
        info["sensors"] = "ideal" if chain.ideal else f"bench (seed {chain.seed})"
        y0 = float(trajectory.evaluate(np.array([0.0]))[0, 0])
        x, D, P, T, plant = initial_vector(bench, initial, position=y0)
        spec = inputs.compiled() if hasattr(inputs, "compiled") else None
        if spec is not None and spec.sample_time is not None:
            # laws with integrators are discretised for one sample time
            if abs(spec.sample_time - sample_time) > 1e-12 * sample_time:
                raise ParameterError(f"sample_time = {sample_time:g} s: the controller was made "
                                     f"for {spec.sample_time:g} s (its sample_time argument)")
        if not compiled:
            spec = None
        if every > 1 and spec is None:
            raise ParameterError("record_every: needs a built-in controller on the compiled "
                                 "path (the generic path records every sample)")
        guarded = guard is not None and guard.enabled
        if stream is not None and (spec is None or every != 1):
            raise ParameterError("stream: needs a built-in controller on the compiled path, "
                                 "every sample kept (record_every = 1)")
        if stream is not None and stream.samples != n + 1:
            raise ParameterError(f"stream: made for {stream.samples} samples, the run has "
                                 f"{n + 1}")
        # neither: the loop is compiled without their hooks (run_closed_loop); either: with
        # both (two specialisations of the loop, not four)
        if faults or guarded:
            F = pack_faults(faults, bench, float(sample_time))
            GD, GM = pack_guard(guard, bench, float(sample_time))
        else:
            F, GD, GM = NO_FAULTS, None, None
        info["path"] = "compiled" if spec is not None else "generic"
        if spec is not None:
            info["plug-ins"].update(law=spec.law.name, supervisor=spec.supervisor.name)
            loop = loop_module(friction, flow, chamber, spec.law, spec.supervisor,
                               hooks=F is not None)
            if not is_cached(loop, "run_closed_loop"):
                from pneumadrive.jit.dispatcher import awaiting

                _log.info("compiling the closed loop for friction=%s, flow=%s, chamber=%s, "
                          "law=%s, supervisor=%s (first run only, about %s)", friction.name,
                          flow.name, chamber.name, spec.law.name, spec.supervisor.name,
                          "5 s; its integrator in a second process" if awaiting() else "6 s")
            try:
                if every == 1 and n + 1 <= _CHUNK and stream is None:  # the whole run
                    ref = _reference(trajectory, n, float(sample_time))
                    noise = noise_table(chain, n + 1)
                    # memory a dropped run's Result held, if nobody holds it now (_spare)
                    out = _OUT.get(n + 1, lambda: SIGNALS.empty(n + 1))
                    ctl = _CTL.get(n + 1, lambda: CONTROL_SIGNALS.empty(n + 1))
                    status, k = loop.run_closed_loop(
                        P, T, x, D, spec.model, spec.gains, spec.memory, spec.constants,
                        spec.state, S, SM, noise, ref, float(sample_time), substeps, out, ctl,
                        ev_t, ev_kind, ev_count, 0, True, F, GD, GM)
                else:
                    status, k, out, ctl = _chunked(
                        loop, spec, trajectory, chain, n, every, P, T, x, D, S, SM,
                        float(sample_time), substeps, ev_t, ev_kind, ev_count, F, GD, GM,
                        stream=stream, internal_state=internal_state)
            except Exception as exc:   # a plug-in of one's own that numba cannot compile
                from pneumadrive.plugins import compile_error

                blamed = compile_error((friction, flow, chamber, spec.law, spec.supervisor),
                                       exc)
                if blamed is None:
                    raise
                raise blamed from exc
            if every > 1:   # kept every Nth sample (the chunked path)
                info["record_every"] = every
                info["control_sample_time"] = sample_time
            if guarded:
                info["guard"] = trip_report(GM, float(sample_time), GD)
        else:
            from pneumadrive.sensing.sensors import start_velocity_stage

            ref = _reference(trajectory, n, float(sample_time))
            noise = noise_table(chain, n + 1)
            out = SIGNALS.empty(n + 1)
            ctl = CONTROL_SIGNALS.empty(n + 1)
            start_velocity_stage(S, SM, x[Y], x[V])
            status, k = _generic_loop(inputs, plant, P, T, x, D, S, SM, noise, ref,
                                      float(sample_time), substeps, out, ctl, ev_t, ev_kind,
                                      ev_count, F, GD, GM)
            if guarded:
                info["guard"] = trip_report(GM, float(sample_time), GD)
    if status != OK:
        raise SimulationError(status_message(status, bench, sample_time, substeps),
                              time=(k + 1) * sample_time,
                              state=STATE.as_dict(x))
    if stream is not None:
        return stream.result(_events(ev_t[: ev_count[0]], ev_kind[: ev_count[0]]),
                             sample_time, info)
    return _result(out, ctl, ev_t[: ev_count[0]], ev_kind[: ev_count[0]],
                   sample_time * record_every, info, internal_state=internal_state)


#: the whole-run path's recorded tables, made again only while a caller holds the last
_OUT = Spare()
_CTL = Spare()

#: samples in a chunk of a long run: a run of more samples, or one that keeps every Nth
#: sample, goes chunk by chunk (a multiple of N is taken), so that its reference and noise
#: tables are one chunk's, not the run's
_CHUNK = 131_072


def _chunked(loop, spec, trajectory, chain, n, every, P, T, x, D, S, SM, sample_time,
             substeps, ev_t, ev_kind, ev_count, F, GD, GM, *, stream=None,
             internal_state=False):
    """The closed loop in chunks of about _CHUNK samples, each going on from the last's
    state (the same run as one call); every ``every``-th sample kept, or each chunk
    handed to ``stream`` (chunks a multiple of its figure's bucket). Returns (status,
    the sample reached, the kept signals, the kept controller signals; None streamed)."""
    unit = every if stream is None else stream.bucket
    size = max(unit, _CHUNK // unit * unit)
    kept = n // every + 1
    out = SIGNALS.empty(kept) if stream is None else None
    ctl = CONTROL_SIGNALS.empty(kept) if stream is None else None
    k0 = 0
    while k0 < n:
        m = min(size, n - k0)
        final = k0 + m == n
        cols = m + 1 if final else m
        ref = np.ascontiguousarray(trajectory.evaluate((k0 + np.arange(cols)) * sample_time))
        noise = noise_table(chain, cols, start=k0)
        out_c = SIGNALS.empty(cols)
        ctl_c = CONTROL_SIGNALS.empty(cols)
        status, k = loop.run_closed_loop(P, T, x, D, spec.model, spec.gains, spec.memory,
                                         spec.constants, spec.state, S, SM, noise, ref,
                                         sample_time, substeps, out_c, ctl_c, ev_t, ev_kind,
                                         ev_count, k0, final, F, GD, GM)
        if status != OK:
            return status, k0 + k, out, ctl
        if stream is not None:
            stream.consume(_result(out_c, ctl_c, (), (), sample_time, {},
                                   internal_state=internal_state, k0=k0), k0)
            k0 += m
            continue
        # k0 is a multiple of every: the chunk's kept samples are its columns 0, N, 2N...
        j0 = k0 // every
        taken = out_c[:, ::every]
        out[:, j0:j0 + taken.shape[1]] = taken
        ctl[:, j0:j0 + taken.shape[1]] = ctl_c[:, ::every]
        k0 += m
    return OK, n, out, ctl


#: the memory a run may hold before it is refused [bytes] (PNEUMADRIVE_MEMORY_LIMIT, in
#: bytes or with a unit: "500 MB", "4 GB")
DEFAULT_MEMORY_LIMIT = 2 * 2**30


def memory_limit() -> float:
    import os

    text = os.environ.get("PNEUMADRIVE_MEMORY_LIMIT", "").strip()
    if not text:
        return float(DEFAULT_MEMORY_LIMIT)
    import re

    m = re.fullmatch(r"([0-9.eE+]+)\s*([kKMGT]i?B|B)?", text)
    scale = {None: 1, "B": 1, "kB": 1e3, "KB": 1e3, "MB": 1e6, "GB": 1e9, "TB": 1e12,
             "KiB": 2**10, "kiB": 2**10, "MiB": 2**20, "GiB": 2**30, "TiB": 2**40}
    try:
        value = float(m.group(1)) * scale[m.group(2)] if m else float("nan")
    except (KeyError, ValueError):
        value = float("nan")
    if not value > 0:
        raise ParameterError(f"PNEUMADRIVE_MEMORY_LIMIT = {text!r}: expected a size > 0, "
                             "e.g. 4 GB")
    return value


def check_memory(samples: int, rows: int, what: str, *, extra: int = 0) -> None:
    """Refuse, before allocating, a run whose tables (``rows`` float64 rows of
    ``samples``, plus ``extra`` float64 of working space) would exceed the memory limit."""
    need = 8.0 * (samples * rows + extra)
    limit = memory_limit()

    def size(b: float) -> str:
        return f"{b / 2**30:.1f} GiB" if b >= 2**30 else f"{b / 2**20:.0f} MiB"

    if need > limit:
        chunk = f" and a chunk's {size(8.0 * extra)} of work" if extra else ""
        raise ParameterError(
            f"{what}: {samples:,} samples x {rows} recorded rows{chunk} would hold "
            f"{size(need)}, "
            f"above the limit of {size(limit)} (PNEUMADRIVE_MEMORY_LIMIT); shorten the run, "
            "lengthen the sample time, keep every Nth sample (record_every, --record-every) "
            "or raise the limit")


@lru_cache(maxsize=4)
def _reference(trajectory: Trajectory, n: int, sample_time: float) -> np.ndarray:
    """(y_d, v_d, a_d, j_d) at k Ts, k = 0..n: the loops only read it, so a campaign's
    runs on one trajectory share it (a Trajectory is frozen, hence a key)."""
    return np.ascontiguousarray(trajectory.evaluate(np.arange(n + 1) * sample_time))


def _open_loop_faulted(plant, P, T, S, x, D, cmds, sample_time, substeps, out, ev_t, ev_kind,
                       ev_count, F):
    """The open-loop run with the plant's faults F (the generic path's kernels, sample by
    sample: run_open_loop is compiled without them)."""
    n = cmds.shape[0]
    Pc, Dc, Sc, SMc = cell(P), cell(D), cell(S), cell(SENSOR_MEMORY.zeros())
    noise = np.zeros((4, n + 1))  # ideal sensors: what is measured is not kept
    u_p = u_n = 0.0
    for k in range(n + 1):
        status = plant.plant_faults_measure(Pc, x, Dc, Sc, SMc, noise, k, F, sample_time,
                                            ev_t, ev_kind, ev_count)[0]
        if status != OK:
            return status, k
        if k == n:
            break
        u_p, u_n, _ = plant.plant_commands(Pc, F, None, None, k, 0.0, 0.0, 0.0, 0.0,
                                           cmds[k, 0], cmds[k, 1], 0.0)
        status = plant.plant_sample(Pc, T, Sc, SMc, x, Dc, k, u_p, u_n, sample_time, substeps,
                                    out, ev_t, ev_kind, ev_count)
        if status != OK:
            return status, k
    plant.plant_record(P, x, D, n, u_p, u_n, out)
    return OK, n


def _generic_loop(controller, plant, P, T, x, D, S, SM, noise, ref, sample_time, substeps, out,
                  ctl, ev_t, ev_kind, ev_count, F=NO_FAULTS, GD=None, GM=None):
    """The closed loop in Python around the compiled plant, for any controller, with the
    faults F and the guard GD (memory GM) as the compiled loop has them (None: none)."""
    n = ref.shape[1] - 1
    monitor = getattr(controller, "monitor", None)
    u_p = u_n = 0.0
    Pc, Dc, Sc, SMc = cell(P), cell(D), cell(S), cell(SM)
    GDc, GMc = (cell(GD), cell(GM)) if GD is not None else (None, None)
    hooks = F is not None or GD is not None
    refs = ref.T.tolist()
    for k in range(n + 1):
        if hooks:
            status, *reading = plant.plant_faults_measure(
                Pc, x, Dc, Sc, SMc, noise, k, F, sample_time, ev_t, ev_kind, ev_count)
            if status != OK:
                return status, k
            m = Measurement(*reading)
        else:
            m = Measurement(*plant.plant_measure(Pc, x, Dc, Sc, SMc, noise, k, NO_FAULTS))
        r = Reference(*refs[k])
        t = k * sample_time
        where = "reset"
        try:
            if k == 0:
                controller.reset(m, r)
            where = "step"
            value = controller.step(t, m, r)
        except (ParameterError, SimulationError):
            raise
        except Exception as exc:  # the user's code: its error, where and when
            raise SimulationError(f"the controller's {where} raised {type(exc).__name__}: "
                                  f"{exc}", time=t, state=STATE.as_dict(x)) from exc
        u_p, u_n = _commands(value, t, x)
        tripped = False
        if hooks:
            u_p, u_n, tripped = plant.plant_commands(Pc, F, GDc, GMc, k, m.y, m.v, m.p_P,
                                                     m.p_N, u_p, u_n, r.y_d)
        # CONTROL_SIGNALS: the reference, the supervisor's (mode, p_P_d, p_N_d), then
        # the measurement, in declaration order
        ctl[:3, k] = ref[:3, k]
        ctl[3:6, k] = monitor() if monitor else (0.0, 0.0, 0.0)
        if tripped:
            ctl[3, k] = GUARD_MODE
        ctl[6:, k] = m
        if k == n:
            break
        status = plant.plant_sample(Pc, T, Sc, SMc, x, Dc, k, u_p, u_n, sample_time, substeps,
                                    out, ev_t, ev_kind, ev_count)
        if status != OK:
            return status, k
    plant.plant_record(P, x, D, n, u_p, u_n, out)
    return OK, n


def _commands(value, t: float, x) -> tuple[float, float]:
    """A Python controller's step() value as (u_P, u_N): two finite real numbers, or a
    one-line error saying at which sample and what it returned."""
    def bad(why: str):
        shown = repr(value)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        return SimulationError(f"the controller's step returned {shown}: {why}", time=t,
                               state=STATE.as_dict(x))

    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise bad("expected (u_P, u_N), two numbers in V")
    if len(value) != 2:
        raise bad(f"expected (u_P, u_N), two numbers in V, got {len(value)} values")
    out = []
    for u in value:
        if isinstance(u, (bool, np.bool_)) or not isinstance(u, (int, float, np.integer,
                                                                   np.floating)):
            raise bad(f"expected real numbers, got a {type(u).__name__}")
        u = float(u)
        if not math.isfinite(u):
            raise bad("a command is not finite")
        out.append(u)
    return out[0], out[1]


def _events(ev_t, ev_kind) -> list[Event]:
    return [Event(float(tt), EVENT_NAMES[int(kk)]) for tt, kk in zip(ev_t, ev_kind)]


def _result(out, ctl, ev_t, ev_kind, sample_time, info, *, internal_state: bool,
            k0: int = 0) -> Result:
    """The Result: one contiguous array per declared signal, with its unit (samples k0
    on: a chunk of a run)."""
    t = (k0 + np.arange(out.shape[1])) * sample_time
    plant = SIGNALS.columns(out)
    signals = {name: col for name, col in plant.items() if internal_state or name != "z"}
    units = {name: SIGNALS.units[name] for name in signals}
    if ctl is not None:
        signals.update(CONTROL_SIGNALS.columns(ctl))
        units.update(CONTROL_SIGNALS.units)
    events = _events(ev_t, ev_kind)
    return Result(t=t, signals=signals, units=units, events=events, sample_time=sample_time,
                  info=info)
