"""The control model's terms shared by the laws (Eq. 14-16): chamber volumes, Lf^3 y,
and the command that gives a wanted jerk. ``M`` is the control model's record
(:data:`~pneumadrive.control.base.MODEL`)."""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.control.flowmodel import gain, leakage


@kernel
def volumes(M, y):
    """The controller's V_P(y), V_N(y) [m^3] (y kept inside the stroke)."""
    y = min(max(y, -M.half_stroke), M.half_stroke)
    return (M.vdead_p + M.area_p * (M.half_stroke + y),
            M.vdead_n + M.area_n * (M.half_stroke - y))


@kernel
def lf3y(M, y, v, a, p_p, p_n):
    """Lf^3 y of Eq. 16a: the jerk of the control model with u = 0 [m/s^3]."""
    vol_p, vol_n = volumes(M, y)
    krt = M.krt
    m = M.mass
    return (M.area_p * krt / (m * vol_p) * (leakage(M, p_p) - M.area_p * p_p * v / M.gas_rt)
            - M.area_n * krt / (m * vol_n) * (leakage(M, p_n) + M.area_n * p_n * v / M.gas_rt)
            - M.viscous / m * a)


@kernel
def by_linearisation(M, y, p_p, p_n, jerk):
    """The u [V] that gives the model's jerk ``jerk`` + Lf3y: jerk / LgLf2y (Eq. 16b).

    LgLf2y > 0, so sgn u = sgn jerk decides which psi applies to each chamber.
    """
    vol_p, vol_n = volumes(M, y)
    sign = 1.0 if jerk >= 0.0 else -1.0
    lglf2y = M.krt / M.mass * (M.area_p * gain(M, p_p, sign) / vol_p
                               + M.area_n * gain(M, p_n, -sign) / vol_n)
    return jerk / lglf2y


@kernel
def order2_surface(M, lam, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """(s, the jerk that keeps ds/dt = 0) for the sliding surface of order 2,
    s = e_a + 2 lam e_v + lam^2 e_y, of the sliding-mode and super-twisting laws."""
    e_y, e_v, e_a = y - y_d, v - v_d, a - a_d
    free = -lf3y(M, y, v, a, p_p, p_n) + j_d
    s = e_a + 2.0 * lam * e_v + lam * lam * e_y
    return s, free - 2.0 * lam * e_a - lam * lam * e_v
