"""Pressure regulation by input/output linearisation of each chamber (Eq. 21-26).

u_X = (-f_X - k_X e_X) / g_X makes e_X' = -k_X e_X for both chambers (matched model).
``M`` is the control model's record, ``K`` a supervisor's record (its k_p, k_n).
"""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.control.flowmodel import gain, leakage
from pneumadrive.control.lie import volumes


@kernel
def _chamber(krt, vol, p, flow_term, k, error, M):
    f = krt / vol * flow_term
    num = -f - k * error
    # g > 0: sgn u = sgn num selects psi+ or psi-
    sign = 1.0 if num >= 0.0 else -1.0
    g = krt / vol * gain(M, p, sign)
    return num / g


@kernel
def pressure_command(M, K, y, v, p_p, p_n, p_pd, p_nd):
    """(u_P, u_N) of Eq. 25 holding p_P, p_N at p_pd, p_nd [Pa], saturated."""
    vol_p, vol_n = volumes(M, y)
    krt = M.krt
    u_p = _chamber(krt, vol_p, p_p, leakage(M, p_p) - M.area_p * p_p * v / M.gas_rt,
                   K.k_p, p_p - p_pd, M)
    u_n = _chamber(krt, vol_n, p_n, leakage(M, p_n) + M.area_n * p_n * v / M.gas_rt,
                   K.k_n, p_n - p_nd, M)
    lim = M.u_limit
    return min(max(u_p, -lim), lim), min(max(u_n, -lim), lim)
