"""Chambers with heat exchange through the walls: each chamber's energy balance (MODEL.md
section 2.3.1), chosen for a bench that gives ``chamber.heat_transfer``.

For the air of a chamber (an ideal gas, c_v = r / (gamma - 1), U = p V / (gamma - 1)),
with the net mass flow q into it and Newton's law for the heat through its walls::

    dp/dt = gamma / V (r T_in q - p dV/dt) + (gamma - 1) / V h A_w (T_w - T)
    dT/dt = T (dp/dt / p + dV/dt / V - r T q / (p V))

where T_in is the supply's temperature when air comes in (q > 0) and the chamber's own
when it goes out, A_w(y) the wetted area (both end faces and the barrel, plus the rod in
chamber N, the dead volume counted as barrel length), T_w the wall's temperature. With
h = 0 the chambers are adiabatic (T V^(gamma-1) = const while sealed); a sealed chamber at
rest relaxes to T_w with the time constant m c_v / (h A_w).

The polytropic index stands for the heat exchange in the paper's model; here gamma is the
true ratio of heat capacities (``air.heat_capacity_ratio``, 1.4 for air) and the index is
not used by the plant (the control model keeps it).
"""

from __future__ import annotations

import math

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.plugins import PlugIn, register


@kernel
def thermal_rates(v, p_p, p_n, th_p, th_n, t_p, t_n, q_p, q_n, vol_p, vol_n, P):
    """(dp_P, dp_N, dtheta_P, dtheta_N)/dt of the chambers' energy balances; theta_X =
    sqrt(T_X / T_X0), so dtheta/dt = theta (dT/dt) / (2 T)."""
    dv_p = P.area_p * v            # dV_P/dt
    dv_n = -P.area_n * v           # dV_N/dt
    tin_p = P.t_supply if q_p > 0.0 else t_p
    tin_n = P.t_supply if q_n > 0.0 else t_n
    heat_p = (P.hw_cap_p + P.hw_len_p * vol_p) * (P.t_wall - t_p)   # h A_w (T_w - T) [W]
    heat_n = (P.hw_cap_n + P.hw_len_n * vol_n) * (P.t_wall - t_n)
    dp_p = (P.gamma * (P.gas_r * tin_p * q_p - p_p * dv_p) + P.gamma_m1 * heat_p) / vol_p
    dp_n = (P.gamma * (P.gas_r * tin_n * q_n - p_n * dv_n) + P.gamma_m1 * heat_n) / vol_n
    dth_p = 0.5 * th_p * (dp_p / p_p + (dv_p - P.gas_r * t_p * q_p / p_p) / vol_p)
    dth_n = 0.5 * th_n * (dp_n / p_n + (dv_n - P.gas_r * t_n * q_n / p_n) / vol_n)
    return dp_p, dp_n, dth_p, dth_n


def _pack(bench) -> dict:
    c, ch = bench.cylinder, bench.chamber
    h = ch.heat_transfer
    gamma = bench.air.heat_capacity_ratio
    wall = ch.wall_temperature if ch.wall_temperature is not None \
        else bench.supply.supply_temperature
    return {
        "gamma": gamma, "gamma_m1": gamma - 1.0,
        "t_supply": bench.supply.supply_temperature, "t_wall": wall,
        # A_w,P = 2 S_P + pi D V_P / S_P;  A_N = 2 S_N + pi (D + d) V_N / S_N
        "hw_cap_p": h * 2.0 * c.area_p, "hw_len_p": h * math.pi * c.bore / c.area_p,
        "hw_cap_n": h * 2.0 * c.area_n,
        "hw_len_n": h * math.pi * (c.bore + c.rod_diameter) / c.area_n,
    }


THERMAL = register(PlugIn(
    role="chamber", name="thermal", module=__name__,
    kernels={"chamber_rates": "thermal_rates"},
    slots=(Slot("gamma", "1", "ratio of heat capacities c_p / c_v"),
           Slot("gamma_m1", "1", "gamma - 1"),
           Slot("t_supply", "K", "T_S, the temperature of the air coming in"),
           Slot("t_wall", "K", "T_w, the walls' temperature"),
           Slot("hw_cap_p", "W/K", "h 2 S_P: the end faces of chamber P"),
           Slot("hw_len_p", "W/(K m^3)", "h pi D / S_P: chamber P's barrel, per volume"),
           Slot("hw_cap_n", "W/K", "h 2 S_N"),
           Slot("hw_len_n", "W/(K m^3)", "h pi (D + d) / S_N: barrel and rod, per volume")),
    pack=_pack,
    doc="each chamber's energy balance, with Newton's heat exchange through the walls"))
