"""The bench's measurement chain (section 4 of the paper): what the controller sees.

- pressures: sensors over [0, full scale] with a precision of 700 Pa (white noise of
  standard deviation precision / 3), a non-linearity (a bow, largest at mid-scale) and
  a hysteresis (a play operator), each half of the 0.1 % "non-linearity + hysteresis";
- position: a potentiometer over the stroke, precision/repeatability 10 um (noise of
  standard deviation precision / 3) and a linearity error of 0.05 % of the range (a bow,
  -lin l at the ends, +lin l at mid-stroke);
- velocity: the potentiometer's signal differentiated and low-pass filtered in analogue
  (a first-order filter at ``velocity_cutoff``, advanced with the plant at every
  integration step, exactly for an input linear over the step, so stable at any
  cut-off), sampled with white noise ``velocity_noise``;
- every channel through a 16-bit A/D converter over its range;
- acceleration: Levant's differentiator of the measured velocity (first order, the
  bench's way) or of the measured position (second order).

Noise is drawn from NumPy's PCG64 generator seeded with ``seed`` and the sample's block
(:func:`noise_table`): the noise at a sample depends only on the seed and the sample's
index, so the same seed gives the same result to the bit, on both controller paths, in a
run of any length and in the steppable Drive. ``ideal`` sensors give the exact states, sampled.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.spare import Spare
from pneumadrive.faults.kernels import (T_POSITION, T_PRESSURE_N, T_PRESSURE_P, T_VELOCITY,
                              sensor_reading)
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Record, Slot
from pneumadrive.params import _q, _Section
from pneumadrive.sensing.differentiator import levant1, levant2

METHODS = ("levant1", "levant2")


@dataclass(frozen=True)
class SensorChain(_Section):
    """Parameters of the measurement chain; ``SensorChain.ideal_sensors()`` for exact states."""

    section: ClassVar[str] = "sensors"
    ideal: bool = False
    adc_bits: float = _q("1", 8.0, 24.0, doc="resolution of every A/D channel", default=16.0)
    pressure_full_scale: float = _q("Pa", 0.0, 1e8, lo_open=True, default=7e5)
    pressure_precision: float = _q("Pa", 0.0, 1e5, default=700.0)
    pressure_nonlinearity: float = _q("1", 0.0, 0.1, doc="fraction of full scale", default=5e-4)
    pressure_hysteresis: float = _q("1", 0.0, 0.1, doc="fraction of full scale", default=5e-4)
    position_precision: float = _q("m", 0.0, 1e-2, default=1e-5)
    position_linearity: float = _q("1", 0.0, 0.05, doc="fraction of the stroke", default=5e-4)
    velocity_cutoff: float = _q("Hz", 0.0, 1e4, lo_open=True, default=100.0)
    velocity_noise: float = _q("m/s", 0.0, 1.0, default=1e-3)
    velocity_range: float = _q("m/s", 0.0, 100.0, lo_open=True, default=1.0)
    acceleration: str = "levant1"
    lipschitz: float = _q("m/s^3", 0.0, 1e9, lo_open=True,
                          doc="Levant's L: a bound of |d2v/dt2| (levant1) or |d3y/dt3| (levant2)",
                          default=1000.0)
    levant1_gain_1: float = _q("1", 0.0, 100.0, lo_open=True, default=1.5)
    levant1_gain_2: float = _q("1", 0.0, 100.0, lo_open=True, default=1.1)
    levant2_gain_1: float = _q("1", 0.0, 100.0, lo_open=True, default=2.0)
    levant2_gain_2: float = _q("1", 0.0, 100.0, lo_open=True, default=2.12)
    levant2_gain_3: float = _q("1", 0.0, 100.0, lo_open=True, default=1.1)
    seed: int = 0

    def _check(self) -> None:
        if not isinstance(self.ideal, bool):
            raise ParameterError(f"sensors.ideal = {self.ideal!r}: expected true or false")
        if self.acceleration not in METHODS:
            raise ParameterError(f"sensors.acceleration = {self.acceleration!r}: must be one of "
                                 f"{METHODS}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2**32:
            raise ParameterError(f"sensors.seed = {self.seed!r}: expected an integer in [0, 2^32)")

    @classmethod
    def ideal_sensors(cls) -> "SensorChain":
        return cls(ideal=True)



    def with_seed(self, seed: int) -> "SensorChain":
        import dataclasses

        return dataclasses.replace(self, seed=seed)


# the chain as the kernels read it, and its memory
SENSORS = Record("sensors", (
    Slot("ideal", "1", "exact states, sampled", kind="?"),
    Slot("step_p", "Pa", "pressure A/D step"),
    Slot("fs_p", "Pa", "pressure full scale"),
    Slot("sigma_p", "Pa", "pressure noise standard deviation"),
    Slot("nl_p", "Pa", "pressure bow at mid-scale"),
    Slot("hyst_p", "Pa", "pressure hysteresis width"),
    Slot("y_low", "m", "potentiometer range's low end"),
    Slot("y_range", "m", "potentiometer range"),
    Slot("step_y", "m", "position A/D step"),
    Slot("sigma_y", "m", "position noise standard deviation"),
    Slot("lin_y", "1", "linearity error, fraction of the range"),
    Slot("v_range", "m/s", "velocity channel's range (+-)"),
    Slot("step_v", "m/s", "velocity A/D step"),
    Slot("sigma_v", "m/s", "velocity noise standard deviation"),
    Slot("second_order", "1", "Levant's second-order form on the position", kind="?"),
    Slot("lip", "m/s^3", "Levant's L"),
    Slot("tau", "s", "the differentiator's sample time"),
    Slot("decay", "1", "exp(-w h) of the analogue velocity filter over a step"),
    Slot("ramp", "1", "its first-order-hold term"),
    Slot("k1", "1", "Levant's first gain"),
    Slot("k2", "1", "Levant's second gain"),
    Slot("k3", "1", "Levant's third gain (second order)"),
))
SENSOR_MEMORY = Record("sensor memory", (
    Slot("h_p", "Pa", "hysteresis output, chamber P"),
    Slot("h_n", "Pa", "hysteresis output, chamber N"),
    Slot("z0", "1", "differentiator state 0"),
    Slot("z1", "1", "differentiator state 1"),
    Slot("z2", "1", "differentiator state 2"),
    Slot("started", "1", "the chain has measured once", kind="?"),
    Slot("v_filter", "m/s", "the analogue velocity stage's output"),
    Slot("v_input", "m/s", "its last input"),
))


def pack_sensors(chain: SensorChain, stroke: float, sample_time: float,
                 substeps: int) -> np.void:
    """The chain as the kernels read it; ``substeps`` steps per sample advance the
    analogue velocity stage."""
    levels = 2.0 ** chain.adc_bits - 1.0
    second = chain.acceleration == "levant2"
    w_h = 2.0 * math.pi * chain.velocity_cutoff * sample_time / substeps
    decay = math.exp(-w_h)
    return SENSORS.pack(
        ideal=chain.ideal,
        fs_p=chain.pressure_full_scale,
        step_p=chain.pressure_full_scale / levels,
        sigma_p=chain.pressure_precision / 3.0,
        nl_p=chain.pressure_nonlinearity * chain.pressure_full_scale,
        hyst_p=chain.pressure_hysteresis * chain.pressure_full_scale,
        y_low=-stroke / 2.0, y_range=stroke,
        step_y=stroke / levels,
        sigma_y=chain.position_precision / 3.0,
        lin_y=chain.position_linearity,
        v_range=chain.velocity_range,
        step_v=2.0 * chain.velocity_range / levels,
        sigma_v=chain.velocity_noise,
        second_order=second,
        lip=chain.lipschitz,
        k1=chain.levant2_gain_1 if second else chain.levant1_gain_1,
        k2=chain.levant2_gain_2 if second else chain.levant1_gain_2,
        k3=chain.levant2_gain_3 if second else 0.0,
        tau=sample_time,
        decay=decay,
        ramp=1.0 - (1.0 - decay) / w_h,
    )


@kernel
def adc(value, low, high, step):
    """A/D conversion: clipped to [low, high], rounded to the nearest level."""
    value = min(max(value, low), high)
    return low + step * math.floor((value - low) / step + 0.5)


@kernel
def potentiometer(y, S):
    """The potentiometer's analogue output [m] for the position y (linearity bow)."""
    s = (y - S.y_low) / S.y_range
    return y + S.lin_y * S.y_range * (8.0 * s * (1.0 - s) - 1.0)


@kernel(inline=True)
def pressure_sensor(p, held, S, noise):
    """(measured pressure [Pa], the play operator's new output): bow non-linearity,
    hysteresis (a play of the sensor's width around ``held``), noise, A/D."""
    s = p / S.fs_p
    analogue = p + S.nl_p * 4.0 * s * (1.0 - s)
    half = 0.5 * S.hyst_p
    out = min(max(held, analogue - half), analogue + half)
    return adc(out + S.sigma_p * noise, 0.0, S.fs_p, S.step_p), out


#: samples per block of the noise stream (see :func:`noise_table`)
NOISE_BLOCK = 4096


def noise_table(chain: SensorChain, samples: int, start: int = 0) -> np.ndarray:
    """Standard normal draws for the chain's 4 noisy channels (y, v, p_P, p_N) at samples
    ``start`` .. ``start + samples - 1``; shape (4, samples).

    The numbers of sample k depend only on the seed and k, never on the run's length or
    on where a run is cut into chunks: block ``k // NOISE_BLOCK`` of the stream is drawn
    by NumPy's PCG64 seeded with (seed, block), four numbers a sample. The blocks being
    independent streams, they are drawn by as many threads as there are cores, each
    taking every Nth block (NumPy draws without the GIL): a 40 s run's 160 000 normals
    take 2.2 ms in one thread, a tenth of its closed loop, and 1.3 ms on two cores."""
    if chain.ideal:
        return np.zeros((4, 1))
    # the table a finished run drew, if nobody holds it now (pneumadrive.spare)
    out = _NOISE.get(samples, lambda: np.empty((4, samples)))
    b = NOISE_BLOCK
    blocks = range(start // b, (start + samples - 1) // b + 1)

    def draw(some: range) -> None:
        for block in some:
            draws = np.random.Generator(np.random.PCG64([chain.seed, block])).standard_normal(
                (b, 4))
            lo, hi = max(start, block * b), min(start + samples, (block + 1) * b)
            out[:, lo - start:hi - start] = draws[lo - block * b:hi - block * b].T

    pool = _noise_pool() if len(blocks) > 1 else None
    if pool is None:
        draw(blocks)
    else:   # this thread and the pool's take a share of the blocks each
        shares = pool._max_workers + 1
        done = [pool.submit(draw, blocks[i::shares]) for i in range(1, shares)]
        draw(blocks[0::shares])
        for d in done:
            d.result()
    return out


_POOL: list = []
_FORK_HOOK: list = []
_NOISE = Spare()


def draw_noise_in_one_thread() -> None:
    """From now on this process draws noise tables in its own thread only (a campaign's
    worker, one of a process a core)."""
    if _POOL and _POOL[0] is not None:
        _POOL[0].shutdown(wait=False)
    _POOL[:] = [None]


def _noise_pool():
    """The threads that draw noise blocks (one a core but this one's; None on one core),
    made once a process: a process forked from this one (a campaign's worker) has none
    of its threads, so it makes its own (os.register_at_fork)."""
    if not _POOL:
        if hasattr(os, "register_at_fork") and not _FORK_HOOK:
            os.register_at_fork(after_in_child=_POOL.clear)
            _FORK_HOOK.append(True)
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
            os.cpu_count() or 1)
        if cores < 2:
            _POOL.append(None)
        else:
            from concurrent.futures import ThreadPoolExecutor

            _POOL.append(ThreadPoolExecutor(max_workers=cores - 1,
                                            thread_name_prefix="pneumadrive-noise"))
    return _POOL[0]


@kernel
def _slope(y, S):
    # d/dy of the potentiometer's output: 1 + the linearity bow's slope
    s = (y - S.y_low) / S.y_range
    return 1.0 + 8.0 * S.lin_y * (1.0 - 2.0 * s)


@kernel
def start_velocity_stage(S, memory, y, v):
    """The analogue velocity stage at rest on the initial motion."""
    memory.v_input = _slope(y, S) * v
    memory.v_filter = memory.v_input


@kernel(inline=True)
def velocity_stage(S, memory, y, v):
    """Advance the analogue velocity stage over one integration step that ends at (y, v).

    A first-order low-pass x' = w (u - x) of u = d/dt(potentiometer) = slope(y) v, solved
    exactly for u linear over the step (first-order hold) from its last input.
    """
    if S.ideal:
        return
    u0 = memory.v_input
    u1 = _slope(y, S) * v
    a = S.decay
    memory.v_filter = a * memory.v_filter + (1.0 - a) * u0 + (u1 - u0) * S.ramp
    memory.v_input = u1


@kernel(inline=True)
def measure(S, memory, noise, k, y, v, acc, p_p, p_n, F, kg, sample_time):
    """What the controller sees at sample k: (y, v, a, p_P, p_N) measured.

    ``memory`` is the chain's state (analogue velocity stage, hysteresis,
    differentiator), updated in place; ``noise[:, k]`` the sample's standard normals;
    ``F`` the sensors' faults, at the run's sample kg (:mod:`pneumadrive.faults`): they
    act on the converted readings, before the acceleration is differentiated. None (no
    faults) compiles without them.
    """
    if S.ideal:
        if F is None or F.shape[0] == 0:
            return y, v, acc, p_p, p_n
        return (sensor_reading(F, T_POSITION, kg, sample_time, y),
                sensor_reading(F, T_VELOCITY, kg, sample_time, v), acc,
                sensor_reading(F, T_PRESSURE_P, kg, sample_time, p_p),
                sensor_reading(F, T_PRESSURE_N, kg, sample_time, p_n))
    if not memory.started:
        memory.h_p = p_p
        memory.h_n = p_n
    y_m = adc(potentiometer(y, S) + S.sigma_y * noise[0, k], S.y_low,
              S.y_low + S.y_range, S.step_y)
    v_m = adc(memory.v_filter + S.sigma_v * noise[1, k], -S.v_range, S.v_range, S.step_v)
    pp_m, memory.h_p = pressure_sensor(p_p, memory.h_p, S, noise[2, k])
    pn_m, memory.h_n = pressure_sensor(p_n, memory.h_n, S, noise[3, k])
    if F is not None and F.shape[0] > 0:
        y_m = sensor_reading(F, T_POSITION, kg, sample_time, y_m)
        v_m = sensor_reading(F, T_VELOCITY, kg, sample_time, v_m)
        pp_m = sensor_reading(F, T_PRESSURE_P, kg, sample_time, pp_m)
        pn_m = sensor_reading(F, T_PRESSURE_N, kg, sample_time, pn_m)
    if not S.second_order:
        if not memory.started:
            memory.z0, memory.z1 = v_m, 0.0
        else:
            memory.z0, memory.z1 = levant1(memory.z0, memory.z1, v_m, S.lip, S.tau,
                                             S.k1, S.k2)
        a_m = memory.z1
    else:
        if not memory.started:
            memory.z0, memory.z1, memory.z2 = y_m, v_m, 0.0
        else:
            memory.z0, memory.z1, memory.z2 = levant2(memory.z0, memory.z1, memory.z2,
                                                         y_m, S.lip, S.tau, S.k1, S.k2,
                                                         S.k3)
        a_m = memory.z2
    memory.started = True
    return y_m, v_m, a_m, pp_m, pn_m
