"""Sliding mode on the surface of order 2, s = e_a + 2 lam e_v + lam^2 e_y (on s = 0 the
error obeys (d/dt + lam)^2 e = 0): u makes ds/dt = -k sat(s / phi) - eta s, a boundary
layer of width phi against chattering; s reaches the layer in at most |s0| / k.
"""

from __future__ import annotations

from dataclasses import dataclass

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.params import _q
from pneumadrive.control.lie import by_linearisation, order2_surface
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin


@dataclass(frozen=True)
class SlidingGains(LawGains):
    """lam [1/s], switching gain k [m/s^3], boundary layer phi [m/s^2], linear gain
    eta [1/s]."""

    lam: float = _q("1/s", 0.0, 1e6, lo_open=True, default=40.0)
    k: float = _q("m/s^3", 0.0, 1e9, lo_open=True, default=20.0)
    phi: float = _q("m/s^2", 0.0, 1e6, lo_open=True, default=0.5)
    eta: float = _q("1/s", 0.0, 1e6, default=60.0)


@kernel
def sliding_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u [V] (before saturation) of the sliding-mode law."""
    s, nominal = order2_surface(M, G.lam, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
    sat = min(max(s / G.phi, -1.0), 1.0)
    return by_linearisation(M, y, p_p, p_n, nominal - G.k * sat - G.eta * s)


class SlidingMode(PositionLaw):
    """Sliding mode on s = e_a + 2 lam e_v + lam^2 e_y with a boundary layer."""

    name = "sliding"
    plugin = law_plugin("sliding", __name__, "sliding_command", SlidingGains,
                        doc="first-order sliding mode with a boundary layer")
