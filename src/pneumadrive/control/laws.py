"""The built-in controllers: position tracking, pressure regulation, switching.

Each packs its law into a vector once and steps through the compiled dispatcher
:func:`~pneumadrive.control.switching.supervise`, both from Python (``step``) and inside
the compiled loop (``compiled``): the two paths give the same commands.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..params import Bench
from .base import (EPS_1, EPS_2, EPS_BACK, K_A, K_N, K_P, K_V, K_Y, LAW, LAW_LINEARISING, LAW_NONE,
                   MODE_POSITION, MODE_PRESSURE, SUPERVISED, Measurement, Reference,
                   pack_model)
from .model import ControlModel
from .position import PositionGains
from .switching import supervise


class _BuiltinLaw:
    """Common part of the built-in laws (see the contract in control/base.py)."""

    name = "builtin"

    def __init__(self, C: np.ndarray, memory: np.ndarray):
        self._C = C
        self._initial = memory.copy()
        self._mem = memory.copy()

    def compiled(self) -> tuple[np.ndarray, np.ndarray]:
        """(packed law, initial controller state) for the compiled loop."""
        return self._C, self._initial.copy()

    def reset(self, measurement: Measurement, reference: Reference) -> None:
        self._mem[:] = self._initial

    def step(self, t: float, m: Measurement, r: Reference) -> tuple[float, float]:
        return supervise(self._C, self._mem, m.y, m.v, m.a, m.p_P, m.p_N,
                         r.y_d, r.v_d, r.a_d, r.j_d)

    def monitor(self) -> tuple[int, float, float]:
        return int(self._mem[0]), float(self._mem[1]), float(self._mem[2])


def _positive(name: str, value: float) -> float:
    if not (np.isfinite(value) and value > 0):
        raise ParameterError(f"controller.{name} = {value!r}: must be > 0")
    return float(value)


class PositionTracking(_BuiltinLaw):
    """Position tracking by input/output linearisation (Eq. 19) alone: u_P = -u_N."""

    name = "position"

    def __init__(self, bench: Bench, model: ControlModel, gains: PositionGains | None = None):
        self.gains = gains or PositionGains()
        C = pack_model(bench, model)
        C[LAW] = LAW_LINEARISING
        C[K_Y], C[K_V], C[K_A] = self.gains.k_y, self.gains.k_v, self.gains.k_a
        super().__init__(C, np.array([MODE_POSITION, 0.0, 0.0]))


class PressureRegulation(_BuiltinLaw):
    """Pressure regulation (Eq. 25) of both chambers at fixed references [Pa]."""

    name = "pressure"

    def __init__(self, bench: Bench, model: ControlModel, *, p_p_d: float, p_n_d: float,
                 k_p: float = 300.0, k_n: float = 300.0):
        C = pack_model(bench, model)
        C[LAW] = LAW_NONE
        C[K_P], C[K_N] = _positive("k_P", k_p), _positive("k_N", k_n)
        lo, hi = model.p_low, model.p_high
        for name, p in (("p_P_d", p_p_d), ("p_N_d", p_n_d)):
            if not lo <= p <= hi:
                raise ParameterError(f"controller.{name} = {p:g} Pa: outside [{lo:g}, {hi:g}] Pa")
        super().__init__(C, np.array([MODE_PRESSURE, p_p_d, p_n_d]))


class SwitchingSupervisor(_BuiltinLaw):
    """The paper's switching law: position tracking while moving, pressure regulation of
    the pressures captured at the stop while static (section 3.2).

    eps1 [m], eps2 [m/s]: the switching thresholds; eps_back [m] (default 10 eps1): the
    drift from y_stop at which a held carriage goes back to position control (an
    addition to the paper, see :mod:`pneumadrive.control.switching`).
    """

    name = "switching"

    def __init__(self, position: PositionTracking, *, k_p: float = 300.0, k_n: float = 300.0,
                 eps1: float = 0.3e-3, eps2: float = 3e-3, eps_back: float | None = None):
        C = position.compiled()[0].copy()
        C[SUPERVISED] = 1.0
        C[K_P], C[K_N] = _positive("k_P", k_p), _positive("k_N", k_n)
        C[EPS_1], C[EPS_2] = _positive("eps1", eps1), _positive("eps2", eps2)
        eps_back = 10.0 * eps1 if eps_back is None else eps_back
        if not (np.isfinite(eps_back) and eps_back > eps1):
            raise ParameterError(f"controller.eps_back = {eps_back!r} m: must be > eps1 = {eps1:g} m")
        C[EPS_BACK] = eps_back
        self.position = position
        super().__init__(C, np.array([MODE_POSITION, 0.0, 0.0]))
