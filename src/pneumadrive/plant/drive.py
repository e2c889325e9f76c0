"""The electropneumatic drive's parameters as the compiled plant reads them (MODEL.md 2).

The plant's record is the core below (geometry, load, air, spool dynamics, supply)
plus the slots of its plug-ins (friction law, flow stage), packed once per
simulation. The kernels that integrate it are in :mod:`pneumadrive.engine.loop._plant_template`.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from pneumadrive.layout import Record, Slot
from pneumadrive.params import Bench
from pneumadrive.plugins import PlugIn
from pneumadrive.errors import ParameterError
from pneumadrive.plant.flow import ISO6358, TABLE, flow_table
from pneumadrive.plant.lapped import LAPPED

CORE = (
    Slot("mass", "kg", "moving mass M"),
    Slot("inv_mass", "1/kg", "1 / M"),
    Slot("area_p", "m^2", "S_P, piston side"),
    Slot("area_n", "m^2", "S_N, rod side"),
    Slot("vdead_p", "m^3", "V_DP, chamber P at y = -l/2"),
    Slot("vdead_n", "m^3", "V_DN, chamber N at y = +l/2"),
    Slot("half_stroke", "m", "l / 2"),
    Slot("viscous", "N s/m", "viscous friction b"),
    Slot("f_ext", "N", "F_ext = P_atm (S_P - S_N) + external load"),
    Slot("restitution", "1", "end stops' coefficient of restitution"),
    Slot("gas_r", "J/(kg K)", "gas constant r"),
    Slot("p_supply", "Pa", "P_S"),
    Slot("p_exhaust", "Pa", "P_E"),
    Slot("a11", "1/s", "spool dynamics, Eq. 1"),
    Slot("a12", "1/s^2", "spool dynamics, Eq. 1"),
    Slot("a13", "1/s^3", "spool dynamics, Eq. 1 (k1 = a13: static gain 1)"),
    Slot("u_max", "V", "command limit"),
    Slot("inv_u_max", "1/V", "1 / command limit"),
    Slot("t_ref_p", "K", "T_P0: chamber P's temperature at the start"),
    Slot("t_ref_n", "K", "T_N0"),
    Slot("root_ref_p", "1", "sqrt(T_0 / T_P0): flow temperature factor at T_P0"),
    Slot("root_ref_n", "1", "sqrt(T_0 / T_N0)"),
    Slot("q_gain_p", "1", "1, or 0 while a fault blocks chamber P's line"),
    Slot("q_gain_n", "1", "1, or 0 while a fault blocks chamber N's line"),
    Slot("hyst_half", "V", "half the width of the spools' hysteresis (valve.hysteresis)"),
)


def flow_plugin(bench) -> PlugIn:
    """The flow stage of a bench: its measured map if it names one, else the analytic map,
    with the spool's lap if valve.overlap is not 0 (plant/lapped.py)."""
    if bench.flow.map_file is not None:
        if bench.valve.overlap != 0.0:
            raise ParameterError(f"valve.overlap = {bench.valve.overlap:g} V: a measured flow "
                                 "map already holds the spool's lap; give 0 with flow.map_file")
        return TABLE
    if bench.valve.overlap != 0.0:
        return LAPPED
    return ISO6358


def plant_plugins(bench: Bench) -> tuple[PlugIn, PlugIn, PlugIn]:
    """(friction, flow, chamber) plug-ins of a bench."""
    from pneumadrive.plant.chamber import chamber_plugin
    from pneumadrive.plant.friction import friction_plugin

    return friction_plugin(bench), flow_plugin(bench), chamber_plugin(bench)


def plant_record(friction: PlugIn, flow: PlugIn, chamber: PlugIn) -> Record:
    """The declared record of the plant for this set of plug-ins."""
    return Record(f"plant[{friction.name},{flow.name},{chamber.name}]",
                  CORE + friction.slots + flow.slots + chamber.slots)


def pack(bench: Bench, t_p0: float, t_n0: float) -> tuple[np.void, np.ndarray]:
    """(the plant's record, its flow table) for the bench and the chambers' initial
    temperatures [K].

    The chamber temperatures follow the corrected polytropic law
    ``T_X = T_X0 (p_X / p_X0)^((k - 1) / k)`` from the initial state (p_X0, T_X0), as
    T_X0 theta_X^2 with theta_X integrated from 1 (state.TH_X).
    """
    c, va, fl = bench.cylinder, bench.valve, bench.flow
    plugins = plant_plugins(bench)
    a11, a12, a13 = va.coefficients()
    values = dict(
        mass=bench.load.mass, inv_mass=1.0 / bench.load.mass,
        area_p=c.area_p, area_n=c.area_n, vdead_p=c.dead_volume_p, vdead_n=c.dead_volume_n,
        half_stroke=c.stroke / 2.0, viscous=bench.load.viscous_friction,
        f_ext=bench.external_force, restitution=bench.end_stops.restitution,
        gas_r=bench.air.gas_constant,
        p_supply=bench.supply.supply_pressure, p_exhaust=bench.supply.exhaust_pressure,
        a11=a11, a12=a12, a13=a13, u_max=va.command_limit, inv_u_max=1.0 / va.command_limit,
        t_ref_p=t_p0, t_ref_n=t_n0,
        # sqrt(T_0 / T) factors of the flow: each chamber at its reference
        root_ref_p=math.sqrt(fl.reference_temperature / t_p0),
        root_ref_n=math.sqrt(fl.reference_temperature / t_n0),
        q_gain_p=1.0, q_gain_n=1.0, hyst_half=0.5 * va.hysteresis,
    )
    for plugin in plugins:
        values.update(plugin.pack(bench))
    return plant_record(*plugins).pack(**values), flow_table(bench)


def characteristic(bench: Bench) -> "Callable":
    """The plant's static characteristic q_m(u, p) [kg/s] at T = T_S, as a NumPy function.

    This is what a test bench measures when it holds the spool at u [V] and the outlet
    at p [Pa]; the identification of the control model samples it.
    """
    P, T = pack(bench, bench.supply.supply_temperature, bench.supply.supply_temperature)
    flow = plant_plugins(bench)[1]
    rate = flow.kernel("flow_rate")
    root_s = math.sqrt(bench.flow.reference_temperature / bench.supply.supply_temperature)

    def q_m(u, p):
        u_b, p_b = np.broadcast_arrays(np.asarray(u, float), np.asarray(p, float))
        out = np.empty(u_b.shape)
        for idx in np.ndindex(u_b.shape):
            out[idx] = rate(u_b[idx], p_b[idx], root_s, P, T)
        return out

    return q_m
