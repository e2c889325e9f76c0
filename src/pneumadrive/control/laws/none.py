"""No position law: u = 0. The law under a supervisor that always holds the pressures
(:class:`~pneumadrive.control.supervisors.hold.PressureRegulation`)."""

from __future__ import annotations

from dataclasses import dataclass

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.control.laws.base import LawGains, law_plugin


@dataclass(frozen=True)
class NoGains(LawGains):
    """No gains."""


@kernel
def no_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u = 0 [V]."""
    return 0.0


NONE = law_plugin("none", __name__, "no_command", NoGains, doc="no position law (u = 0)")
