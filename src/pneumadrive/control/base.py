"""The controller contract, and the packed vector the compiled laws read.

A controller is an object with

``reset(measurement, reference) -> None``
    called once before the first sample, with the first measurement and reference;
``step(t, measurement, reference) -> (u_P, u_N)``
    called at every sample t = k Ts; returns the two valve commands [V], held by the
    zero-order hold until the next sample. It may keep its own state between calls
    and must read nothing but its arguments: the plant's true state never reaches it.

``measurement`` is a :class:`Measurement` (what the sensors give), ``reference`` a
:class:`Reference` (the desired trajectory at t). A controller may also offer
``monitor() -> (mode, p_P_d, p_N_d)`` (its mode and pressure references, recorded in
the Result) and ``compiled() -> ndarray`` (the packed vector of a built-in law, which
then runs inside the compiled loop; the Python ``step`` gives the same commands).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..params import Bench
from .model import DEGREE, ControlModel


class Measurement(NamedTuple):
    """What the controller sees: y [m], v [m/s], a [m/s^2], p_P, p_N [Pa]."""

    y: float
    v: float
    a: float
    p_P: float
    p_N: float


class Reference(NamedTuple):
    """The desired trajectory at a sample: y_d [m], v_d [m/s], a_d [m/s^2], j_d [m/s^3]."""

    y_d: float
    v_d: float
    a_d: float
    j_d: float


@runtime_checkable
class Controller(Protocol):
    def reset(self, measurement: Measurement, reference: Reference) -> None: ...

    def step(self, t: float, measurement: Measurement, reference: Reference) -> tuple[float, float]: ...


# --- the packed vector of the built-in laws -------------------------------------------
(KRT, AREA_P, AREA_N, VDEAD_P, VDEAD_N, HALF_STROKE, MASS, VISCOUS, F_EXT, U_LIMIT, GAS_RT,
 K_Y, K_V, K_A, K_P, K_N, EPS_1, EPS_2, EPS_BACK, LAW, SUPERVISED, P_LOW, P_HIGH,
 G1, G2, G3, G4, G5, TS_C) = range(29)
PHI = 29
PSI_POS = PHI + DEGREE + 1
PSI_NEG = PSI_POS + DEGREE + 1
NC = PSI_NEG + DEGREE + 1

# position laws: G1..G5 are the gains of the laws other than the linearising one
LAW_NONE, LAW_LINEARISING, LAW_BACKSTEPPING, LAW_SLIDING, LAW_SUPERTWISTING, LAW_PID = range(6)
# the controller's state: mode, the held pressures, and the integrator of a law
MEM_MODE, MEM_P_P, MEM_P_N, MEM_I0 = range(4)
NMEM = 4
# controller modes, recorded as ``ctrl_mode``
MODE_POSITION, MODE_PRESSURE = 0, 1


def pack_model(bench: Bench, model: ControlModel) -> np.ndarray:
    """The controller's knowledge of the bench: geometry, mass, air, and the flow model.

    Friction is neglected and T_P = T_N = T_S (Section 2.2 of the paper).
    """
    C = np.zeros(NC)
    c = bench.cylinder
    C[KRT] = bench.air.polytropic_index * bench.air.gas_constant * bench.supply.supply_temperature
    C[GAS_RT] = bench.air.gas_constant * bench.supply.supply_temperature
    C[AREA_P], C[AREA_N] = c.area_p, c.area_n
    C[VDEAD_P], C[VDEAD_N] = c.dead_volume_p, c.dead_volume_n
    C[HALF_STROKE] = c.stroke / 2
    C[MASS] = bench.load.mass
    C[VISCOUS] = bench.load.viscous_friction
    C[F_EXT] = bench.external_force
    C[U_LIMIT] = bench.valve.command_limit
    C[P_LOW], C[P_HIGH] = model.p_low, model.p_high
    C[PHI:PSI_POS] = model.phi
    C[PSI_POS:PSI_NEG] = model.psi_pos
    C[PSI_NEG:NC] = model.psi_neg
    return C
