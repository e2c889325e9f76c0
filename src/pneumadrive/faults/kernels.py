"""The faults' kernels: what a fault does to a reading, to the plant's record, to a
command (the table of :mod:`pneumadrive.faults`).

``F`` is an array of FAULT records, ``k`` the run's sample index (not a chunk's). With
no fault (an empty F) every function returns its input unchanged, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from pneumadrive.jit.dispatcher import kernel

# target codes (the order of faults.TARGETS)
T_SUPPLY, T_POSITION, T_VELOCITY, T_PRESSURE_P, T_PRESSURE_N, T_VALVE_P, T_VALVE_N, T_LOAD = (
    range(8))
# sensor shapes, valve shapes, supply shapes (the order in faults.TARGETS)
S_STUCK, S_DROPOUT, S_SPIKE, S_DRIFT, S_NOISE = range(5)
V_STUCK, V_BLOCKED = range(2)
SUPPLY_DROP, SUPPLY_RAMP, SUPPLY_LOSS = range(3)

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = np.uint64(30), np.uint64(27), np.uint64(31), np.uint64(11)


@kernel
def _mix(z):
    """splitmix64's finaliser: a uint64 to a well-mixed uint64."""
    z = z + _GOLDEN
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@kernel
def normal_draw(seed, k):
    """A standard normal number that depends only on (seed, k) (Box-Muller on two
    splitmix64 draws): a noise fault's noise at sample k, the same in any chunking."""
    a = _mix(_mix(np.uint64(seed)) + np.uint64(2 * k))
    b = _mix(_mix(np.uint64(seed)) + np.uint64(2 * k + 1))
    u1 = (float(a >> _S11) + 0.5) * (1.0 / 9007199254740992.0)
    u2 = float(b >> _S11) * (1.0 / 9007199254740992.0)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@kernel
def sensor_reading(F, target, k, sample_time, value):
    """The reading of sensor ``target`` at sample k with its faults applied."""
    for i in range(F.shape[0]):
        f = F[i]
        if f.target != target:
            continue
        if not f.k_start <= k < f.k_end:
            f.on = False
            continue
        if f.shape == S_STUCK:
            if not f.on:
                f.held = value
            value = f.held
        elif f.shape == S_DROPOUT:
            value = f.low
        elif f.shape == S_SPIKE:
            if (k - f.k_start) % f.period_samples == 0:
                value = value + f.level
        elif f.shape == S_DRIFT:
            value = value + f.rate * ((k - f.k_start) * sample_time)
        else:
            value = value + f.level * normal_draw(f.seed, k)
        f.on = True
    return value


@kernel
def supply_pressure(f, k):
    """P_S [Pa] under supply fault f at sample k (f active)."""
    if f.ramp_samples > 0 and k - f.k_start < f.ramp_samples:
        return f.base + (f.level - f.base) * ((k - f.k_start) / f.ramp_samples)
    return f.level


@kernel
def stuck_commands(F, k, u_p, u_n):
    """The commands a seized spool obeys: its position at the seizure (valve faults
    only; the plant's faults kernel captured it)."""
    for i in range(F.shape[0]):
        f = F[i]
        if f.shape == V_STUCK and f.on and f.k_start <= k < f.k_end:
            if f.target == T_VALVE_P:
                u_p = f.held
            elif f.target == T_VALVE_N:
                u_n = f.held
    return u_p, u_n
