"""Backstepping on the third-order model (Eq. 14: da/dt = Lf3y + LgLf2y u, with
e_y = y - y_d, e_v = v - v_d, e_a = a - a_d), the standard recursive design:
z1 = e_y, z2 = e_v + c1 z1, z3 = e_a + c1 e_v + z1 + c2 z2, and u makes
dz3/dt = -z2 - c3 z3, so that V = (z1^2 + z2^2 + z3^2) / 2 has
dV/dt = -c1 z1^2 - c2 z2^2 - c3 z3^2.
"""

from __future__ import annotations

from dataclasses import dataclass

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.params import _q
from pneumadrive.control.lie import by_linearisation, lf3y
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin


@dataclass(frozen=True)
class BacksteppingGains(LawGains):
    """c1, c2, c3 [1/s]: the same poles as the paper's gains by default."""

    c1: float = _q("1/s", 0.0, 1e6, lo_open=True, default=30.0)
    c2: float = _q("1/s", 0.0, 1e6, lo_open=True, default=40.0)
    c3: float = _q("1/s", 0.0, 1e6, lo_open=True, default=80.0)


@kernel
def backstepping_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u [V] (before saturation) of the backstepping law."""
    e_y, e_v, e_a = y - y_d, v - v_d, a - a_d
    free = -lf3y(M, y, v, a, p_p, p_n) + j_d
    c1, c2, c3 = G.c1, G.c2, G.c3
    z1 = e_y
    z2 = e_v + c1 * z1
    z3 = e_a + c1 * e_v + z1 + c2 * z2
    jerk = free - z2 - c3 * z3 - c1 * e_a - e_v - c2 * (e_a + c1 * e_v)
    return by_linearisation(M, y, p_p, p_n, jerk)


class Backstepping(PositionLaw):
    """Backstepping on e_y, e_v, e_a with gains c1, c2, c3 > 0 [1/s]."""

    name = "backstepping"
    plugin = law_plugin("backstepping", __name__, "backstepping_command", BacksteppingGains,
                        doc="backstepping on e_y, e_v, e_a")
