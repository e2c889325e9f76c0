"""Position tracking by input/output linearisation (Eq. 14-20).

With u = u_P = -u_N the position is of relative degree three:
da/dt = Lf3y + LgLf2y u, and Eq. 19 imposes e''' + K_a e'' + K_v e' + K_y e = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._compile import kernel
from ..errors import ParameterError
from .base import (AREA_N, AREA_P, GAS_RT, HALF_STROKE, K_A, K_V, K_Y, KRT, LAW,
                   LAW_LINEARISING, MASS, U_LIMIT, VDEAD_N, VDEAD_P, VISCOUS)
from .flowmodel import gain, leakage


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
def volumes(C, y):
    """The controller's V_P(y), V_N(y) [m^3] (y kept inside the stroke)."""
    y = min(max(y, -C[HALF_STROKE]), C[HALF_STROKE])
    return (C[VDEAD_P] + C[AREA_P] * (C[HALF_STROKE] + y),
            C[VDEAD_N] + C[AREA_N] * (C[HALF_STROKE] - y))


@kernel
def linearising_position(C, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u of Eq. 19 (before saturation)."""
    vol_p, vol_n = volumes(C, y)
    krt = C[KRT]
    m = C[MASS]
    lf3y = (C[AREA_P] * krt / (m * vol_p) * (leakage(C, p_p) - C[AREA_P] * p_p * v / C[GAS_RT])
            - C[AREA_N] * krt / (m * vol_n) * (leakage(C, p_n) + C[AREA_N] * p_n * v / C[GAS_RT])
            - C[VISCOUS] / m * a)
    num = -lf3y + j_d - C[K_A] * (a - a_d) - C[K_V] * (v - v_d) - C[K_Y] * (y - y_d)
    # LgLf2y > 0, so sgn u = sgn num decides which psi applies to each chamber
    sign = 1.0 if num >= 0.0 else -1.0
    lglf2y = krt / m * (C[AREA_P] * gain(C, p_p, sign) / vol_p
                        + C[AREA_N] * gain(C, p_n, -sign) / vol_n)
    return num / lglf2y


@kernel
def position_command(C, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """(u_P, u_N) of the position law selected by C[LAW], saturated."""
    u = 0.0
    if int(C[LAW]) == LAW_LINEARISING:
        u = linearising_position(C, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d)
    lim = C[U_LIMIT]
    u = min(max(u, -lim), lim)
    return u, -u
