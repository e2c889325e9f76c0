"""Supervisors: when a built-in controller tracks the position and when it holds the
pressures. One module each; importing this package registers them all.

A supervisor plug-in provides ``decide(K, H, y, v, p_p, p_n, y_d, v_d)``, which updates
the supervisor's memory H (:data:`~pneumadrive.control.base.SUPERVISOR_MEMORY`: its mode
and the pressure references) in place from its record K. Every supervisor's record
starts with the pressure law's gains k_p, k_n (Eq. 25), used in MODE_PRESSURE.
"""

from __future__ import annotations

from ..base import PRESSURE_GAINS, supervisor_record
from .hold import PressureRegulation
from .none import NO_SUPERVISOR
from .paper import SwitchingParams, SwitchingSupervisor

__all__ = ["NO_SUPERVISOR", "PRESSURE_GAINS", "PressureRegulation", "SwitchingParams",
           "SwitchingSupervisor", "supervisor_record"]
