"""The sampled-data loop: every sample a command is held (zero-order hold) on both valves
while the plant is integrated between samples in compiled code.

The one entry point is :func:`simulate`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


from ._compile import kernel
from .errors import ParameterError, SimulationError
from .params import Bench
from .plant.drive import (MAX_EVENTS_PER_STEP, advance, applied_force, chamber_temperatures, dry_friction, pack,
                          rates)
from .plant.friction import mode_at_rest
from .plant.layout import (EVENT_BUFFER_FULL, EVENT_NAMES, NON_FINITE, NON_POSITIVE_PRESSURE,
                           NX, OK, PN, PP, TOO_MANY_EVENTS, U_MAX, V, XN, XP, Y)
from .result import Event, Result

DEFAULT_SAMPLE_TIME = 1e-3
# Integration steps per sample: the smallest count that meets the accuracy bound
# (1 um, 100 Pa against a tight-tolerance reference) on the open-loop check.
DEFAULT_SUBSTEPS = 2

SIGNALS = (
    ("y", "m"), ("v", "m/s"), ("a", "m/s^2"), ("p_P", "Pa"), ("p_N", "Pa"),
    ("T_P", "K"), ("T_N", "K"), ("x_P", "V"), ("x_N", "V"), ("u_P", "V"), ("u_N", "V"),
    ("F_a", "N"), ("F_f", "N"), ("mode", "1"),
)
_STATUS = {
    NON_FINITE: "the state became non-finite (NaN or inf)",
    NON_POSITIVE_PRESSURE: "a chamber pressure fell to zero or below",
    TOO_MANY_EVENTS: f"more than {MAX_EVENTS_PER_STEP} friction or end-stop events in one integration step "
                     "(Zeno behaviour; try a smaller step)",
    EVENT_BUFFER_FULL: "the event buffer is full",
}


@dataclass(frozen=True)
class InitialState:
    """Initial state of the drive; spools start centred and at rest.

    Pressures default to the leakage equilibrium of a centred valve (phi(p) = 0), the
    state of a drive left with its valves at 0 V; temperatures default to T_S.
    """

    position: float = 0.0          # [m], in [-l/2, l/2]
    velocity: float = 0.0          # [m/s]
    pressure_p: float | None = None  # [Pa] absolute
    pressure_n: float | None = None  # [Pa] absolute
    temperature_p: float | None = None  # [K]
    temperature_n: float | None = None  # [K]


@kernel
def _record(out, k, x, modes, u_p, u_n, P):
    dx = rates(x, modes[0], u_p, u_n, P)
    t_p, t_n = chamber_temperatures(x[PP], x[PN], P)
    out[0, k] = x[Y]
    out[1, k] = x[V]
    out[2, k] = dx[V]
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


@kernel
def _healthy(x):
    for i in range(NX):
        if not np.isfinite(x[i]):
            return NON_FINITE
    if x[PP] <= 0.0 or x[PN] <= 0.0:
        return NON_POSITIVE_PRESSURE
    return OK


@kernel
def _as_tuple(a):
    return (a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9])


@kernel
def run_open_loop(P, state, modes, commands, sample_time, substeps, out, ev_t, ev_kind,
                  ev_count):
    """Open-loop sampled-data run: commands[k] is held over [k Ts, (k+1) Ts).

    ``state`` (NX floats) and ``modes`` are updated in place; out[:, k] records the plant
    at t = k Ts (before the k-th command acts) and out[:, n] the final state.
    Returns (status, samples done).
    """
    n = commands.shape[0]
    h = sample_time / substeps
    lim = P[U_MAX]
    u_p = 0.0
    u_n = 0.0
    x = _as_tuple(state)
    status = OK
    k = 0
    for k in range(n):
        t = k * sample_time
        u_p = min(max(commands[k, 0], -lim), lim)
        u_n = min(max(commands[k, 1], -lim), lim)
        _record(out, k, x, modes, u_p, u_n, P)
        for j in range(substeps):
            status, x = advance(x, modes, t + j * h, h, u_p, u_n, P, ev_t, ev_kind, ev_count)
            if status != OK:
                break
        if status == OK:
            status = _healthy(x)
        if status != OK:
            break
    for i in range(NX):
        state[i] = x[i]
    if status != OK:
        return status, k
    _record(out, n, x, modes, u_p, u_n, P)
    return OK, n


def leakage_equilibrium(bench: Bench) -> float:
    """The pressure [Pa] where a centred valve's leakage phi(p) = q_m(0, p) is zero."""
    from scipy.optimize import brentq

    from .plant.drive import characteristic

    q = characteristic(bench)
    lo, hi = bench.supply.exhaust_pressure, bench.supply.supply_pressure
    return brentq(lambda p: float(q(0.0, p)), lo * (1 + 1e-9), hi * (1 - 1e-9), xtol=1e-6)


def initial_vector(bench: Bench, initial: InitialState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate an initial state; return (x0, modes0, packed parameters)."""
    half = bench.cylinder.stroke / 2.0
    su = bench.supply
    if not -half <= initial.position <= half:
        raise ParameterError(f"initial.position = {initial.position:g} m: outside the stroke "
                             f"[{-half:g}, {half:g}] m")
    if not np.isfinite(initial.velocity) or abs(initial.velocity) > 100.0:
        raise ParameterError(f"initial.velocity = {initial.velocity:g} m/s: allowed range "
                             "[-100, 100] m/s")
    p_rest = None
    pressures = []
    for name in ("pressure_p", "pressure_n"):
        p = getattr(initial, name)
        if p is None:
            p_rest = leakage_equilibrium(bench) if p_rest is None else p_rest
            p = p_rest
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
    P = pack(bench, pressures[0], pressures[1], temps[0], temps[1])
    x0 = np.zeros(NX)
    x0[Y], x0[V], x0[PP], x0[PN] = initial.position, initial.velocity, pressures[0], pressures[1]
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


def simulate(bench: Bench, commands: np.ndarray | Callable[[float], tuple[float, float]], *,
             duration: float | None = None, sample_time: float = DEFAULT_SAMPLE_TIME,
             substeps: int = DEFAULT_SUBSTEPS, initial: InitialState | None = None,
             max_events: int = 100_000) -> Result:
    """Simulate the drive under open-loop valve commands held for one sample each.

    Parameters
    ----------
    bench : Bench
        The drive's parameters.
    commands : array of shape (n, 2) or callable
        (u_P, u_N) [V] per sample, or a function of t [s] giving them; saturated at the
        valve's command limit.
    duration : float, optional
        [s]; required with a function, checked against an array.
    sample_time : float
        Ts [s] of the zero-order hold, in (0, 0.1].
    substeps : int
        Runge-Kutta steps per sample, >= 1.
    initial : InitialState, optional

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
    cmds = _commands_array(commands, duration, sample_time)
    x, modes, P = initial_vector(bench, initial or InitialState())
    
    n = cmds.shape[0]
    out = np.empty((len(SIGNALS), n + 1))
    ev_t = np.zeros(max_events)
    ev_kind = np.zeros(max_events, dtype=np.int64)
    ev_count = np.zeros(1, dtype=np.int64)
    status, k = run_open_loop(P, x, modes, cmds, float(sample_time), substeps, out, ev_t,
                              ev_kind, ev_count)
    if status != OK:
        raise SimulationError(_STATUS[status], time=(k + 1) * sample_time, state=_state_dict(x))
    return _result(out, ev_t[: ev_count[0]], ev_kind[: ev_count[0]], sample_time,
                   info={"substeps": substeps})


def _state_dict(x: np.ndarray) -> dict[str, float]:
    names = ("y", "v", "p_P", "p_N", "x_P", "dx_P", "ddx_P", "x_N", "dx_N", "ddx_N")
    return {n: float(v) for n, v in zip(names, x)}


def _result(out, ev_t, ev_kind, sample_time, info) -> Result:
    t = np.arange(out.shape[1]) * sample_time
    signals = {name: out[i] for i, (name, _) in enumerate(SIGNALS)}
    units = dict(SIGNALS)
    events = [Event(float(tt), EVENT_NAMES[int(kk)]) for tt, kk in zip(ev_t, ev_kind)]
    return Result(t=t, signals=signals, units=units, events=events, sample_time=sample_time,
                  info=info)
