"""The recorded signals, declared once: the Result's names and units come from here."""

from __future__ import annotations

import numpy as np

from .._compile import kernel
from ..layout import Record, Slot

SIGNALS = Record("signals", (
    Slot("y", "m", "carriage position"),
    Slot("v", "m/s", "carriage velocity"),
    Slot("a", "m/s^2", "carriage acceleration (exactly 0 while stuck)"),
    Slot("p_P", "Pa", "pressure of chamber P"),
    Slot("p_N", "Pa", "pressure of chamber N"),
    Slot("T_P", "K", "temperature of chamber P"),
    Slot("T_N", "K", "temperature of chamber N"),
    Slot("x_P", "V", "spool position of valve P"),
    Slot("x_N", "V", "spool position of valve N"),
    Slot("u_P", "V", "command of valve P, saturated"),
    Slot("u_N", "V", "command of valve N, saturated"),
    Slot("F_a", "N", "applied force S_P p_P - S_N p_N - F_ext"),
    Slot("F_f", "N", "dry friction force"),
    Slot("mode", "1", "friction mode: +1, 0 (stuck), -1"),
    Slot("z", "m", "the friction law's internal state (recorded only if it has one)"),
))

# closed loop: the reference and the controller's own signals
CONTROL_SIGNALS = Record("control signals", (
    Slot("y_d", "m", "desired position"),
    Slot("v_d", "m/s", "desired velocity"),
    Slot("a_d", "m/s^2", "desired acceleration"),
    Slot("ctrl_mode", "1", "0 position control, 1 pressure regulation"),
    Slot("p_P_d", "Pa", "pressure reference of chamber P"),
    Slot("p_N_d", "Pa", "pressure reference of chamber N"),
    Slot("y_meas", "m", "measured position"),
    Slot("v_meas", "m/s", "measured velocity"),
    Slot("a_meas", "m/s^2", "measured acceleration"),
    Slot("p_P_meas", "Pa", "measured pressure, chamber P"),
    Slot("p_N_meas", "Pa", "measured pressure, chamber N"),
))


@kernel
def _columns(rows):
    out = np.empty((rows.shape[1], rows.shape[0]))
    for k in range(rows.shape[0]):
        for i in range(rows.shape[1]):
            out[i, k] = rows[k, i]
    return out


def columns(records: np.ndarray, record: Record) -> dict[str, np.ndarray]:
    """The recorded samples (an array of records, all float64 slots) as one contiguous
    array per signal, in one pass (ten times faster than copying field by field)."""
    names = record.names
    if records.dtype.itemsize != 8 * len(names) or any(
            records.dtype[n] != np.float64 for n in names):
        raise TypeError(f"{record.name}: columns() needs float64 slots only, unpadded")
    table = _columns(records.view(np.float64).reshape(records.shape[0], len(names)))
    return dict(zip(names, table))
