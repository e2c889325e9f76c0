"""Pressure regulation alone (Eq. 25): both chambers held at fixed references."""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Record
from pneumadrive.plugins import PlugIn, register
from pneumadrive.control.base import MODE_PRESSURE, supervisor_record
from pneumadrive.control.builtin import BuiltinController
from pneumadrive.control.laws.none import NONE, NoGains


@kernel
def hold_decide(M, K, H, y, v, p_p, p_n, y_d, v_d):
    """Always hold the pressures at their references."""
    H.mode = MODE_PRESSURE


HOLD = register(PlugIn(role="supervisor", name="hold", module=__name__,
                       kernels={"supervisor_decide": "hold_decide"},
                       doc="pressure regulation at fixed references"))


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
            or value == float("inf"):
        raise ParameterError(f"controller.{name} = {value!r} 1/s: allowed range (0, inf) 1/s")
    return float(value)


class PressureRegulation(BuiltinController):
    """Pressure regulation (Eq. 25) of both chambers at fixed references p_p_d, p_n_d [Pa],
    with the gains k_p, k_n [1/s]."""

    name = "pressure"

    def __init__(self, bench, model, *, p_p_d: float, p_n_d: float, k_p: float = 300.0,
                 k_n: float = 300.0):
        lo, hi = model.p_low, model.p_high
        for name, p in (("p_P_d", p_p_d), ("p_N_d", p_n_d)):
            if not lo <= p <= hi:
                raise ParameterError(f"controller.{name} = {p:g} Pa: outside [{lo:g}, {hi:g}] Pa")
        K = supervisor_record(HOLD).pack(k_p=_positive("k_P", k_p), k_n=_positive("k_N", k_n))
        super().__init__(bench, model, law=NONE, gains=Record("gains[none]", ()).pack(),
                         supervisor=HOLD, constants=K, mode=MODE_PRESSURE, p_p_d=p_p_d,
                         p_n_d=p_n_d)
        self.gains = NoGains()
