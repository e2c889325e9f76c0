"""A drive you step yourself: one sample at a time, from your own loop.

:class:`Drive` is the same compiled plant and measurement chain as :func:`simulate`
(the generic path's kernels), held by an object: ``reset()`` gives the first
measurement, ``step(u_P, u_N)`` holds the commands over one sample and returns the next
measurement, ``get_state()`` / ``set_state()`` branch or rewind, ``result()`` is the
Result of the samples so far. A loop stepped with a controller gives the Result of
``simulate(bench, controller, ...)`` to the bit: the chain's noise at a sample depends
only on the seed and the sample's index.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumadrive.control.base import Measurement
from pneumadrive.faults import NO_FAULTS, check_faults, pack_faults
from pneumadrive.errors import ParameterError, SimulationError
from pneumadrive.layout import cell
from pneumadrive.engine.loop.signals import SIGNALS
from pneumadrive.params import Bench
from pneumadrive.plant.drive import plant_plugins
from pneumadrive.plant.state import DISCRETE, EVENT_NAMES, OK, STATE, V, Y
from pneumadrive.results.result import Event, Result
from pneumadrive.sensing.sensors import (SENSOR_MEMORY, SensorChain, noise_table, pack_sensors,
                              start_velocity_stage)
from pneumadrive.engine.simulate import (DEFAULT_SAMPLE_TIME, DEFAULT_SUBSTEPS, InitialState, check_run,
                       initial_vector, status_message)

MEASURED = ("y_meas", "v_meas", "a_meas", "p_P_meas", "p_N_meas")


@dataclass(frozen=True)
class DriveState:
    """A snapshot of a Drive (see :meth:`Drive.get_state`)."""

    k: int
    x: np.ndarray
    discrete: np.void
    sensor_memory: np.void
    events: int
    measurement: Measurement
    owner: int = 0  #: the id() of the Drive it was taken of
    faults: np.ndarray | None = None  #: the faults' records (what they hold), if any
    plant: tuple = ()  #: the plant record's slots the faults change (_FAULTED), if any


#: the slots of the plant's record that the faults set (faults.kernels, plant_faults)
_FAULTED = ("p_supply", "f_ext", "q_gain_p", "q_gain_n")


class Drive:
    """The drive, stepped one sample at a time.

    Parameters
    ----------
    bench : Bench
    sample_time : float
        Ts [s] of the zero-order hold.
    substeps : int
        Runge-Kutta steps per sample.
    sensors : SensorChain, optional
        The measurement chain; default ideal sensors.
    initial : InitialState, optional
        Default: at rest at y = 0, at the rest pressures.
    samples : int, optional
        The run's length, if known: the buffers are allocated once and a step past it
        is refused; otherwise they grow as the drive goes. The numbers are the same
        either way.
    faults : sequence of Fault, optional
        Faults injected as in :func:`~pneumadrive.simulate` (:mod:`pneumadrive.faults`):
        the plant's at each sample before it is measured, the sensors' in the
        measurement, a seized spool's in the commands :meth:`step` applies. The guard is
        the controller's side, and yours here.
    """

    def __init__(self, bench: Bench, *, sample_time: float = DEFAULT_SAMPLE_TIME,
                 substeps: int = DEFAULT_SUBSTEPS, sensors: SensorChain | None = None,
                 initial: InitialState | None = None, samples: int | None = None,
                 max_events: int = 100_000, faults=()):
        check_run(bench, sample_time, substeps)
        faults = tuple(faults or ())
        check_faults(faults, bench, plant_plugins(bench)[1].name)
        self.faults = faults
        sample_time, substeps = float(sample_time), int(substeps)
        if samples is not None and (isinstance(samples, bool) or not isinstance(samples, int)
                                    or samples < 1):
            raise ParameterError(f"samples = {samples!r}: expected an integer >= 1")
        chain = sensors or SensorChain.ideal_sensors()
        if not isinstance(chain, SensorChain):
            raise ParameterError(f"sensors: expected a SensorChain, got {type(chain).__name__}")
        self.bench, self.sample_time, self.substeps = bench, float(sample_time), substeps
        self.sensors, self.samples = chain, samples
        self._initial = initial or InitialState()
        self._S = pack_sensors(chain, bench.cylinder.stroke, self.sample_time, substeps)
        self._ev_t = np.empty(max_events)
        self._ev_kind = np.empty(max_events, dtype=np.int64)
        self._column = SIGNALS.empty(1)  # the signals now (signals())
        self.reset()

    # --- the loop ---
    def reset(self, initial: InitialState | None = None) -> Measurement:
        """Back to the initial state (or ``initial``); returns the first measurement."""
        if initial is not None:
            self._initial = initial
        x, D, P, T, plant = initial_vector(self.bench, self._initial)
        self._x, self._D, self._P, self._T, self._plant = x, D, P, T, plant
        self._SM = SENSOR_MEMORY.zeros()
        start_velocity_stage(self._S, self._SM, x[Y], x[V])
        self._cells = (cell(P), cell(D), cell(self._S), cell(self._SM))
        self._F = (pack_faults(self.faults, self.bench, self.sample_time) if self.faults
                   else NO_FAULTS)
        n = (self.samples or 4096) + 1
        self._out = SIGNALS.empty(n)
        self._meas = np.empty((n, len(MEASURED)))
        self._ev_count = np.zeros(1, dtype=np.int64)
        self._noise = self._draw(0, n)
        self._u = (0.0, 0.0)
        self.k = 0
        self._now = None
        return self._measure()

    def step(self, u_p: float, u_n: float) -> Measurement:
        """Hold (u_P, u_N) [V] over one sample; the measurement at the next sample."""
        import numbers

        for name, u in (("u_P", u_p), ("u_N", u_n)):
            if isinstance(u, bool) or not isinstance(u, numbers.Real):
                raise ParameterError(f"step: {name} = {u!r}: expected a number [V]")
        u_p, u_n = float(u_p), float(u_n)
        if not (np.isfinite(u_p) and np.isfinite(u_n)):
            raise ParameterError(f"step: commands must be finite, got ({u_p}, {u_n})")
        if self.samples is not None and self.k >= self.samples:
            raise ParameterError(f"step: the drive was made for samples = {self.samples}")
        self._grow(self.k + 2)
        Pc, Dc, Sc, SMc = self._cells
        if self._F is not None:  # a seized spool's commands
            u_p, u_n, _ = self._plant.plant_commands(Pc, self._F, None, None, self.k, 0.0,
                                                     0.0, 0.0, 0.0, u_p, u_n, 0.0)
        status = self._plant.plant_sample(Pc, self._T, Sc, SMc, self._x, Dc, self.k, u_p, u_n,
                                          self.sample_time, self.substeps, self._out,
                                          self._ev_t, self._ev_kind, self._ev_count)
        if status != OK:
            raise SimulationError(status_message(status, self.bench, self.sample_time,
                                                 self.substeps),
                                  time=(self.k + 1) * self.sample_time,
                                  state=STATE.as_dict(self._x))
        self._u = (u_p, u_n)
        self.k += 1
        self._now = None
        return self._measure()

    def _measure(self) -> Measurement:
        Pc, Dc, Sc, SMc = self._cells
        if self._F is None:
            m = Measurement(*self._plant.plant_measure(Pc, self._x, Dc, Sc, SMc, self._noise,
                                                       self.k, NO_FAULTS))
        else:  # the plant's faults at this sample, then the faulty chain
            status, *reading = self._plant.plant_faults_measure(
                Pc, self._x, Dc, Sc, SMc, self._noise, self.k, self._F, self.sample_time,
                self._ev_t, self._ev_kind, self._ev_count)
            if status != OK:
                raise SimulationError(status_message(status, self.bench, self.sample_time,
                                                     self.substeps),
                                      time=self.k * self.sample_time,
                                      state=STATE.as_dict(self._x))
            m = Measurement(*reading)
        self._meas[self.k] = m
        self.measurement = m
        return m

    def _draw(self, start: int, n: int) -> np.ndarray:
        """The chain's noise at samples start .. start + n - 1 (simulate's numbers)."""
        if self.sensors.ideal:
            return np.zeros((4, n))
        return noise_table(self.sensors, n, start)

    def _grow(self, n: int) -> None:
        if n <= self._out.shape[1]:
            return
        size = max(n, 2 * self._out.shape[1])
        out = SIGNALS.empty(size)
        out[:, :self._out.shape[1]] = self._out
        meas = np.empty((size, len(MEASURED)))
        meas[:self._meas.shape[0]] = self._meas
        extra = self._draw(self._noise.shape[1], size - self._noise.shape[1])
        self._out, self._meas = out, meas
        self._noise = np.ascontiguousarray(np.concatenate([self._noise, extra], axis=1))

    # --- what it is now ---
    @property
    def t(self) -> float:
        """The current time [s]."""
        return self.k * self.sample_time

    @property
    def state(self) -> dict[str, float]:
        """The plant's true state now, by name (plant/state.py), with its friction mode."""
        out = STATE.as_dict(self._x)
        out.update(mode=int(self._D["mode"]), stop=int(self._D["stop"]))
        return out

    def signals(self) -> dict[str, float]:
        """Every signal of a Result at the current time (y, v, a, p_P, p_N, T_P, T_N, x_P,
        x_N, F_a, F_f, mode and the last commands applied), by name: what the next
        sample's record will hold."""
        if self._now is None:
            col = self._column
            self._plant.plant_record(self._P, self._x, self._D, 0, self._u[0], self._u[1], col)
            now = dict(zip(SIGNALS.names, col[:, 0].tolist()))
            del now["z"]
            now["mode"] = int(now["mode"])
            self._now = now
        return dict(self._now)

    @property
    def events(self) -> list[Event]:
        n = int(self._ev_count[0])
        return [Event(float(t), EVENT_NAMES[int(k)])
                for t, k in zip(self._ev_t[:n], self._ev_kind[:n])]

    def get_state(self) -> DriveState:
        """A snapshot to come back to with :meth:`set_state` (to branch or rewind)."""
        faulted = self._F is not None
        return DriveState(self.k, self._x.copy(), DISCRETE.copy(self._D),
                          SENSOR_MEMORY.copy(self._SM), int(self._ev_count[0]),
                          self.measurement, id(self),
                          self._F.copy() if faulted else None,
                          tuple(float(self._P[n]) for n in _FAULTED) if faulted else ())

    def set_state(self, snapshot: DriveState) -> None:
        """Back to a snapshot of this drive: later samples and events are forgotten."""
        if not isinstance(snapshot, DriveState):
            raise ParameterError("set_state: expected a snapshot from get_state()")
        if snapshot.owner != id(self):
            raise ParameterError("set_state: a snapshot of another Drive (a snapshot holds "
                                 "this drive's own bench, chain and event records)")
        x = np.asarray(snapshot.x)
        if (self._F is None) != (snapshot.faults is None) or (
                self._F is not None and (snapshot.faults.shape != self._F.shape
                                         or len(snapshot.plant) != len(_FAULTED))):
            raise ParameterError("set_state: a damaged snapshot (its faults are not this "
                                 "drive's)")
        if x.shape != self._x.shape or not np.all(np.isfinite(x)):
            raise ParameterError("set_state: a damaged snapshot (its state is not this "
                                 "drive's, or not finite)")
        if not 0 <= snapshot.k <= (self.samples if self.samples is not None else snapshot.k) \
                or not 0 <= snapshot.events <= self._ev_t.size:
            raise ParameterError("set_state: a damaged snapshot (sample or event count out "
                                 "of range)")
        self.k = snapshot.k
        self._x[:] = snapshot.x
        for name in DISCRETE.names:  # in place: the kernels hold these records
            self._D[name] = snapshot.discrete[name]
        for name in SENSOR_MEMORY.names:
            self._SM[name] = snapshot.sensor_memory[name]
        self._ev_count[0] = snapshot.events
        if self._F is not None:  # in place too
            self._F[:] = snapshot.faults
            for name, value in zip(_FAULTED, snapshot.plant):
                self._P[name] = value
        self._now = None
        self.measurement = snapshot.measurement
        self._meas[self.k] = snapshot.measurement

    # --- as a python-control system ---
    def state_vector(self) -> np.ndarray:
        """The drive's whole state as floats: the plant state, its modes, the chain's
        memory, the sample index, what the faults hold (if any) and the current
        measurement (for :meth:`as_nlsys`)."""
        faulted = [] if self._F is None else [
            *self._F["on"].astype(float), *self._F["held"], *(float(self._P[n])
                                                             for n in _FAULTED)]
        return np.concatenate([
            self._x, [float(self._D["mode"]), float(self._D["stop"])],
            [float(self._SM[n]) for n in SENSOR_MEMORY.names],
            [float(self.k), float(self._ev_count[0])], faulted, list(self.measurement)])

    def set_state_vector(self, vec) -> None:
        """Back to a state given by :meth:`state_vector`."""
        vec = np.asarray(vec, float)
        nx, nm = len(self._x), len(SENSOR_MEMORY.names)
        self._x[:] = vec[:nx]
        self._D["mode"], self._D["stop"] = int(vec[nx]), int(vec[nx + 1])
        for i, name in enumerate(SENSOR_MEMORY.names):
            self._SM[name] = vec[nx + 2 + i]
        self.k, self._ev_count[0] = int(vec[nx + 2 + nm]), int(vec[nx + 3 + nm])
        at = nx + 4 + nm
        if self._F is not None:
            nf = self._F.shape[0]
            self._F["on"] = vec[at:at + nf] != 0.0
            self._F["held"] = vec[at + nf:at + 2 * nf]
            for i, name in enumerate(_FAULTED):
                self._P[name] = vec[at + 2 * nf + i]
            at += 2 * nf + len(_FAULTED)
        self._now = None
        self.measurement = Measurement(*vec[at:])
        self._meas[self.k] = self.measurement

    def as_nlsys(self, name: str = "drive"):
        """The drive as a python-control discrete-time ``nlsys`` (dt = Ts): inputs u_P,
        u_N [V]; outputs the measured y, v, a, p_P, p_N; its state the vector of
        :meth:`state_vector`, starting from :meth:`reset`. The update and output functions
        are pure functions of that vector, as python-control expects."""
        try:
            import control as ct
        except ImportError:
            raise ImportError("Drive.as_nlsys: needs python-control (pip install "
                              "'pneumadrive[interop]')") from None
        self.reset()
        x0 = self.state_vector()

        def update(t, x, u, params):
            self.set_state_vector(x)
            self._grow(self.k + 2)
            self.step(u[0], u[1])
            return self.state_vector()

        def output(t, x, u, params):
            return np.asarray(x[-5:], float)

        sys = ct.nlsys(update, output, inputs=["u_P", "u_N"],
                       outputs=["y", "v", "a", "p_P", "p_N"], states=x0.size,
                       dt=self.sample_time, name=name)
        sys.x0 = x0
        return sys

    # --- linearised, for linear design ---
    def trim(self, *, velocity=0.0, position=0.0, pressure_p=None, pressure_n=None):
        """An operating point of this drive's bench: sliding at ``velocity`` [m/s] (one
        pressure given, the other balancing the friction) or stuck (velocity 0, at the
        pressures given or the rest pressures), at ``position`` [m], with the commands
        that hold both pressures still (:func:`pneumadrive.engine.linearize.trim`)."""
        from pneumadrive.engine.linearize import trim

        return trim(self.bench, velocity=velocity, position=position, pressure_p=pressure_p,
                    pressure_n=pressure_n)

    def linearize(self, point=None, *, name: str = "drive", **where):
        """The plant linearised at ``point`` (an :class:`~pneumadrive.OperatingPoint`;
        default :meth:`trim` of the keywords ``where``): a continuous-time python-control
        ``StateSpace`` with named states (y, v, p_P, p_N, the spools' x, x', x''; the
        chambers' theta where they have an energy balance), inputs u_P, u_N [V] and
        outputs y, v, p_P, p_N (the true states), in deviations from the point
        (:mod:`pneumadrive.engine.linearize`). Needs python-control."""
        from pneumadrive.engine.linearize import OperatingPoint, linearize

        if point is None:
            point = self.trim(**where)
        elif where:
            raise ParameterError("linearize: give an operating point or the keywords of "
                                 f"trim, not both ({', '.join(where)})")
        elif not isinstance(point, OperatingPoint):
            raise ParameterError("linearize: point must be an OperatingPoint (Drive.trim), "
                                 f"got {type(point).__name__}")
        return linearize(self.bench, point, name=name)

    def result(self) -> Result:
        """The Result of the samples so far (the true signals and the measured ones); the
        last sample records the last command applied (simulate's, the command computed
        there)."""
        n = self.k
        out = self._out[:, :n + 1].copy()  # C-contiguous; the buffer stays as it is
        self._plant.plant_record(self._P, self._x, self._D, n, self._u[0], self._u[1], out)
        signals = {k: v for k, v in SIGNALS.columns(out).items() if k != "z"}
        units = {k: SIGNALS.units[k] for k in signals}
        for i, name in enumerate(MEASURED):
            signals[name] = self._meas[:n + 1, i].copy()
        units.update({"y_meas": "m", "v_meas": "m/s", "a_meas": "m/s^2", "p_P_meas": "Pa",
                      "p_N_meas": "Pa"})
        info = {"substeps": self.substeps, "sample_time": self.sample_time, "path": "steppable",
                "sensors": "ideal" if self.sensors.ideal else f"bench (seed {self.sensors.seed})"}
        if self.faults:
            info["faults"] = [f.to_dict() for f in self.faults]
        return Result(t=np.arange(n + 1) * self.sample_time, signals=signals, units=units,
                      events=self.events, sample_time=self.sample_time, info=info)


__all__ = ["Drive", "DriveState"]
