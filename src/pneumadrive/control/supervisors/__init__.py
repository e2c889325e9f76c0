"""Supervisors: when a built-in controller tracks the position and when it holds the
pressures. One module each; importing this package registers them all.

A supervisor plug-in provides ``decide(K, H, y, v, p_p, p_n, y_d, v_d)``, which updates
the supervisor's memory H (:data:`~pneumadrive.control.base.SUPERVISOR_MEMORY`: its mode
and the pressure references) in place from its record K. Every supervisor's record
starts with the pressure law's gains k_p, k_n (Eq. 25), used in MODE_PRESSURE.
"""

from __future__ import annotations

from ...layout import Record, Slot

PRESSURE_GAINS = (Slot("k_p", "1/s", "pressure law's gain, chamber P (Eq. 25)"),
                  Slot("k_n", "1/s", "pressure law's gain, chamber N (Eq. 25)"))


def supervisor_record(plugin) -> Record:
    """The record of a supervisor: the pressure gains, then its own slots."""
    return Record(f"supervisor[{plugin.name}]", PRESSURE_GAINS + plugin.slots)


from .hold import PressureRegulation  # noqa: E402
from .none import NO_SUPERVISOR  # noqa: E402
from .paper import SwitchingParams, SwitchingSupervisor  # noqa: E402

__all__ = ["NO_SUPERVISOR", "PRESSURE_GAINS", "PressureRegulation", "SwitchingParams",
           "SwitchingSupervisor", "supervisor_record"]
