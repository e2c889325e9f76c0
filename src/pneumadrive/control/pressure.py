"""Pressure regulation by input/output linearisation of each chamber (Eq. 21-26).

u_X = (-f_X - k_X e_X) / g_X makes e_X' = -k_X e_X for both chambers (matched model).
"""

from __future__ import annotations

from .._compile import kernel
from .base import AREA_N, AREA_P, GAS_RT, K_N, K_P, KRT, U_LIMIT
from .flowmodel import gain, leakage
from .lie import volumes


@kernel
def _chamber(krt, vol, p, flow_term, k, error, C):
    f = krt / vol * flow_term
    num = -f - k * error
    # g > 0: sgn u = sgn num selects psi+ or psi-
    sign = 1.0 if num >= 0.0 else -1.0
    g = krt / vol * gain(C, p, sign)
    return num / g


@kernel
def pressure_command(C, y, v, p_p, p_n, p_pd, p_nd):
    """(u_P, u_N) of Eq. 25 holding p_P, p_N at p_pd, p_nd [Pa], saturated."""
    vol_p, vol_n = volumes(C, y)
    krt = C[KRT]
    u_p = _chamber(krt, vol_p, p_p, leakage(C, p_p) - C[AREA_P] * p_p * v / C[GAS_RT],
                   C[K_P], p_p - p_pd, C)
    u_n = _chamber(krt, vol_n, p_n, leakage(C, p_n) + C[AREA_N] * p_n * v / C[GAS_RT],
                   C[K_N], p_n - p_nd, C)
    lim = C[U_LIMIT]
    return min(max(u_p, -lim), lim), min(max(u_n, -lim), lim)
