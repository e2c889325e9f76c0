"""The chambers (Eq. 2, MODEL.md section 2.3): volumes, temperatures, and the polytropic
chamber plug-in (the paper's model, the default).

A chamber plug-in gives ``chamber_rates``: dp/dt of both chambers and the rates of their
temperature states theta_X (T_X = T_X0 theta_X^2, state.TH_X) from the net mass flows into
them and the piston's motion. ``polytropic`` is Eq. 2: the air's temperature follows its
pressure by T^k p^(1-k) = const, k = ``air.polytropic_index``, a lumped stand-in for the
heat the air exchanges with the walls. ``thermal`` (plant/thermal.py) is each chamber's
energy balance with Newton's law of heat exchange instead, for a bench that gives
``chamber.heat_transfer``.
"""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.plugins import PlugIn, register
from pneumadrive.plant.state import TH_N, TH_P


@kernel
def chamber_volumes(y, P):
    """V_P(y), V_N(y) [m^3] (Eq. 2)."""
    return (P.vdead_p + P.area_p * (P.half_stroke + y),
            P.vdead_n + P.area_n * (P.half_stroke - y))


@kernel
def chamber_temperatures(x, P):
    """T_P, T_N [K] of the chambers' air: T_X = T_X0 theta_X^2 (state.TH_X)."""
    return P.t_ref_p * x[TH_P] * x[TH_P], P.t_ref_n * x[TH_N] * x[TH_N]


@kernel
def polytropic_rates(v, p_p, p_n, th_p, th_n, t_p, t_n, q_p, q_n, vol_p, vol_n, P):
    """(dp_P, dp_N, dtheta_P, dtheta_N)/dt of Eq. 2, the paper's typo corrected:
    dp/dt = k / V (r T q_m -+ S p v), and theta = (p / p_0)^((k - 1) / (2 k)), so
    dtheta/dt = (k - 1) / (2 k) theta (dp/dt) / p (MODEL.md 2.3)."""
    dp_p = P.kappa / vol_p * (P.gas_r * t_p * q_p - P.area_p * p_p * v)
    dp_n = P.kappa / vol_n * (P.gas_r * t_n * q_n + P.area_n * p_n * v)
    dth_p = 0.5 * P.t_exp * th_p * dp_p / p_p
    dth_n = 0.5 * P.t_exp * th_n * dp_n / p_n
    return dp_p, dp_n, dth_p, dth_n


def _pack_polytropic(bench) -> dict:
    k = bench.air.polytropic_index
    return {"kappa": k, "t_exp": (k - 1.0) / k}


POLYTROPIC = register(PlugIn(
    role="chamber", name="polytropic", module=__name__,
    kernels={"chamber_rates": "polytropic_rates"},
    slots=(Slot("kappa", "1", "polytropic index k"), Slot("t_exp", "1", "(k - 1) / k")),
    pack=_pack_polytropic,
    doc="Eq. 2: T^k p^(1-k) = const, the polytropic index standing for the heat exchange"))


def chamber_plugin(bench) -> PlugIn:
    """The chamber model of a bench: ``thermal`` if it gives chamber.heat_transfer, else
    the paper's polytropic chambers."""
    if bench.chamber.heat_transfer is None:
        return POLYTROPIC
    from pneumadrive.plant.thermal import THERMAL

    return THERMAL
