"""The other position laws of the paper's comparison, for the same third-order model
(Eq. 14: da/dt = Lf3y + LgLf2y u, with e_y = y - y_d, e_v = v - v_d, e_a = a - a_d).

Backstepping (the standard recursive design): z1 = e_y, z2 = e_v + c1 z1,
z3 = e_a + c1 e_v + z1 + c2 z2, and u makes dz3/dt = -z2 - c3 z3, so that
V = (z1^2 + z2^2 + z3^2) / 2 has dV/dt = -c1 z1^2 - c2 z2^2 - c3 z3^2.

Sliding mode on the surface of order 2, s = e_a + 2 lam e_v + lam^2 e_y (on s = 0 the
error obeys (d/dt + lam)^2 e = 0): u makes ds/dt = -k sat(s / phi) - eta s, a boundary
layer of width phi against chattering; s reaches the layer in at most |s0| / k.

Super-twisting (second-order sliding) on the same surface: ds/dt = w,
w = -alpha |s|^(1/2) sign(s) + nu, dnu/dt = -beta sign(s): s and ds/dt reach 0 in
finite time without a discontinuous command.

PID with velocity and acceleration feedforward, the industrial baseline:
u = -(K_p e_y + K_i int e_y + K_d e_v) + K_fv v_d + K_fa a_d [V]; not model-based, the
integral clamped so that K_i int e_y stays within the command limit.
"""

from __future__ import annotations

import math

from .._compile import kernel
from .base import (G1, G2, G3, G4, G5, LAW_BACKSTEPPING, LAW_PID, LAW_SLIDING,
                   LAW_SUPERTWISTING, MEM_I0, TS_C, U_LIMIT)
from .lie import by_linearisation, lf3y


@kernel
def other_position_law(C, mem, law, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    """u [V] (before saturation) of backstepping, sliding mode, super-twisting or PID."""
    e_y, e_v, e_a = y - y_d, v - v_d, a - a_d
    if law == LAW_PID:
        if C[G2] > 0.0:
            bound = C[U_LIMIT] / C[G2]
            mem[MEM_I0] = min(max(mem[MEM_I0] + C[TS_C] * e_y, -bound), bound)
        return -(C[G1] * e_y + C[G2] * mem[MEM_I0] + C[G3] * e_v) + C[G4] * v_d + C[G5] * a_d
    free = -lf3y(C, y, v, a, p_p, p_n) + j_d
    if law == LAW_BACKSTEPPING:
        c1, c2, c3 = C[G1], C[G2], C[G3]
        z1 = e_y
        z2 = e_v + c1 * z1
        z3 = e_a + c1 * e_v + z1 + c2 * z2
        jerk = free - z2 - c3 * z3 - c1 * e_a - e_v - c2 * (e_a + c1 * e_v)
        return by_linearisation(C, y, p_p, p_n, jerk)
    lam = C[G1]
    s = e_a + 2.0 * lam * e_v + lam * lam * e_y
    nominal = free - 2.0 * lam * e_a - lam * lam * e_v
    if law == LAW_SLIDING:
        sat = min(max(s / C[G3], -1.0), 1.0)
        return by_linearisation(C, y, p_p, p_n, nominal - C[G2] * sat - C[G4] * s)
    if law == LAW_SUPERTWISTING:
        sign = 1.0 if s > 0.0 else (-1.0 if s < 0.0 else 0.0)
        w = -C[G2] * math.sqrt(abs(s)) * sign + mem[MEM_I0]
        mem[MEM_I0] -= C[TS_C] * C[G3] * sign
        return by_linearisation(C, y, p_p, p_n, nominal + w)
    return 0.0
