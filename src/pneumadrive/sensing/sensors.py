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

Noise is drawn before the run from NumPy's PCG64 generator seeded with ``seed``
(:func:`noise_table`): the same seed gives the same result to the bit, on both
controller paths. ``ideal`` sensors give the exact states, sampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._compile import kernel
from ..errors import ParameterError
from ..params import _q, _Section
from .differentiator import levant1, levant2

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


# packed vector of the chain
(IDEAL, STEP_P, FS_P, SIGMA_P, NL_P, HYST_P, Y_LOW, Y_RANGE, STEP_Y, SIGMA_Y, LIN_Y, V_RANGE,
 STEP_V, SIGMA_V, METHOD, LIP, TAU, DECAY, RAMP, K1, K2, K3) = range(22)
NS = 22
# sensor memory: hysteresis outputs, differentiator states, started flag, the analogue
# velocity stage's output [m/s] and its last input
H_P, H_N, Z0, Z1, Z2, STARTED, V_FILTER, V_INPUT = range(8)
NM = 8


def pack_sensors(chain: SensorChain, stroke: float, sample_time: float,
                 substeps: int) -> np.ndarray:
    """The chain as the kernels read it; ``substeps`` steps per sample advance the
    analogue velocity stage."""
    levels = 2.0 ** chain.adc_bits - 1.0
    S = np.zeros(NS)
    S[IDEAL] = 1.0 if chain.ideal else 0.0
    S[FS_P] = chain.pressure_full_scale
    S[STEP_P] = chain.pressure_full_scale / levels
    S[SIGMA_P] = chain.pressure_precision / 3.0
    S[NL_P] = chain.pressure_nonlinearity * chain.pressure_full_scale
    S[HYST_P] = chain.pressure_hysteresis * chain.pressure_full_scale
    S[Y_LOW], S[Y_RANGE] = -stroke / 2.0, stroke
    S[STEP_Y] = stroke / levels
    S[SIGMA_Y] = chain.position_precision / 3.0
    S[LIN_Y] = chain.position_linearity
    S[V_RANGE] = chain.velocity_range
    S[STEP_V] = 2.0 * chain.velocity_range / levels
    S[SIGMA_V] = chain.velocity_noise
    S[METHOD] = float(METHODS.index(chain.acceleration))
    S[LIP] = chain.lipschitz
    if chain.acceleration == "levant1":
        S[K1], S[K2] = chain.levant1_gain_1, chain.levant1_gain_2
    else:
        S[K1], S[K2], S[K3] = chain.levant2_gain_1, chain.levant2_gain_2, chain.levant2_gain_3
    S[TAU] = sample_time
    w_h = 2.0 * math.pi * chain.velocity_cutoff * sample_time / substeps
    S[DECAY] = math.exp(-w_h)
    S[RAMP] = 1.0 - (1.0 - S[DECAY]) / w_h
    return S


@kernel
def adc(value, low, high, step):
    """A/D conversion: clipped to [low, high], rounded to the nearest level."""
    value = min(max(value, low), high)
    return low + step * math.floor((value - low) / step + 0.5)


@kernel
def potentiometer(y, S):
    """The potentiometer's analogue output [m] for the position y (linearity bow)."""
    s = (y - S[Y_LOW]) / S[Y_RANGE]
    return y + S[LIN_Y] * S[Y_RANGE] * (8.0 * s * (1.0 - s) - 1.0)


@kernel(inline=True)
def pressure_sensor(p, memory, which, S, noise):
    """Measured pressure [Pa]: bow non-linearity, hysteresis (play), noise, A/D."""
    s = p / S[FS_P]
    analogue = p + S[NL_P] * 4.0 * s * (1.0 - s)
    half = 0.5 * S[HYST_P]
    out = min(max(memory[which], analogue - half), analogue + half)
    memory[which] = out
    return adc(out + S[SIGMA_P] * noise, 0.0, S[FS_P], S[STEP_P])


def noise_table(chain: SensorChain, samples: int) -> np.ndarray:
    """Standard normal draws for the chain's 4 noisy channels (y, v, p_P, p_N) at each
    sample, from NumPy's PCG64 seeded with ``chain.seed``; shape (4, samples)."""
    if chain.ideal:
        return np.zeros((4, 1))
    return np.random.Generator(np.random.PCG64(chain.seed)).standard_normal((4, samples))


@kernel
def _slope(y, S):
    # d/dy of the potentiometer's output: 1 + the linearity bow's slope
    s = (y - S[Y_LOW]) / S[Y_RANGE]
    return 1.0 + 8.0 * S[LIN_Y] * (1.0 - 2.0 * s)


@kernel
def start_velocity_stage(S, memory, y, v):
    """The analogue velocity stage at rest on the initial motion."""
    memory[V_INPUT] = _slope(y, S) * v
    memory[V_FILTER] = memory[V_INPUT]


@kernel(inline=True)
def velocity_stage(S, memory, y, v):
    """Advance the analogue velocity stage over one integration step that ends at (y, v).

    A first-order low-pass x' = w (u - x) of u = d/dt(potentiometer) = slope(y) v, solved
    exactly for u linear over the step (first-order hold) from its last input.
    """
    if S[IDEAL] > 0.5:
        return
    u0 = memory[V_INPUT]
    u1 = _slope(y, S) * v
    a = S[DECAY]
    memory[V_FILTER] = a * memory[V_FILTER] + (1.0 - a) * u0 + (u1 - u0) * S[RAMP]
    memory[V_INPUT] = u1


@kernel(inline=True)
def measure(S, memory, noise, k, y, v, acc, p_p, p_n):
    """What the controller sees at sample k: (y, v, a, p_P, p_N) measured.

    ``memory`` is the chain's state (analogue velocity stage, hysteresis,
    differentiator), updated in place; ``noise[:, k]`` the sample's standard normals.
    """
    if S[IDEAL] > 0.5:
        return y, v, acc, p_p, p_n
    if memory[STARTED] == 0.0:
        memory[H_P] = p_p
        memory[H_N] = p_n
    y_m = adc(potentiometer(y, S) + S[SIGMA_Y] * noise[0, k], S[Y_LOW],
              S[Y_LOW] + S[Y_RANGE], S[STEP_Y])
    v_m = adc(memory[V_FILTER] + S[SIGMA_V] * noise[1, k], -S[V_RANGE], S[V_RANGE], S[STEP_V])
    pp_m = pressure_sensor(p_p, memory, H_P, S, noise[2, k])
    pn_m = pressure_sensor(p_n, memory, H_N, S, noise[3, k])
    if S[METHOD] < 0.5:
        if memory[STARTED] == 0.0:
            memory[Z0], memory[Z1] = v_m, 0.0
        else:
            memory[Z0], memory[Z1] = levant1(memory[Z0], memory[Z1], v_m, S[LIP], S[TAU],
                                             S[K1], S[K2])
        a_m = memory[Z1]
    else:
        if memory[STARTED] == 0.0:
            memory[Z0], memory[Z1], memory[Z2] = y_m, v_m, 0.0
        else:
            memory[Z0], memory[Z1], memory[Z2] = levant2(memory[Z0], memory[Z1], memory[Z2],
                                                         y_m, S[LIP], S[TAU], S[K1], S[K2],
                                                         S[K3])
        a_m = memory[Z2]
    memory[STARTED] = 1.0
    return y_m, v_m, a_m, pp_m, pn_m
