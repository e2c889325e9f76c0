"""The chambers (Eq. 2, MODEL.md section 2.3): volumes and the polytropic temperatures."""

from __future__ import annotations

from .._compile import kernel
from .state import TH_N, TH_P


@kernel
def chamber_volumes(y, P):
    """V_P(y), V_N(y) [m^3] (Eq. 2)."""
    return (P.vdead_p + P.area_p * (P.half_stroke + y),
            P.vdead_n + P.area_n * (P.half_stroke - y))


@kernel
def chamber_temperatures(x, P):
    """T_P, T_N [K] of the polytropic law T^k p^(1-k) = const (MODEL.md 2.3):
    T_X = T_X0 theta_X^2 with theta_X = (p_X / p_X0)^((k - 1) / (2 k)) (state.TH_X)."""
    return P.t_ref_p * x[TH_P] * x[TH_P], P.t_ref_n * x[TH_N] * x[TH_N]
