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
the Result) and ``compiled()`` (the plug-ins and records of a built-in law, which then runs inside the
compiled loop; its Python ``step`` calls the same compiled kernels and gives the same
commands).
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from pneumadrive.layout import Record, Slot
from pneumadrive.params import Bench
from pneumadrive.control.model import DEGREE, ControlModel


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
    """What a controller of your own provides (any object with these two methods; the
    built-in laws and supervisors are compiled ones of the same contract).

    ``reset(measurement, reference)`` is called once before the first sample;
    ``step(t, measurement, reference)`` at every sample t = k Ts returns the two valve
    commands ``(u_P, u_N)`` in volts, held until the next sample.
    """

    def reset(self, measurement: Measurement, reference: Reference) -> None: ...

    def step(self, t: float, measurement: Measurement, reference: Reference) -> tuple[float, float]: ...


# --- the records the compiled laws read -------------------------------------------------
MODEL = Record("control model", (
    Slot("krt", "J/kg", "k r T_S"),
    Slot("gas_rt", "J/kg", "r T_S"),
    Slot("area_p", "m^2", "S_P"),
    Slot("area_n", "m^2", "S_N"),
    Slot("vdead_p", "m^3", "V_DP"),
    Slot("vdead_n", "m^3", "V_DN"),
    Slot("half_stroke", "m", "l / 2"),
    Slot("mass", "kg", "M"),
    Slot("viscous", "N s/m", "b"),
    Slot("f_ext", "N", "F_ext"),
    Slot("u_limit", "V", "command limit"),
    Slot("p_low", "Pa", "the fitted pressure domain's low end (P_E)"),
    Slot("p_high", "Pa", "its high end (P_S)"),
    Slot("phi", "kg/s", "phi(s), highest power first", shape=(DEGREE + 1,)),
    Slot("psi_pos", "kg/(s V)", "psi+(s)", shape=(DEGREE + 1,)),
    Slot("psi_neg", "kg/(s V)", "psi-(s)", shape=(DEGREE + 1,)),
))

# the supervisor's state, recorded as ctrl_mode, p_P_d, p_N_d
SUPERVISOR_MEMORY = Record("supervisor memory", (
    Slot("mode", "1", "MODE_POSITION, MODE_PRESSURE or MODE_CORRECTING", kind="i8"),
    Slot("p_p_d", "Pa", "pressure reference of chamber P (held)"),
    Slot("p_n_d", "Pa", "pressure reference of chamber N (held)"),
))
# controller modes, recorded as ``ctrl_mode``
# MODE_CORRECTING: the pressure law acts, on references the supervisor moves on purpose
# (a controlled correction of the position; its motion is not a slip of the hold)
MODE_POSITION, MODE_PRESSURE, MODE_CORRECTING = 0, 1, 2
# every supervisor's record starts with the pressure law's gains (Eq. 25)
PRESSURE_GAINS = (Slot("k_p", "1/s", "pressure law's gain, chamber P (Eq. 25)"),
                  Slot("k_n", "1/s", "pressure law's gain, chamber N (Eq. 25)"))


def supervisor_record(plugin) -> Record:
    """The record of a supervisor plug-in: the pressure gains, then its own slots."""
    return Record(f"supervisor[{plugin.name}]", PRESSURE_GAINS + plugin.slots)


def supervisor_memory(plugin) -> Record:
    """The memory of a supervisor plug-in: SUPERVISOR_MEMORY (recorded), then its own."""
    if not plugin.memory:
        return SUPERVISOR_MEMORY
    return Record(f"supervisor memory[{plugin.name}]", SUPERVISOR_MEMORY.slots + plugin.memory)


def start_memory(plugin, mode: int, p_p_d: float = 0.0, p_n_d: float = 0.0) -> np.void:
    """A supervisor's fresh memory: its mode and pressure references, the rest zero."""
    H = supervisor_memory(plugin).zeros()
    H["mode"], H["p_p_d"], H["p_n_d"] = mode, p_p_d, p_n_d
    return H


def pack_model(bench: Bench, model: ControlModel) -> np.void:
    """The controller's knowledge of the bench: geometry, mass, air, and the flow model.

    Friction is neglected and T_P = T_N = T_S (Section 2.2 of the paper). ``model`` is a
    ControlModel or what :func:`pneumadrive.identify` returns.
    """
    from pneumadrive.control.model import as_control_model
    from pneumadrive.errors import expect

    expect(bench, Bench, "bench")
    model = as_control_model(model)
    c = bench.cylinder
    return MODEL.pack(
        krt=bench.air.polytropic_index * bench.air.gas_constant * bench.supply.supply_temperature,
        gas_rt=bench.air.gas_constant * bench.supply.supply_temperature,
        area_p=c.area_p, area_n=c.area_n, vdead_p=c.dead_volume_p, vdead_n=c.dead_volume_n,
        half_stroke=c.stroke / 2, mass=bench.load.mass, viscous=bench.load.viscous_friction,
        f_ext=bench.external_force, u_limit=bench.valve.command_limit,
        p_low=model.p_low, p_high=model.p_high,
        phi=model.phi, psi_pos=model.psi_pos, psi_neg=model.psi_neg)
