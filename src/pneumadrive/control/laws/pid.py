"""PID with velocity and acceleration feedforward, the industrial baseline:
u = -(K_p e_y + K_i int e_y + K_d e_v) + K_fv v_d + K_fa a_d [V]; not model-based, the
integral (explicit Euler at the sample time) clamped so that K_i int e_y stays within
the command limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.params import _q
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin


@dataclass(frozen=True)
class PIDGains(LawGains):
    """Valve gains of the PID and its feedforward (a scenario names them k_pid_p,
    k_pid_i, k_pid_d, k_fv, k_fa: k_p is the pressure law's gain there)."""

    aliases: ClassVar[dict[str, str]] = {"k_pid_p": "k_p", "k_pid_i": "k_i", "k_pid_d": "k_d"}
    k_p: float = _q("V/m", 0.0, 1e9, lo_open=True, default=100.0)
    k_i: float = _q("V/(m s)", 0.0, 1e9, default=100.0)
    k_d: float = _q("V s/m", 0.0, 1e9, default=15.0)
    k_fv: float = _q("V s/m", 0.0, 1e9, default=12.0)
    k_fa: float = _q("V s^2/m", 0.0, 1e9, default=0.5)


@kernel
def pid_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u [V] (before saturation) of the PID with feedforward; L.integral is int e_y."""
    e_y, e_v = y - y_d, v - v_d
    if G.k_i > 0.0:
        bound = M.u_limit / G.k_i
        L.integral = min(max(L.integral + G.ts * e_y, -bound), bound)
    return -(G.k_p * e_y + G.k_i * L.integral + G.k_d * e_v) + G.k_fv * v_d + G.k_fa * a_d


class PIDFeedforward(PositionLaw):
    """PID on the position error with velocity and acceleration feedforward."""

    name = "pid"
    plugin = law_plugin("pid", __name__, "pid_command", PIDGains, sampled=True,
                        memory=(Slot("integral", "m s", "the integral of e_y"),),
                        doc="PID with velocity and acceleration feedforward")
