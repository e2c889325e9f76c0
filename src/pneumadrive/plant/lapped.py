"""A servodistributor spool with overlap or underlap (MODEL.md section 2.2).

The analytic flow stage (:mod:`pneumadrive.plant.flow`) with the spool's lap u0 =
``valve.overlap`` [V] in its openings: with U the command limit and x the spool
position, the supply and exhaust orifices open by the fractions ::

    o_in  = clamp((x - u0) / (U - u0), 0, 1),    o_out = clamp((-x - u0) / (U - u0), 0, 1)

An overlap (u0 > 0) is a dead band |x| <= u0 in which both are closed (leakage only); an
underlap (u0 < 0) opens both by -u0 / (U - u0) at null, an extra leakage band. Either
way the full opening is reached at |x| = U. Chosen for a bench whose valve.overlap is
not 0; at 0 the bench keeps the critical-centre map (``iso6358``) untouched.
"""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.plugins import PlugIn, register
from pneumadrive.plant.flow import ISO6358, orifice


@kernel
def lapped_rate(u, p, root_t, P, T):
    """q_m [kg/s] into a chamber at p [Pa], spool at u [V], with the spool's lap."""
    span = P.c_max - P.c_leak
    c_in = P.c_leak + span * min(max((u - P.lap) * P.inv_lap_span, 0.0), 1.0)
    c_out = P.c_leak + span * min(max((-u - P.lap) * P.inv_lap_span, 0.0), 1.0)
    root_s = P.root_supply
    law = (P.b_cr, P.inv_span, P.r_edge, P.lam_slope)
    q_in = orifice(c_in, P.p_supply, root_s, p, root_t, P.rho_0, law)
    q_out = orifice(c_out, p, root_t, P.p_exhaust, root_s, P.rho_0, law)
    return q_in - q_out


def _pack(bench) -> dict:
    u0, lim = bench.valve.overlap, bench.valve.command_limit
    return {**ISO6358.pack(bench), "lap": u0, "inv_lap_span": 1.0 / (lim - u0)}


LAPPED = register(PlugIn(
    role="flow", name="iso6358-lapped", module=__name__, kernels={"flow_rate": "lapped_rate"},
    slots=ISO6358.slots + (Slot("lap", "V", "the spool's lap u0: > 0 overlap, < 0 underlap"),
                           Slot("inv_lap_span", "1/V", "1 / (U - u0)")),
    pack=_pack, doc="ISO 6358 orifices opened by a spool with overlap or underlap"))
