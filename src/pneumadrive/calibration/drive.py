"""Drive recordings replayed into the model, by multiple shooting, and the bench fitted to
them (the mechanics by the drive's own force balance, :func:`friction_from_force_balance`).

A replay of a whole recording drifts away from it for the smallest parameter error (the
position integrates the force, and a sticking carriage turns a force error into a
different breakaway time), so the recording is cut into windows (:data:`WINDOW`), and
each window is simulated from the state measured at its start (:class:`Restart`: the
position, velocity and pressures from local fits of the readings, the sensors' bows and
the pressure sensors' play taken out; the spools from the command history; the chambers'
temperatures from their pressures). Inside a window the recorded commands are replayed
(held from sample to sample, on a uniform grid at the recording's median step), and the
simulated readings (through the bench's measurement chain without its noise, or ideal
sensors) are compared with the recorded ones at the recorded instants.

The velocity reading is compared too where the recording holds it (the chain's analogue
velocity stage modelled from the reading at the window's start). The residuals are
weighted by the position's and the pressures' A/D steps and by the velocity's noise (a
window's misses are mostly model error, not noise: docs/MODEL.md section 12 says why and
what weighting by the noise did) and fitted with a soft-L1 loss; the covariance is the
cluster-robust sandwich over the windows. The parameters are fitted in the logarithm where they are positive (scale-free
steps and intervals), linearly where they may be zero (docs/MODEL.md section 12).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from pneumadrive.calibration.friction_tests import local_fit
from pneumadrive.calibration.recording import Recording, check_commands
from pneumadrive.errors import ParameterError, SimulationError
from pneumadrive.jit.dispatcher import kernel

#: the window of multiple shooting [s]: short, where a replay drifts least
WINDOW = 0.1
#: a velocity estimate below this [m/s] starts a window at rest
REST = 5e-4
#: the signals of a drive recording that are fitted (each window starts from them)
FITTED = ("y_meas", "p_P_meas", "p_N_meas")
#: fitted too where the recording holds it
OPTIONAL = ("v_meas",)
#: the parameters fitted by default to drive recordings (what they pin: docs/MODEL.md 12)
DEFAULT_FREE = ("load.mass", "load.viscous_friction",
                "friction.static_force_pos", "friction.static_force_neg",
                "friction.coulomb_force_pos", "friction.coulomb_force_neg",
                "friction.stribeck_constant",
                "cylinder.dead_volume_p", "cylinder.dead_volume_n")


@kernel
def _play(analogue, held, half, out):
    """The pressure sensor's hysteresis (a play of half-width ``half`` starting at
    ``held``), as the chain's kernel runs it, over a window's samples."""
    for k in range(analogue.size):
        held = min(max(held, analogue[k] - half), analogue[k] + half)
        out[k] = held


@kernel
def _velocity_stage(u, held, decay, ramp, out):
    """The chain's analogue velocity stage (a first-order low-pass, exact for an input
    linear between samples), from its output ``held`` at the first sample."""
    x = held
    out[0] = x
    for k in range(1, u.size):
        x = decay * x + (1.0 - decay) * u[k - 1] + (u[k] - u[k - 1]) * ramp
        out[k] = x


@kernel
def _spool_states(phi, gamma, u, starts, out):
    """Eq. 1's spool state (x, x', x'') at each grid index of ``starts``, from rest at the
    grid's start, under the held commands u: x_{k+1} = phi x_k + gamma u_k."""
    x0 = 0.0
    x1 = 0.0
    x2 = 0.0
    j = 0
    for k in range(u.size):
        while j < starts.size and starts[j] == k:
            out[j, 0] = x0
            out[j, 1] = x1
            out[j, 2] = x2
            j += 1
        y0 = phi[0, 0] * x0 + phi[0, 1] * x1 + phi[0, 2] * x2 + gamma[0] * u[k]
        y1 = phi[1, 0] * x0 + phi[1, 1] * x1 + phi[1, 2] * x2 + gamma[1] * u[k]
        y2 = phi[2, 0] * x0 + phi[2, 1] * x1 + phi[2, 2] * x2 + gamma[2] * u[k]
        x0, x1, x2 = y0, y1, y2


def spools_at(bench, commands: np.ndarray, starts: np.ndarray, sample_time: float,
              substeps: int = 2):
    """The two spools' states (x, x', x'') at the windows' starts, from the command
    history (the spools' dynamics do not depend on the pressures; the valves' hysteresis
    play is left out): shape (windows, 2, 3). The spools are integrated as the plant
    integrates them, ``substeps`` Runge-Kutta steps a sample with the command held (Eq. 1
    is linear: one step is a matrix), so that a window starts where the model's own
    spools would be."""
    a11, a12, a13 = bench.valve.coefficients()
    h = sample_time / substeps
    z = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-a13, -a12, -a11]]) * h
    eye = np.eye(3)
    z2 = z @ z
    z3 = z2 @ z
    step = eye + z + z2 / 2 + z3 / 6 + z3 @ z / 24          # RK4 on x' = A x
    drive = (eye + z / 2 + z2 / 6 + z3 / 24) @ np.array([0.0, 0.0, a13 * h])   # ... + B u
    phi, gamma = eye, np.zeros(3)
    for _ in range(substeps):        # the sample's steps, the command held
        phi, gamma = step @ phi, step @ gamma + drive
    phi, gamma = np.ascontiguousarray(phi), np.ascontiguousarray(gamma)
    limit = bench.valve.command_limit
    out = np.zeros((starts.size, 2, 3))
    for side in (0, 1):
        u = np.ascontiguousarray(np.clip(commands[:, side], -limit, limit))
        states = np.zeros((starts.size, 3))
        _spool_states(phi, gamma, u, starts.astype(np.int64), states)
        out[:, side, :] = states
    return out


def _quiet(chain):
    """The chain as the fit models it: bows, hysteresis widths and A/D kept, the position's
    and the pressures' noise out (their residuals are weighted by the A/D step alone),
    the velocity's noise kept (its weight; see the module's docstring)."""
    return chain.with_changes(pressure_precision=0.0, position_precision=0.0)


@dataclass(frozen=True)
class _Chain:
    """The measurement chain's deterministic part: the potentiometer's bow, the pressure
    sensors' bow and hysteresis play, the analogue velocity stage, the A/D steps, and
    each channel's noise and A/D step (the residuals' weights)."""

    ideal: bool
    y_low: float
    y_range: float
    lin_y: float
    step_y: float
    fs_p: float
    nl_p: float
    step_p: float
    sigma_y: float
    sigma_p: float
    half_h: float = 0.0
    w_v: float = 0.0          # the velocity stage's cut-off [rad/s]
    v_range: float = math.inf
    step_v: float = 0.0
    sigma_v: float = 1e-6

    @classmethod
    def of(cls, chain, stroke: float) -> "_Chain":
        levels = 2.0 ** chain.adc_bits - 1.0
        step_y, step_p = stroke / levels, chain.pressure_full_scale / levels
        if chain.ideal:
            return cls(True, -stroke / 2, stroke, 0.0, 0.0, chain.pressure_full_scale, 0.0, 0.0,
                       1e-6, 100.0)
        step_v = 2.0 * chain.velocity_range / levels
        return cls(False, -stroke / 2, stroke, chain.position_linearity, step_y,
                   chain.pressure_full_scale, chain.pressure_nonlinearity * chain.pressure_full_scale,
                   step_p,
                   math.hypot(chain.position_precision / 3.0, step_y / math.sqrt(12.0)),
                   math.hypot(chain.pressure_precision / 3.0, step_p / math.sqrt(12.0)),
                   0.5 * chain.pressure_hysteresis * chain.pressure_full_scale,
                   2.0 * math.pi * chain.velocity_cutoff, chain.velocity_range, step_v,
                   math.hypot(chain.velocity_noise, step_v / math.sqrt(12.0)))

    def _adc(self, value, low, high, step):
        value = np.clip(value, low, high)
        return low + step * np.floor((value - low) / step + 0.5) if step > 0 else value

    def position(self, y):
        s = (y - self.y_low) / self.y_range
        bowed = y + self.lin_y * self.y_range * (8.0 * s * (1.0 - s) - 1.0)
        return self._adc(bowed, self.y_low, self.y_low + self.y_range, self.step_y)

    def slope(self, y):
        """d/dy of the potentiometer's output (the velocity stage differentiates it)."""
        s = (y - self.y_low) / self.y_range
        return 1.0 + 8.0 * self.lin_y * (1.0 - 2.0 * s)

    def velocity(self, y, v, held: float, sample_time: float):
        """The velocity readings of the motion (y, v) sampled every ``sample_time``, the
        analogue stage starting at ``held``."""
        if self.ideal:
            return np.asarray(v, dtype=float)
        u = np.ascontiguousarray(self.slope(np.asarray(y)) * np.asarray(v))
        w_h = self.w_v * sample_time
        decay = math.exp(-w_h)
        out = np.empty_like(u)
        _velocity_stage(u, float(held), decay, 1.0 - (1.0 - decay) / w_h, out)
        return self._adc(out, -self.v_range, self.v_range, self.step_v)

    def pressure(self, p, held: float):
        """The readings of the pressures p, the play starting at ``held``."""
        s = p / self.fs_p
        analogue = np.ascontiguousarray(p + self.nl_p * 4.0 * s * (1.0 - s))
        if self.half_h > 0.0:
            played = np.empty_like(analogue)
            _play(analogue, float(held), self.half_h, played)
            analogue = played
        return self._adc(analogue, 0.0, self.fs_p, self.step_p)

    def true_position(self, y_meas):
        """The position whose reading is ``y_meas`` (the bow inverted, two iterations)."""
        y = np.asarray(y_meas, dtype=float)
        for _ in range(2):
            s = (y - self.y_low) / self.y_range
            y = y_meas - self.lin_y * self.y_range * (8.0 * s * (1.0 - s) - 1.0)
        return y

    def true_pressure(self, p_meas):
        p = np.asarray(p_meas, dtype=float)
        for _ in range(2):
            s = p / self.fs_p
            p = p_meas - self.nl_p * 4.0 * s * (1.0 - s)
        return p

    def sigma(self, name: str) -> float:
        """The channel's noise with its A/D step [SI]: what a residual is weighted by."""
        return {"y_meas": self.sigma_y, "v_meas": self.sigma_v}.get(name, self.sigma_p)


class Restart(NamedTuple):
    """The state a window starts from, as measured: position [m], velocity [m/s],
    pressures [Pa] (the sensors' bows out), the pressure sensors' play outputs [Pa], the
    chambers' temperatures [K] and the analogue velocity stage's output [m/s]."""

    y: float
    v: float
    p_p: float
    p_n: float
    held_p: float
    held_n: float
    t_p: float
    t_n: float
    v_f: float = 0.0


@dataclass
class DriveReplay:
    """A drive recording prepared for the fit: its uniform command grid, its windows and
    the measured state at the start of each."""

    recording: Recording
    sample_time: float
    commands: np.ndarray            # (n, 2) on the grid, held
    starts: np.ndarray              # the windows' first grid index
    lengths: np.ndarray             # their lengths [samples]
    window_of: np.ndarray = field(repr=False)   # the window of each recorded sample
    restart: list = field(repr=False)           # per window: its Restart
    #: the readings compared: :data:`FITTED` and those of :data:`OPTIONAL` recorded
    signals: tuple = FITTED


def prepare(recording: Recording, bench, chain, *, window: float = WINDOW) -> DriveReplay:
    """Cut a drive recording into windows and measure the state at each window's start."""
    if recording.kind != "drive":
        raise ParameterError(f"{recording.path}: a {recording.kind} test, not a drive "
                             "recording (t [s], u_P [V], u_N [V], ...)")
    missing = [n for n in FITTED if n not in recording]
    if missing:
        raise ParameterError(f"{recording.path}: no column '{missing[0]} "
                             f"[{'m' if missing[0] == 'y_meas' else 'Pa'}]'; a drive recording "
                             "is fitted on the position and both pressures (each window starts "
                             "from them)")
    check_commands(recording, bench.valve.command_limit)
    t = recording.t
    steps = np.diff(t)
    ts = float(np.median(steps))
    if not 1e-5 <= ts <= 0.1:
        raise ParameterError(f"{recording.path}: a median sample time of {ts:g} s; allowed "
                             "[1e-05, 0.1] s")
    per_window = max(int(round(window / ts)), 5)
    n = int(np.floor((t[-1] - t[0]) / ts + 1e-9)) + 1
    if n < per_window:
        raise ParameterError(f"{recording.path}: {t[-1] - t[0]:.3g} s long; a drive recording "
                             f"needs at least one window of {window:g} s")
    grid = t[0] + ts * np.arange(n)
    held = np.clip(np.searchsorted(t, grid + 1e-9 * ts, side="right") - 1, 0, t.size - 1)
    commands = np.ascontiguousarray(np.stack([recording["u_P"][held], recording["u_N"][held]],
                                             axis=1))
    starts = np.arange(0, n - per_window // 2, per_window)
    lengths = np.minimum(per_window, n - starts)
    lengths[-1] = n - starts[-1]
    model = _Chain.of(chain, bench.cylinder.stroke)
    # the state at each window's start: a local fit over +-8 ms of the readings (it
    # averages the noise of a carriage at rest), the sensors' bows taken out; the
    # pressure sensors' play holds its output (the reading) until the pressure has moved
    # by its half-width: a rising pressure is that much above the reading
    first = np.minimum(np.searchsorted(t, grid[starts] - 1e-9 * ts), t.size - 1)
    hw = max(0.008, 3 * ts)
    y0, v0, _ = local_fit(t, model.true_position(recording["y_meas"]), hw, first)
    readings, pressures = {}, {}
    for c in ("P", "N"):
        held, slope, _ = local_fit(t, recording[f"p_{c}_meas"], hw, first)
        moving = np.abs(slope) * hw > model.half_h
        readings[c] = held
        pressures[c] = model.true_pressure(held + np.where(moving, np.sign(slope), 0.0)
                                           * model.half_h)
    su = bench.supply
    half = bench.cylinder.stroke / 2
    # the chambers' temperatures, not measured: the air at the supply's temperature when
    # the recording starts, then, in polytropic chambers, following its pressure
    # (T^k p^(1-k) constant, Eq. 2); in chambers that exchange heat with the walls, at
    # the supply's temperature (the walls')
    from pneumadrive.plant.chamber import POLYTROPIC, chamber_plugin

    t_s = su.supply_temperature
    temperatures = {}
    for c in ("P", "N"):
        if chamber_plugin(bench) is POLYTROPIC:
            k = bench.air.polytropic_index
            p_first = float(local_fit(t, model.true_pressure(recording[f"p_{c}_meas"]), hw,
                                      [0])[0][0])
            temperatures[c] = t_s * (np.maximum(pressures[c], 1.0) / p_first) ** ((k - 1) / k)
        else:
            temperatures[c] = np.full(starts.size, t_s)
    restart = [Restart(float(np.clip(y0[w], -half, half)),
                       float(v0[w]) if abs(v0[w]) > REST else 0.0,
                       float(np.clip(pressures["P"][w], su.exhaust_pressure, su.supply_pressure)),
                       float(np.clip(pressures["N"][w], su.exhaust_pressure, su.supply_pressure)),
                       float(readings["P"][w]), float(readings["N"][w]),
                       float(np.clip(temperatures["P"][w], 100.0, 600.0)),
                       float(np.clip(temperatures["N"][w], 100.0, 600.0)))
               for w in range(starts.size)]
    # the velocity stage's output at each start: the reading's local fit, where recorded
    if "v_meas" in recording:
        v_f = local_fit(t, recording["v_meas"], hw, first)[0]
    else:
        v_f = model.slope(y0) * v0
    restart = [r._replace(v_f=float(v_f[w])) for w, r in enumerate(restart)]
    window_of = np.clip(np.searchsorted(grid[starts], t + 1e-9 * ts, side="right") - 1,
                        0, starts.size - 1)
    signals = FITTED + tuple(n for n in OPTIONAL if n in recording)
    return DriveReplay(recording, ts, commands, starts, lengths, window_of, restart, signals)


def predict(replay: DriveReplay, bench, chain, *, substeps: int = 2) -> dict[str, np.ndarray]:
    """The model's readings at the recording's instants, each window simulated from its
    measured start (see the module's docstring)."""
    from pneumadrive.engine.simulate import InitialState, simulate

    model = _Chain.of(chain, bench.cylinder.stroke)
    t = replay.recording.t
    ts = replay.sample_time
    t0 = t[0]
    out = {name: np.empty(t.size) for name in replay.signals}
    window_of = replay.window_of
    spools = spools_at(bench, replay.commands, replay.starts, ts, substeps)
    for w, (i0, n) in enumerate(zip(replay.starts, replay.lengths)):
        s = replay.restart[w]
        v = 0.0 if s.v != 0.0 and abs(s.y) >= bench.cylinder.stroke / 2 else s.v
        initial = InitialState(position=s.y, velocity=v, pressure_p=s.p_p, pressure_n=s.p_n,
                               temperature_p=s.t_p, temperature_n=s.t_n,
                               spool_p=tuple(spools[w, 0]), spool_n=tuple(spools[w, 1]))
        r = simulate(bench, replay.commands[i0:i0 + n], sample_time=ts, substeps=substeps,
                     initial=initial)
        pick = np.flatnonzero(window_of == w)
        local = (t[pick] - t0) / ts - i0            # the recorded instants on the grid
        grid = np.arange(r["y"].size, dtype=float)   # the samples and the end state
        y_sim = np.interp(local, grid, r["y"])
        out["y_meas"][pick] = model.position(y_sim)
        out["p_P_meas"][pick] = model.pressure(np.interp(local, grid, r["p_P"]), s.held_p)
        out["p_N_meas"][pick] = model.pressure(np.interp(local, grid, r["p_N"]), s.held_n)
        if "v_meas" in out:
            readings = model.velocity(r["y"], r["v"], s.v_f, ts)
            out["v_meas"][pick] = np.interp(local, grid, readings)
    return out


# --- the fit -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Free:
    """A fitted parameter: its dotted name, unit, bounds [SI] and whether it is fitted in
    its logarithm."""

    name: str
    unit: str
    low: float
    high: float
    log: bool


def free_parameter(bench, spec: str) -> Free:
    """``NAME`` or ``NAME=LO:HI`` (units allowed, e.g. ``friction.static_force_pos=50 N:300
    N``) for a dotted bench parameter; without bounds: a fifth to five times the start
    (0 to 1000 in SI units for one that starts at 0)."""
    from pneumadrive.units import parse_quantity

    name, _, bounds = spec.partition("=")
    name = name.strip()
    value, unit = _value_and_unit(bench, name)
    if bounds:
        lo_text, sep, hi_text = bounds.partition(":")
        if not sep:
            raise ParameterError(f"--free {spec!r}: bounds are LO:HI, e.g. {name}=1 {unit}:9 {unit}")
        low = parse_quantity(f"{name} (low bound)", lo_text.strip(), unit)
        high = parse_quantity(f"{name} (high bound)", hi_text.strip(), unit)
    elif value > 0:
        low, high = value / 5.0, value * 5.0
    else:
        low, high = 0.0, 1000.0
    if not low < high:
        raise ParameterError(f"--free {spec!r}: the low bound {low:g} {unit} must be below the "
                             f"high bound {high:g} {unit}")
    if not low <= value <= high:
        raise ParameterError(f"--free {spec!r}: the starting value {value:g} {unit} (the bench's) "
                             f"is outside [{low:g}, {high:g}] {unit}")
    return Free(name, unit, float(low), float(high), log=low > 0)


def _value_and_unit(bench, name: str):
    from dataclasses import fields

    section, _, key = name.partition(".")
    sec = getattr(bench, section, None) if section and key else None
    if sec is None or not hasattr(sec, "__dataclass_fields__"):
        raise ParameterError(f"--free {name!r}: not a bench parameter (a dotted name such as "
                             "load.mass)")
    for owner in (sec, getattr(sec, "options", None)):
        if owner is None:
            continue
        for f in fields(owner):
            if f.name == key and "unit" in f.metadata:
                return float(getattr(owner, key)), f.metadata["unit"]
    raise ParameterError(f"--free {name!r}: [{section}] has no numeric parameter {key!r}")


def bench_with(bench, free: list[Free], values) -> object:
    """``bench`` with the free parameters set; a Coulomb force above its side's static one
    is held at it (the bench refuses F_c > F_s)."""
    changes = {f.name: float(v) for f, v in zip(free, values)}
    fr = bench.friction
    for side in ("pos", "neg"):
        fs = changes.get(f"friction.static_force_{side}", getattr(fr, f"static_force_{side}"))
        key = f"friction.coulomb_force_{side}"
        fc = changes.get(key, getattr(fr, f"coulomb_force_{side}"))
        if fc > fs:
            changes[key] = fs
    return bench.replace(**changes)


@dataclass(frozen=True)
class DriveFit:
    """The bench fitted to drive recordings: the fitted bench, each free parameter's
    estimate (value, unit, standard error, 95 % interval, whether the data pin it and
    why not), their correlation matrix, the cost, and each recording's residuals."""

    bench: object
    free: list
    estimates: dict
    correlation: np.ndarray
    cost: float
    converged: bool
    message: str
    evaluations: int
    residuals: dict          # recording name -> {signal: (rms, largest)} [SI]
    predictions: dict = field(repr=False)   # recording name -> {signal: array}


def _residuals(replays, bench, chain, substeps):
    parts, raw = [], {}
    model = _Chain.of(chain, bench.cylinder.stroke)
    for rp in replays:
        out = predict(rp, bench, chain, substeps=substeps)
        raw[rp.recording.name] = out
        for name in rp.signals:
            parts.append((out[name] - rp.recording[name]) / model.sigma(name))
    return np.concatenate(parts), raw


def _summary(replays, raw):
    stats = {}
    for rp in replays:
        out = raw[rp.recording.name]
        stats[rp.recording.name] = {
            name: (float(np.sqrt(np.mean((out[name] - rp.recording[name]) ** 2))),
                   float(np.max(np.abs(out[name] - rp.recording[name]))))
            for name in rp.signals}
    return stats


def _robust_cost(r: np.ndarray) -> float:
    """least_squares' soft_l1 cost at f_scale 3 (in units of the channels' noise)."""
    z = (r / 3.0) ** 2
    return float(9.0 * np.sum(np.sqrt(1.0 + z) - 1.0))


def fit_drive(recordings, bench, *, free=None, sensors=None, window: float = WINDOW,
              substeps: int = 2, max_evaluations: int = 400, progress=None) -> DriveFit:
    """Fit ``free`` parameters of ``bench`` (dotted names or ``NAME=LO:HI`` strings, or
    :class:`Free`; default :data:`DEFAULT_FREE`) to drive recordings by multiple
    shooting (see the module's docstring). ``sensors``: the chain the recordings went
    through (a SensorChain; default the bench chain, without its noise in the model).
    ``progress(evaluations, cost)`` is called after each evaluation of the model."""
    from scipy.optimize import least_squares

    from pneumadrive.sensing.sensors import SensorChain

    chain = _quiet(SensorChain() if sensors is None else sensors)
    specs = DEFAULT_FREE if free is None else free
    params = [s if isinstance(s, Free) else free_parameter(bench, s) for s in specs]
    if not params:
        raise ParameterError("calibrate: no free parameter")
    replays = [prepare(r, bench, chain, window=window) for r in recordings]
    start = np.array([_value_and_unit(bench, f.name)[0] for f in params])

    def to_x(values):
        return np.array([math.log(v) if f.log else v for f, v in zip(params, values)])

    def to_values(x):
        return np.array([math.exp(v) if f.log else v for f, v in zip(params, x)])

    lower = to_x([f.low for f in params])
    upper = to_x([f.high for f in params])
    evaluations = [0]

    def residual(x):
        trial = bench_with(bench, params, to_values(x))
        try:
            r, _ = _residuals(replays, trial, chain, substeps)
        except SimulationError:
            r = np.full(sum(rp.recording.t.size * len(rp.signals) for rp in replays), 1e6)
        evaluations[0] += 1
        if progress is not None:
            progress(evaluations[0], 0.5 * float(r @ r))
        return r

    fit = least_squares(residual, to_x(start), bounds=(lower, upper), x_scale="jac",
                        diff_step=1e-3, loss="soft_l1", f_scale=3.0, max_nfev=max_evaluations)
    values = to_values(fit.x)
    fitted = bench_with(bench, params, values)
    r, raw = _residuals(replays, fitted, chain, substeps)
    # covariance of the (transformed) parameters: the cluster-robust sandwich over the
    # windows (a window's residuals are correlated in time: a restart error or a slip
    # moves all of them), so the intervals do not pretend every sample is independent
    jac = fit.jac
    groups = np.concatenate([np.tile(rp.window_of, len(rp.signals))
                             + 1_000_000 * i for i, rp in enumerate(replays)])
    norms = np.linalg.norm(jac, axis=0)
    blind = norms <= 1e-9 * max(float(norms.max()), 1e-300)
    bread = np.linalg.pinv(jac.T @ jac)
    score = jac * r[:, None]
    order = np.argsort(groups, kind="stable")
    bounds_ = np.flatnonzero(np.diff(groups[order])) + 1
    sums = np.add.reduceat(score[order], np.concatenate([[0], bounds_]), axis=0)
    meat = sums.T @ sums
    cov = bread @ meat @ bread
    sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    sd[blind] = np.inf
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    estimates = {}
    for i, (f, v) in enumerate(zip(params, values)):
        se = v * sd[i] if f.log else sd[i]     # delta method for the logarithm
        lo, hi = (v * math.exp(-1.96 * sd[i]), v * math.exp(1.96 * sd[i])) if f.log else \
            (v - 1.96 * se, v + 1.96 * se)
        why = []
        # least_squares keeps strictly inside its bounds: "at" a bound is within 1e-4 of
        # the span (in the fitted, logarithmic or linear, coordinate)
        span = upper[i] - lower[i]
        for side, bound, at in (("lower", f.low, lower[i]), ("upper", f.high, upper[i])):
            if abs(fit.x[i] - at) <= 1e-4 * span:
                why.append(f"it stopped at its {side} bound {bound:.4g} {f.unit}: the "
                           "recordings push it further (physics the model lacks, or "
                           "bounds too tight)")
        if blind[i]:
            why.append("the recordings' readings do not change with it")
        elif lo <= f.low and hi >= f.high:
            why.append(f"its 95 % interval [{lo:.4g}, {hi:.4g}] {f.unit} is wider than the "
                       f"bounds [{f.low:.4g}, {f.high:.4g}]")
        for j, g in enumerate(params):
            if j != i and abs(corr[i, j]) > 0.95:
                why.append(f"correlated {corr[i, j]:+.3f} with {g.name}")
        estimates[f.name] = {"estimate": float(v), "unit": f.unit, "stderr": float(se),
                             "interval_95": [float(lo), float(hi)],
                             "bounds": [f.low, f.high], "pinned": not why,
                             "why_not_pinned": "; ".join(why)}
    return DriveFit(bench=fitted, free=params, estimates=estimates, correlation=corr,
                    cost=float(fit.cost), converged=bool(fit.success) and fit.status > 0,
                    message=str(fit.message), evaluations=evaluations[0],
                    residuals=_summary(replays, raw), predictions=raw)


#: the parameters the force balance fits (the rest by multiple shooting)
BALANCE = ("load.mass", "load.viscous_friction", "friction.static_force_pos",
           "friction.static_force_neg", "friction.coulomb_force_pos",
           "friction.coulomb_force_neg", "friction.stribeck_constant")


def _signals(rec, bench, model):
    """The recording's position and velocity (local fit over +-8 ms, degree 2) and applied
    force F_a [N] (from the pressures), the sensors' bows out."""
    c = bench.cylinder
    t = rec.t
    y = model.true_position(rec["y_meas"])
    y_fit, v, _ = local_fit(t, y, 0.008)
    p_p = local_fit(t, model.true_pressure(rec["p_P_meas"]), 0.004)[0]
    p_n = local_fit(t, model.true_pressure(rec["p_N_meas"]), 0.004)[0]
    return y_fit, v, c.area_p * p_p - c.area_n * p_n - bench.external_force


def breakaways(rec, bench, chain, *, rest: float = 0.03):
    """(direction, F_a [N]) at each breakaway of a drive recording: after the carriage has
    rested ``rest`` seconds or more (|v| < 1 mm/s), the first of two readings in a row
    that leave the rest by more than three times the position's noise marks it, and the
    applied force there is the line through the 20 samples before it, evaluated at the
    last (the force ramps through F_s; the readings after it already move with the
    slip)."""
    model = _Chain.of(chain, bench.cylinder.stroke)
    c = bench.cylinder
    t = rec.t
    y_raw = model.true_position(rec["y_meas"])
    _, v, _ = local_fit(t, y_raw, 0.008)
    f_a = (c.area_p * model.true_pressure(rec["p_P_meas"])
           - c.area_n * model.true_pressure(rec["p_N_meas"]) - bench.external_force)
    still = np.abs(v) < 1e-3
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(np.int8), [0]])))
    out = []
    tol = max(3.0 * model.sigma_y, 5e-6)
    for i0, i1 in zip(edges[::2], edges[1::2]):      # runs of rest [i0, i1)
        if i1 >= t.size or t[i1 - 1] - t[i0] < rest:
            continue
        y_rest = float(np.median(y_raw[i0:i1]))
        start = max(i0, i1 - 10)     # the smoothed velocity rises before the readings
        away = np.abs(y_raw[start:] - y_rest) > tol
        both = np.flatnonzero(away[:-1] & away[1:])
        if not both.size:
            continue
        k = start + int(both[0])
        if k - 20 < i0 or abs(v[min(k + 8, t.size - 1)]) < 5e-3:
            continue               # too short a rest before it, or a creep
        before = slice(k - 20, k)
        slope, level = np.polyfit(t[before] - t[k - 1], f_a[before], 1)
        out.append((1 if y_raw[k] > y_rest else -1, float(level)))
    return out


def friction_from_force_balance(recordings, bench, chain, free, *, span: float = 0.1):
    """The mass, the viscous coefficient and the friction from the drive's own recordings,
    without a replay (:data:`BALANCE`, those of them that are free): the static forces as
    the median applied force at the breakaways (:func:`breakaways`), in each direction;
    the mass, the viscous coefficient, the Coulomb forces and the Stribeck constant from
    the momentum balance over spans of ``span`` seconds sliding faster than 5 mm/s
    throughout, one after another:

        M (v2 - v1) = integral of F_a dt - s (F_c T + (F_s - F_c) integral of exp(-c |v|) dt)
                      - b (y2 - y1)

    (s the direction, T the span), by nonlinear least squares. Returns the estimates
    {name: (value, standard error, why not pinned or '')} and the correlations of the
    momentum balance's parameters (names, matrix)."""
    from scipy.optimize import least_squares

    model = _Chain.of(chain, bench.cylinder.stroke)
    fr, load = bench.friction, bench.load
    values = {"load.mass": load.mass, "load.viscous_friction": load.viscous_friction,
              "friction.static_force_pos": fr.static_force_pos,
              "friction.static_force_neg": fr.static_force_neg,
              "friction.coulomb_force_pos": fr.coulomb_force_pos,
              "friction.coulomb_force_neg": fr.coulomb_force_neg,
              "friction.stribeck_constant": fr.stribeck_constant}
    out = {}
    # the static forces: breakaways
    found = [b for rec in recordings for b in breakaways(rec, bench, chain)]
    for direction, side in ((1, "pos"), (-1, "neg")):
        name = f"friction.static_force_{side}"
        if name not in free:
            continue
        forces = np.array([direction * f for d, f in found if d == direction])
        if forces.size < 3:
            out[name] = (values[name], float("inf"),
                         f"{forces.size} breakaways towards {'+' if direction > 0 else '-'}y "
                         "after a rest in the recordings (3 or more pin it)")
            continue
        values[name] = float(np.median(forces))
        # the median's standard error from the robust spread (a settling slip's force
        # is an outlier, not noise)
        spread = 1.4826 * float(np.median(np.abs(forces - values[name])))
        out[name] = (values[name], 1.2533 * spread / np.sqrt(forces.size), "")
    # the momentum balance over sliding spans
    rows = []
    for rec in recordings:
        t = rec.t
        y, v, f_a = _signals(rec, bench, model)
        dt = np.diff(t)
        n_span = max(int(round(span / float(np.median(dt)))), 2)
        sliding = np.abs(v) > 5e-3
        cum_f = np.concatenate([[0.0], np.cumsum(0.5 * (f_a[1:] + f_a[:-1]) * dt)])
        i = 0
        while i + n_span < t.size:
            j = i + n_span
            if sliding[i:j + 1].all() and (np.sign(v[i:j + 1]) == np.sign(v[i])).all():
                rows.append((np.sign(v[i]), v[j] - v[i], cum_f[j] - cum_f[i], t[j] - t[i],
                             y[j] - y[i], t[i:j + 1], np.abs(v[i:j + 1])))
                i = j
            else:
                i += max(1, n_span // 10)
    dynamic = [n for n in ("load.mass", "load.viscous_friction", "friction.coulomb_force_pos",
                           "friction.coulomb_force_neg", "friction.stribeck_constant")
               if n in free]
    if dynamic and len(rows) < 2 * len(dynamic):
        raise ParameterError(f"calibrate: {len(rows)} spans of {span:g} s sliding faster than "
                             "5 mm/s in the recordings; the force balance needs at least "
                             f"{2 * len(dynamic)} (moves at several speeds: the shipped "
                             "scenario calibration-moves is one)")
    if dynamic:
        scale = np.array([10.0 if "mass" in n else 50.0 if "viscous" in n else
                          100.0 if "stribeck" in n else 50.0 for n in dynamic])

        def residual(x):
            p = {**values, **dict(zip(dynamic, x * scale))}
            res = np.empty(len(rows))
            for k, (s, dv, imp, dur, dy, tt, speed) in enumerate(rows):
                side = "pos" if s > 0 else "neg"
                fs, fc = p[f"friction.static_force_{side}"], p[f"friction.coulomb_force_{side}"]
                e = np.exp(-p["friction.stribeck_constant"] * speed)
                decay = float(np.sum(0.5 * (e[1:] + e[:-1]) * np.diff(tt)))
                res[k] = (p["load.mass"] * dv - imp + s * (fc * dur + (fs - fc) * decay)
                          + p["load.viscous_friction"] * dy)
            return res

        x0 = np.array([max(values[n], 1e-3) for n in dynamic]) / scale
        fit = least_squares(residual, x0, bounds=(0.0, np.inf), x_scale="jac")
        dof = max(len(rows) - len(dynamic), 1)
        cov = np.linalg.pinv(fit.jac.T @ fit.jac) * float(fit.fun @ fit.fun) / dof
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0)) * scale
        with np.errstate(invalid="ignore", divide="ignore"):
            corr = cov / np.sqrt(np.outer(np.diag(cov), np.diag(cov)))
        for k, name in enumerate(dynamic):
            values[name] = float(fit.x[k] * scale[k])
            why = [f"correlated {corr[k, m]:+.3f} with {other}"
                   for m, other in enumerate(dynamic) if m != k and abs(corr[k, m]) > 0.95]
            out[name] = (values[name], float(sd[k]), "; ".join(why))
        return out, (dynamic, np.where(np.isfinite(corr), corr, 0.0))
    return out, ([], np.zeros((0, 0)))
