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
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._compile import kernel
from .control.base import TS_C, Controller, Measurement, Reference
from .control.switching import supervise
from .errors import ParameterError, SimulationError
from .params import Bench
from .plant.drive import (MAX_EVENTS_PER_STEP, advance, applied_force, chamber_temperatures,
                          dry_friction, pack)
from .plant.equilibrium import rest_pressures
from .plant.friction import mode_at_rest
from .plant.layout import (EVENT_BUFFER_FULL, EVENT_NAMES, NON_FINITE, NON_POSITIVE_PRESSURE,
                           MASS, NX, OK, PN, PP, TH_N, TH_P, TOO_MANY_EVENTS, U_MAX, V, VISCOUS,
                           XN, XP, Y)
from .result import Event, Result
from .sensing.sensors import (NM, SensorChain, measure, noise_table, pack_sensors,
                              start_velocity_stage, velocity_stage)
from .trajectory import Trajectory

DEFAULT_SAMPLE_TIME = 1e-3
# Integration steps per sample. One already meets the accuracy bound of the open-loop
# check (1 um, 100 Pa against a tight-tolerance reference: 0.26 um, 0.7 Pa); two keep it
# close in violent cases too (a full-open valve driving the carriage into an end stop,
# against steps of Ts/8: 7 um, 100 Pa with one, 0.25 um, 3 Pa with two). Scenarios may
# declare their own.
DEFAULT_SUBSTEPS = 2

SIGNALS = (
    ("y", "m"), ("v", "m/s"), ("a", "m/s^2"), ("p_P", "Pa"), ("p_N", "Pa"),
    ("T_P", "K"), ("T_N", "K"), ("x_P", "V"), ("x_N", "V"), ("u_P", "V"), ("u_N", "V"),
    ("F_a", "N"), ("F_f", "N"), ("mode", "1"),
)
# closed loop: the reference and the controller's own signals
CONTROL_SIGNALS = (
    ("y_d", "m"), ("v_d", "m/s"), ("a_d", "m/s^2"), ("ctrl_mode", "1"), ("p_P_d", "Pa"),
    ("p_N_d", "Pa"), ("y_meas", "m"), ("v_meas", "m/s"), ("a_meas", "m/s^2"),
    ("p_P_meas", "Pa"), ("p_N_meas", "Pa"),
)
_STATUS = {
    NON_FINITE: "the state became non-finite (NaN or inf)",
    NON_POSITIVE_PRESSURE: "a chamber pressure fell to zero or below",
    TOO_MANY_EVENTS: f"more than {MAX_EVENTS_PER_STEP} friction or end-stop events in one "
                     "integration step (Zeno behaviour; try a smaller step)",
    EVENT_BUFFER_FULL: "the event buffer is full",
}


@dataclass(frozen=True)
class InitialState:
    """Initial state of the drive; spools start centred and at rest.

    Pressures default to the rest pressures (:func:`~pneumadrive.plant.equilibrium.
    rest_pressures`: zero flow in both chambers under a push-pull command, zero applied
    force); temperatures default to T_S.
    """

    position: float | None = None  # [m], in [-l/2, l/2]; default 0 (closed loop: y_d(0))
    velocity: float = 0.0          # [m/s]
    pressure_p: float | None = None  # [Pa] absolute
    pressure_n: float | None = None  # [Pa] absolute
    temperature_p: float | None = None  # [K]
    temperature_n: float | None = None  # [K]


@kernel(inline=True)
def _record(out, k, x, modes, acc, u_p, u_n, P):
    t_p, t_n = chamber_temperatures(x, P)
    out[0, k] = x[Y]
    out[1, k] = x[V]
    out[2, k] = acc
    out[3, k] = x[PP]
    out[4, k] = x[PN]
    out[5, k] = t_p
    out[6, k] = t_n
    out[7, k] = x[XP]
    out[8, k] = x[XN]
    out[9, k] = u_p
    out[10, k] = u_n
    out[11, k] = applied_force(x, P)
    out[12, k] = dry_friction(x, modes[0], P)
    out[13, k] = modes[0]


@kernel(inline=True)
def _acceleration(x, modes, P):
    """The carriage's acceleration [m/s^2] (exactly 0 while stuck), as in rates()."""
    if modes[0] == 0:
        return 0.0
    return (applied_force(x, P) - P[VISCOUS] * x[V] - dry_friction(x, modes[0], P)) / P[MASS]


@kernel(inline=True)
def _healthy(x):
    for i in range(NX):
        if not np.isfinite(x[i]):
            return NON_FINITE
    if x[PP] <= 0.0 or x[PN] <= 0.0:
        return NON_POSITIVE_PRESSURE
    return OK


@kernel
def _as_tuple(a):
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11])


@kernel
def _saturate(u, lim):
    return min(max(u, -lim), lim)


@kernel
def _store(state, x):
    for i in range(NX):
        state[i] = x[i]


@kernel(inline=True)
def _sample(P, S, smem, x, modes, acc, k, t, u_p, u_n, sample_time, substeps, out, ev_t,
            ev_kind, ev_count):
    """Record the plant at sample k (its acceleration there is acc), then integrate it to
    the next sample with the commands held, and the velocity sensor's analogue stage
    with it: (status, new state)."""
    u_p = _saturate(u_p, P[U_MAX])
    u_n = _saturate(u_n, P[U_MAX])
    _record(out, k, x, modes, acc, u_p, u_n, P)
    h = sample_time / substeps
    status = OK
    for j in range(substeps):
        status, x = advance(x, modes, t + j * h, h, u_p, u_n, P, ev_t, ev_kind, ev_count)
        if status != OK:
            return status, x
        velocity_stage(S, smem, x[Y], x[V])
    return _healthy(x), x


@kernel(inline=True)
def _measure(S, smem, noise, k, x, acc):
    """The measurement chain at the sample (acc, exactly 0 while stuck, is the true
    acceleration that ideal sensors give)."""
    return measure(S, smem, noise, k, x[Y], x[V], acc, x[PP], x[PN])


@kernel
def run_open_loop(P, S, smem, state, modes, commands, sample_time, substeps, out, ev_t,
                  ev_kind, ev_count):
    """Open-loop sampled-data run: commands[k] is held over [k Ts, (k+1) Ts).

    ``state`` (NX floats) and ``modes`` are updated in place; out[:, k] records the plant
    at t = k Ts (before the k-th command acts) and out[:, n] the final state.
    Returns (status, samples done).
    """
    n = commands.shape[0]
    x = _as_tuple(state)
    status = OK
    k = 0
    for k in range(n):
        status, x = _sample(P, S, smem, x, modes, _acceleration(x, modes, P), k,
                            k * sample_time, commands[k, 0], commands[k, 1], sample_time,
                            substeps, out, ev_t, ev_kind, ev_count)
        if status != OK:
            break
    _store(state, x)
    if status != OK:
        return status, k
    _record(out, n, x, modes, _acceleration(x, modes, P), _saturate(commands[n - 1, 0], P[U_MAX]),
            _saturate(commands[n - 1, 1], P[U_MAX]), P)
    return OK, n


@kernel(inline=True)
def _record_control(ctl, k, ref, mem, y, v, a, p_p, p_n):
    ctl[0, k] = ref[0, k]
    ctl[1, k] = ref[1, k]
    ctl[2, k] = ref[2, k]
    ctl[3, k] = mem[0]
    ctl[4, k] = mem[1]
    ctl[5, k] = mem[2]
    ctl[6, k] = y
    ctl[7, k] = v
    ctl[8, k] = a
    ctl[9, k] = p_p
    ctl[10, k] = p_n


@kernel
def run_closed_loop(P, state, modes, C, mem, S, smem, noise, ref, sample_time, substeps, out,
                    ctl, ev_t, ev_kind, ev_count):
    """Closed-loop run of a built-in law (packed in C, state mem) on the reference
    ref[:, k] = (y_d, v_d, a_d, j_d) at t = k Ts, k = 0..n, measured by the chain S
    (state smem, standard normals noise[:, k]). Returns (status, samples done).
    """
    n = ref.shape[1] - 1
    x = _as_tuple(state)
    start_velocity_stage(S, smem, x[Y], x[V])
    status = OK
    k = 0
    u_p = 0.0
    u_n = 0.0
    acc = 0.0
    for k in range(n + 1):
        acc = _acceleration(x, modes, P)
        y, v, a, p_p, p_n = _measure(S, smem, noise, k, x, acc)
        u_p, u_n = supervise(C, mem, y, v, a, p_p, p_n, ref[0, k], ref[1, k], ref[2, k],
                             ref[3, k])
        _record_control(ctl, k, ref, mem, y, v, a, p_p, p_n)
        if k == n:
            break
        status, x = _sample(P, S, smem, x, modes, acc, k, k * sample_time, u_p, u_n,
                            sample_time, substeps, out, ev_t, ev_kind, ev_count)
        if status != OK:
            break
    _store(state, x)
    if status != OK:
        return status, k
    _record(out, n, x, modes, acc, _saturate(u_p, P[U_MAX]), _saturate(u_n, P[U_MAX]), P)
    return OK, n


@kernel
def plant_sample(P, S, smem, state, modes, k, u_p, u_n, sample_time, substeps, out, ev_t,
                 ev_kind, ev_count):
    """The generic path's step: one sample of the plant from Python; returns the status."""
    x = _as_tuple(state)
    status, x = _sample(P, S, smem, x, modes, _acceleration(x, modes, P), k, k * sample_time,
                        u_p, u_n, sample_time, substeps, out, ev_t, ev_kind, ev_count)
    _store(state, x)
    return status


@kernel
def plant_measure(P, state, modes, S, smem, noise, k):
    """The generic path's measurement (the same chain as the compiled loop)."""
    x = _as_tuple(state)
    return _measure(S, smem, noise, k, x, _acceleration(x, modes, P))


@kernel
def plant_record(P, state, modes, k, u_p, u_n, out):
    x = _as_tuple(state)
    _record(out, k, x, modes, _acceleration(x, modes, P), _saturate(u_p, P[U_MAX]),
            _saturate(u_n, P[U_MAX]), P)


def initial_vector(bench: Bench, initial: InitialState, *, position: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate an initial state; return (x0, modes0, packed parameters).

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
    P = pack(bench, temps[0], temps[1])
    x0 = np.zeros(NX)
    x0[Y], x0[V], x0[PP], x0[PN] = initial.position, initial.velocity, pressures[0], pressures[1]
    x0[TH_P] = x0[TH_N] = 1.0
    stop = 1 if initial.position == half else (-1 if initial.position == -half else 0)
    if initial.velocity != 0.0:
        mode = 1 if initial.velocity > 0 else -1
        if mode == stop:
            raise ParameterError(f"initial.velocity = {initial.velocity:g} m/s: points into "
                                 "the end stop the carriage starts at")
        stop = 0
    else:
        mode = int(mode_at_rest(float(applied_force(x0, P)), bench.friction.static_force_pos,
                                bench.friction.static_force_neg, stop))
    return x0, np.array([mode, stop], dtype=np.int64), P


def _commands_array(commands, duration, sample_time) -> np.ndarray:
    if callable(commands):
        if duration is None:
            raise ParameterError("duration: required when commands is a function of time")
        n = int(round(duration / sample_time))
        arr = np.array([np.broadcast_to(np.asarray(commands(k * sample_time), float), (2,))
                        for k in range(n)], dtype=float).reshape(n, 2)
    else:
        arr = np.asarray(commands, dtype=float)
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
             compiled: bool = True, max_events: int = 100_000) -> Result:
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

    Returns
    -------
    Result
        Signals at t = k Ts, k = 0..n, and the plant's events.

    Raises
    ------
    ParameterError
        Bad input. SimulationError: the state went non-finite or non-physical.
    """
    if not isinstance(bench, Bench):
        raise ParameterError(f"bench: expected a Bench, got {type(bench).__name__}")
    if not (isinstance(sample_time, (int, float)) and 0.0 < sample_time <= 0.1):
        raise ParameterError(f"sample_time = {sample_time!r} s: allowed range (0, 0.1] s")
    if isinstance(substeps, bool) or not isinstance(substeps, int) or not 1 <= substeps <= 10_000:
        raise ParameterError(f"substeps = {substeps!r}: expected an integer in [1, 10000]")
    if duration is not None and not (isinstance(duration, (int, float)) and duration > 0):
        raise ParameterError(f"duration = {duration!r} s: must be > 0")
    closed = hasattr(inputs, "step") and hasattr(inputs, "reset")
    initial = initial or InitialState()
    ev_t = np.empty(max_events)
    ev_kind = np.empty(max_events, dtype=np.int64)
    ev_count = np.zeros(1, dtype=np.int64)
    info = {"substeps": substeps, "sample_time": sample_time,
            "stiction_band": (-bench.friction.static_force_neg, bench.friction.static_force_pos)}
    if not closed:
        if trajectory is not None:
            raise ParameterError("trajectory: only used with a controller (inputs has no step())")
        cmds = _commands_array(inputs, duration, sample_time)
        x, modes, P = initial_vector(bench, initial)
        out = np.empty((len(SIGNALS), cmds.shape[0] + 1))
        S = pack_sensors(SensorChain.ideal_sensors(), bench.cylinder.stroke, sample_time, substeps)
        status, k = run_open_loop(P, S, np.zeros(NM), x, modes, cmds, float(sample_time),
                                  substeps, out, ev_t, ev_kind, ev_count)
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
        ref = np.ascontiguousarray(trajectory.evaluate(np.arange(n + 1) * sample_time))
        chain = sensors or SensorChain.ideal_sensors()
        if not isinstance(chain, SensorChain):
            raise ParameterError(f"sensors: expected a SensorChain, got {type(chain).__name__}")
        S = pack_sensors(chain, bench.cylinder.stroke, float(sample_time), substeps)
        smem = np.zeros(NM)
        noise = noise_table(chain, n + 1)
        info["sensors"] = "ideal" if chain.ideal else f"bench (seed {chain.seed})"
        x, modes, P = initial_vector(bench, initial, position=float(ref[0, 0]))
        out = np.empty((len(SIGNALS), n + 1))
        ctl = np.empty((len(CONTROL_SIGNALS), n + 1))
        packed = inputs.compiled() if hasattr(inputs, "compiled") else None
        if packed is not None:
            # laws with integrators are discretised for one sample time
            law_ts = float(packed[0][TS_C])
            if law_ts > 0.0 and abs(law_ts - sample_time) > 1e-12 * sample_time:
                raise ParameterError(f"sample_time = {sample_time:g} s: the controller was made "
                                     f"for {law_ts:g} s (its sample_time argument)")
        if not compiled:
            packed = None
        info["path"] = "compiled" if packed is not None else "generic"
        if packed is not None:
            C, mem = packed
            status, k = run_closed_loop(P, x, modes, C, mem, S, smem, noise, ref,
                                        float(sample_time), substeps, out, ctl, ev_t, ev_kind,
                                        ev_count)
        else:
            start_velocity_stage(S, smem, x[Y], x[V])
            status, k = _generic_loop(inputs, P, x, modes, S, smem, noise, ref,
                                      float(sample_time), substeps, out, ctl, ev_t, ev_kind,
                                      ev_count)
    if status != OK:
        raise SimulationError(_STATUS[status], time=(k + 1) * sample_time, state=_state_dict(x))
    return _result(out, ctl, ev_t[: ev_count[0]], ev_kind[: ev_count[0]], sample_time, info)


def _generic_loop(controller, P, x, modes, S, smem, noise, ref, sample_time, substeps, out,
                  ctl, ev_t, ev_kind, ev_count):
    """The closed loop in Python around the compiled plant, for any controller."""
    n = ref.shape[1] - 1
    monitor = getattr(controller, "monitor", None)
    u_p = u_n = 0.0
    for k in range(n + 1):
        m = Measurement(*plant_measure(P, x, modes, S, smem, noise, k))
        r = Reference(*(float(v) for v in ref[:, k]))
        if k == 0:
            controller.reset(m, r)
        u_p, u_n = (float(u) for u in controller.step(k * sample_time, m, r))
        if not (np.isfinite(u_p) and np.isfinite(u_n)):
            raise SimulationError("the controller returned a non-finite command",
                                  time=k * sample_time, state=_state_dict(x))
        ctl[:3, k] = ref[:3, k]
        ctl[3:6, k] = monitor() if monitor else (0.0, 0.0, 0.0)
        ctl[6:, k] = m
        if k == n:
            break
        status = plant_sample(P, S, smem, x, modes, k, u_p, u_n, sample_time, substeps, out,
                              ev_t, ev_kind, ev_count)
        if status != OK:
            return status, k
    plant_record(P, x, modes, n, u_p, u_n, out)
    return OK, n


def _state_dict(x: np.ndarray) -> dict[str, float]:
    names = ("y", "v", "p_P", "p_N", "x_P", "dx_P", "ddx_P", "x_N", "dx_N", "ddx_N",
             "theta_P", "theta_N")
    return {n: float(v) for n, v in zip(names, x)}


def _result(out, ctl, ev_t, ev_kind, sample_time, info) -> Result:
    t = np.arange(out.shape[1]) * sample_time
    signals = {name: out[i] for i, (name, _) in enumerate(SIGNALS)}
    units = dict(SIGNALS)
    if ctl is not None:
        signals.update({name: ctl[i] for i, (name, _) in enumerate(CONTROL_SIGNALS)})
        units.update(CONTROL_SIGNALS)
    events = [Event(float(tt), EVENT_NAMES[int(kk)]) for tt, kk in zip(ev_t, ev_kind)]
    return Result(t=t, signals=signals, units=units, events=events, sample_time=sample_time,
                  info=info)
