"""Super-twisting (second-order sliding) on the surface s = e_a + 2 lam e_v + lam^2 e_y:
ds/dt = w, w = -alpha |s|^(1/2) sign(s) + nu, dnu/dt = -beta sign(s): s and ds/dt reach
0 in finite time without a discontinuous command. nu is integrated at the sample time
(explicit Euler), so the law is made for one sample time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.params import _q
from pneumadrive.control.lie import by_linearisation, order2_surface
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin


@dataclass(frozen=True)
class SuperTwistingGains(LawGains):
    """lam [1/s], alpha [m^(1/2)/s^2], beta [m/s^4]."""

    lam: float = _q("1/s", 0.0, 1e6, lo_open=True, default=50.0)
    alpha: float = _q("1", 0.0, 1e9, lo_open=True, default=60.0)
    beta: float = _q("1", 0.0, 1e9, lo_open=True, default=20.0)


@kernel
def supertwisting_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u [V] (before saturation) of the super-twisting law; L.nu is its integrator."""
    s, nominal = order2_surface(M, G.lam, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
    sign = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
    w = -G.alpha * math.sqrt(abs(s)) * sign + L.nu
    L.nu -= G.ts * G.beta * sign
    return by_linearisation(M, y, p_p, p_n, nominal + w)


class SuperTwisting(PositionLaw):
    """Super-twisting (second-order sliding) on the same surface as the sliding mode."""

    name = "supertwisting"
    plugin = law_plugin("supertwisting", __name__, "supertwisting_command",
                        SuperTwistingGains, sampled=True,
                        memory=(Slot("nu", "m/s^3", "the super-twisting integrator"),),
                        doc="super-twisting, second-order sliding mode")
