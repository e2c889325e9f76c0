"""Position tracking by input/output linearisation (Eq. 14-20).

With u = u_P = -u_N the position is of relative degree three:
da/dt = Lf3y + LgLf2y u, and Eq. 19 imposes e''' + K_a e'' + K_v e' + K_y e = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._compile import kernel
from ..errors import ParameterError
from .base import K_A, K_V, K_Y, LAW, LAW_LINEARISING, LAW_NONE, U_LIMIT
from .lie import by_linearisation, lf3y
from .others import other_position_law


@dataclass(frozen=True)
class PositionGains:
    """K_y [1/s^3], K_v [1/s^2], K_a [1/s] of Eq. 19; the paper's are 96000, 6800, 150."""

    k_y: float = 96000.0
    k_v: float = 6800.0
    k_a: float = 150.0

    def __post_init__(self) -> None:
        for name in ("k_y", "k_v", "k_a"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ParameterError(f"controller.{name} = {value!r}: must be > 0")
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
def linearising_position(C, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u of Eq. 19 (before saturation)."""
    num = (-lf3y(C, y, v, a, p_p, p_n) + j_d - C[K_A] * (a - a_d) - C[K_V] * (v - v_d)
           - C[K_Y] * (y - y_d))
    return by_linearisation(C, y, p_p, p_n, num)


@kernel
def position_command(C, mem, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """(u_P, u_N) of the position law selected by C[LAW], saturated; ``mem`` holds the
    laws' integrators."""
    law = int(C[LAW])
    u = 0.0
    if law == LAW_LINEARISING:
        u = linearising_position(C, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
    elif law != LAW_NONE:
        u = other_position_law(C, mem, law, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
    lim = C[U_LIMIT]
    u = min(max(u, -lim), lim)
    return u, -u
