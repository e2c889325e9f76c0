"""Position tracking by input/output linearisation (Eq. 14-20): the paper's law.

With u = u_P = -u_N the position is of relative degree three:
da/dt = Lf3y + LgLf2y u, and Eq. 19 imposes e''' + K_a e'' + K_v e' + K_y e = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.params import _q
from pneumadrive.control.lie import by_linearisation, lf3y
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin


@dataclass(frozen=True)
class PositionGains(LawGains):
    """K_y [1/s^3], K_v [1/s^2], K_a [1/s] of Eq. 19; the paper's are 96000, 6800, 150."""

    k_y: float = _q("1/s^3", 0.0, 1e15, lo_open=True, doc="K_y", default=96000.0)
    k_v: float = _q("1/s^2", 0.0, 1e12, lo_open=True, doc="K_v", default=6800.0)
    k_a: float = _q("1/s", 0.0, 1e6, lo_open=True, doc="K_a", default=150.0)

    def _check(self) -> None:
        # Hurwitz: s^3 + K_a s^2 + K_v s + K_y
        if not self.k_a * self.k_v > self.k_y:
            raise ParameterError(
                f"controller gains K_y = {self.k_y:g}, K_v = {self.k_v:g}, K_a = {self.k_a:g}: "
                "s^3 + K_a s^2 + K_v s + K_y is not Hurwitz (need K_a K_v > K_y)")

    @classmethod
    def from_poles(cls, poles) -> "PositionGains":
        """Gains placing the error dynamics' three poles [1/s] (real parts < 0)."""
        poles = np.asarray(poles, dtype=complex)
        if poles.shape != (3,) or not np.all(poles.real < 0):
            raise ParameterError(f"controller.poles = {poles.tolist()}: need three poles with "
                                 "negative real parts")
        c = np.real_if_close(np.poly(poles))
        if np.iscomplexobj(c):
            raise ParameterError("controller.poles: complex poles must come in conjugate pairs")
        return cls(k_y=float(c[3]), k_v=float(c[2]), k_a=float(c[1]))

    def poles(self) -> np.ndarray:
        return np.roots([1.0, self.k_a, self.k_v, self.k_y])


@kernel
def linearising_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u of Eq. 19 (before saturation)."""
    num = (-lf3y(M, y, v, a, p_p, p_n) + j_d - G.k_a * (a - a_d) - G.k_v * (v - v_d)
           - G.k_y * (y - y_d))
    return by_linearisation(M, y, p_p, p_n, num)


class PositionTracking(PositionLaw):
    """Position tracking by input/output linearisation (Eq. 19) alone: u_P = -u_N."""

    name = "position"
    plugin = law_plugin("linearising", __name__, "linearising_command", PositionGains,
                        doc="input/output linearisation, Eq. 19")

    def __init__(self, bench, model, gains: PositionGains | None = None, **kwargs):
        super().__init__(bench, model, gains, **kwargs)


#: the law named for its method, like the other laws (``PositionTracking`` is its older
#: name, kept)
FeedbackLinearising = PositionTracking
#: its gains, named for the law
LinearisingGains = PositionGains
