"""Supervisors: when a built-in controller tracks the position and when it holds the
pressures. One module each; importing this package registers them all.

A supervisor plug-in provides ``decide(M, K, H, y, v, p_p, p_n, y_d, v_d)``, which updates
the supervisor's memory H in place from the measurement, the control model M (what the
controller knows of the bench: never the plant's friction) and its record K. H starts
with :data:`~pneumadrive.control.base.SUPERVISOR_MEMORY` (its mode and the pressure
references, recorded), then the plug-in's own ``memory`` slots. Every supervisor's
record starts with the pressure law's gains k_p, k_n (Eq. 25), used in MODE_PRESSURE.
"""

from __future__ import annotations

from pneumadrive.control.base import PRESSURE_GAINS, supervisor_record
from pneumadrive.control.supervisors.hold import PressureRegulation
from pneumadrive.control.supervisors.none import NO_SUPERVISOR
from pneumadrive.control.supervisors.paper import SwitchingParams, SwitchingSupervisor
from pneumadrive.control.supervisors.robust import RobustParams, RobustSwitching
from pneumadrive.control.supervisors.settle import SettleParams, SettleSwitching

__all__ = ["NO_SUPERVISOR", "PRESSURE_GAINS", "PressureRegulation", "RobustParams",
           "RobustSwitching", "SettleParams", "SettleSwitching", "SwitchingParams",
           "SwitchingSupervisor", "supervisor_record"]
