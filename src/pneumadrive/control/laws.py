"""The built-in controllers: position tracking, pressure regulation, switching.

Each packs its law into a vector once and steps through the compiled dispatcher
:func:`~pneumadrive.control.switching.supervise`, both from Python (``step``) and inside
the compiled loop (``compiled``): the two paths give the same commands.
"""

from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from ..params import Bench
from .base import (EPS_1, EPS_2, EPS_BACK, G1, G2, G3, G4, G5, K_A, K_N, K_P, K_V, K_Y, LAW,
                   LAW_BACKSTEPPING, LAW_LINEARISING, LAW_NONE, LAW_PID, LAW_SLIDING,
                   LAW_SUPERTWISTING, MODE_POSITION, MODE_PRESSURE, NMEM, SUPERVISED, TS_C,
                   Measurement, Reference, pack_model)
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


def _positive(name: str, value: float, *, zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) \
            or not (value >= 0 if zero else value > 0):
        raise ParameterError(f"controller.{name} = {value!r}: must be {'>=' if zero else '>'} 0")
    return float(value)


def _memory(mode: int, p_p: float = 0.0, p_n: float = 0.0) -> np.ndarray:
    mem = np.zeros(NMEM)
    mem[:3] = mode, p_p, p_n
    return mem


class PositionTracking(_BuiltinLaw):
    """Position tracking by input/output linearisation (Eq. 19) alone: u_P = -u_N."""

    name = "position"

    def __init__(self, bench: Bench, model: ControlModel, gains: PositionGains | None = None):
        self.gains = gains or PositionGains()
        C = pack_model(bench, model)
        C[LAW] = LAW_LINEARISING
        C[K_Y], C[K_V], C[K_A] = self.gains.k_y, self.gains.k_v, self.gains.k_a
        super().__init__(C, _memory(MODE_POSITION))


class _OtherLaw(_BuiltinLaw):
    """A position law of control/others.py with its gains in G1..G5."""

    law = LAW_NONE
    gain_names: tuple[str, ...] = ()

    def __init__(self, bench: Bench, model: ControlModel, gains: dict, sample_time: float):
        C = pack_model(bench, model)
        C[LAW] = self.law
        C[TS_C] = _positive("sample_time", sample_time)
        for slot, name in zip((G1, G2, G3, G4, G5), self.gain_names):
            C[slot] = gains[name]
        self.gains = dict(gains)
        super().__init__(C, _memory(MODE_POSITION))


class Backstepping(_OtherLaw):
    """Backstepping on e_y, e_v, e_a with gains c1, c2, c3 > 0 [1/s] (control/others.py)."""

    name = "backstepping"
    law = LAW_BACKSTEPPING
    gain_names = ("c1", "c2", "c3")

    def __init__(self, bench: Bench, model: ControlModel, *, c1: float = 30.0, c2: float = 40.0,
                 c3: float = 80.0, sample_time: float = 1e-3):
        super().__init__(bench, model, {"c1": _positive("c1", c1), "c2": _positive("c2", c2),
                                        "c3": _positive("c3", c3)}, sample_time)


class SlidingMode(_OtherLaw):
    """Sliding mode on s = e_a + 2 lam e_v + lam^2 e_y with a boundary layer phi [m/s^2],
    switching gain k [m/s^3] and linear gain eta [1/s] (control/others.py)."""

    name = "sliding"
    law = LAW_SLIDING
    gain_names = ("lam", "k", "phi", "eta")

    def __init__(self, bench: Bench, model: ControlModel, *, lam: float = 40.0, k: float = 20.0,
                 phi: float = 0.5, eta: float = 60.0, sample_time: float = 1e-3):
        super().__init__(bench, model, {"lam": _positive("lam", lam), "k": _positive("k", k),
                                        "phi": _positive("phi", phi),
                                        "eta": _positive("eta", eta, zero=True)}, sample_time)


class SuperTwisting(_OtherLaw):
    """Super-twisting (second-order sliding) on the same surface: alpha [m^(1/2)/s^2],
    beta [m/s^4] (control/others.py)."""

    name = "supertwisting"
    law = LAW_SUPERTWISTING
    gain_names = ("lam", "alpha", "beta")

    def __init__(self, bench: Bench, model: ControlModel, *, lam: float = 50.0,
                 alpha: float = 60.0, beta: float = 20.0, sample_time: float = 1e-3):
        super().__init__(bench, model, {"lam": _positive("lam", lam),
                                        "alpha": _positive("alpha", alpha),
                                        "beta": _positive("beta", beta)}, sample_time)


class PIDFeedforward(_OtherLaw):
    """PID on the position error with velocity and acceleration feedforward [V/m, V/(m s),
    V s/m, V s/m, V s^2/m] (control/others.py)."""

    name = "pid"
    law = LAW_PID
    gain_names = ("k_p", "k_i", "k_d", "k_fv", "k_fa")

    def __init__(self, bench: Bench, model: ControlModel, *, k_p: float = 100.0,
                 k_i: float = 100.0, k_d: float = 15.0, k_fv: float = 12.0, k_fa: float = 0.5,
                 sample_time: float = 1e-3):
        super().__init__(bench, model, {
            "k_p": _positive("k_p", k_p), "k_i": _positive("k_i", k_i, zero=True),
            "k_d": _positive("k_d", k_d, zero=True), "k_fv": _positive("k_fv", k_fv, zero=True),
            "k_fa": _positive("k_fa", k_fa, zero=True)}, sample_time)


POSITION_LAWS = {"linearising": PositionTracking, "backstepping": Backstepping,
                 "sliding": SlidingMode, "supertwisting": SuperTwisting, "pid": PIDFeedforward}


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
        super().__init__(C, _memory(MODE_PRESSURE, p_p_d, p_n_d))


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
        super().__init__(C, _memory(MODE_POSITION))
