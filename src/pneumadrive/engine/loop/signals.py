"""The recorded signals, declared once: the Result's names and units come from here."""

from __future__ import annotations

from pneumadrive.layout import Slot, Table

SIGNALS = Table("signals", (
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
CONTROL_SIGNALS = Table("control signals", (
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


# the row numbers the kernels write: out[SIG.y, k], ctl[CTL.y_d, k]
SIG = SIGNALS.index
CTL = CONTROL_SIGNALS.index
