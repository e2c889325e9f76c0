"""The control model's terms shared by the laws (Eq. 14-16): chamber volumes, Lf^3 y,
and the command that gives a wanted jerk."""

from __future__ import annotations

from .._compile import kernel
from .base import AREA_N, AREA_P, GAS_RT, HALF_STROKE, KRT, MASS, VDEAD_N, VDEAD_P, VISCOUS
from .flowmodel import gain, leakage


@kernel
def volumes(C, y):
    """The controller's V_P(y), V_N(y) [m^3] (y kept inside the stroke)."""
    y = min(max(y, -C[HALF_STROKE]), C[HALF_STROKE])
    return (C[VDEAD_P] + C[AREA_P] * (C[HALF_STROKE] + y),
            C[VDEAD_N] + C[AREA_N] * (C[HALF_STROKE] - y))


@kernel
def lf3y(C, y, v, a, p_p, p_n):
    """Lf^3 y of Eq. 16a: the jerk of the control model with u = 0 [m/s^3]."""
    vol_p, vol_n = volumes(C, y)
    krt = C[KRT]
    m = C[MASS]
    return (C[AREA_P] * krt / (m * vol_p) * (leakage(C, p_p) - C[AREA_P] * p_p * v / C[GAS_RT])
            - C[AREA_N] * krt / (m * vol_n) * (leakage(C, p_n) + C[AREA_N] * p_n * v / C[GAS_RT])
            - C[VISCOUS] / m * a)


@kernel
def by_linearisation(C, y, p_p, p_n, jerk):
    """The u [V] that gives the model's jerk ``jerk`` + Lf3y: jerk / LgLf2y (Eq. 16b).

    LgLf2y > 0, so sgn u = sgn jerk decides which psi applies to each chamber.
    """
    vol_p, vol_n = volumes(C, y)
    sign = 1.0 if jerk >= 0.0 else -1.0
    lglf2y = C[KRT] / C[MASS] * (C[AREA_P] * gain(C, p_p, sign) / vol_p
                                 + C[AREA_N] * gain(C, p_n, -sign) / vol_n)
    return jerk / lglf2y
