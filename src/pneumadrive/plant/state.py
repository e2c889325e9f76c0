"""The plant's state, its discrete modes, its events and the kernel's status codes.

The continuous state travels through the kernels as a tuple (see
:class:`~pneumadrive.layout.TupleLayout`); its index constants below are unpacked from
the declaration, in its order (tests/test_layout.py checks that they agree).
"""

from __future__ import annotations

from pneumadrive.layout import Record, Slot, TupleLayout

STATE = TupleLayout("state", (
    Slot("y", "m", "carriage position, in [-l/2, l/2]"),
    Slot("v", "m/s", "carriage velocity"),
    Slot("p_P", "Pa", "pressure of chamber P (absolute)"),
    Slot("p_N", "Pa", "pressure of chamber N (absolute)"),
    Slot("x_P", "V", "spool position of valve P"),
    Slot("dx_P", "V/s", "its first derivative"),
    Slot("ddx_P", "V/s^2", "its second derivative"),
    Slot("x_N", "V", "spool position of valve N"),
    Slot("dx_N", "V/s", "its first derivative"),
    Slot("ddx_N", "V/s^2", "its second derivative"),
    Slot("theta_P", "1", "(p_P / p_P0)^((k - 1) / (2 k)): T_P = T_P0 theta_P^2 (MODEL.md 2.3)"),
    Slot("theta_N", "1", "the same for chamber N"),
    Slot("z", "m", "the friction law's internal state (LuGre's bristle deflection; "
                   "0 for true stick)"),
))
Y, V, PP, PN, XP, XP1, XP2, XN, XN1, XN2, TH_P, TH_N, Z = STATE.constants()
NX = STATE.size

# The discrete state: the friction mode (+1 slip with v > 0, 0 stick, -1 slip with
# v < 0), the end-stop contact (+1 resting at y = +l/2, -1 at y = -l/2, 0 free) and the
# spools' hysteresis (the play's outputs: the inputs the spools follow).
DISCRETE = Record("discrete", (
    Slot("mode", "1", "friction mode: +1, 0 (stuck), -1", kind="i8"),
    Slot("stop", "1", "end-stop contact: +1, 0 (free), -1", kind="i8"),
    Slot("u_in_p", "V", "valve P's input after its hysteresis (valve.hysteresis)"),
    Slot("u_in_n", "V", "valve N's input after its hysteresis"),
))
SLIP_POS, STICK, SLIP_NEG = 1, 0, -1

# event kinds recorded by the kernel
EV_BREAKAWAY_POS, EV_BREAKAWAY_NEG, EV_STICK, EV_REVERSAL, EV_IMPACT_POS, EV_IMPACT_NEG = (
    1, 2, 3, 4, 5, 6)
EVENT_NAMES = {
    EV_BREAKAWAY_POS: "breakaway+",
    EV_BREAKAWAY_NEG: "breakaway-",
    EV_STICK: "stick",
    EV_REVERSAL: "reversal",
    EV_IMPACT_POS: "impact+",
    EV_IMPACT_NEG: "impact-",
}

# The event location stops when the bracket on the event time is this narrow [s].
EVENT_TIME_TOL = 1e-13
# More events than this in one integration step is Zeno behaviour: the step stops.
MAX_EVENTS_PER_STEP = 200

# kernel status codes
OK, NON_FINITE, NON_POSITIVE_PRESSURE, TOO_MANY_EVENTS, EVENT_BUFFER_FULL, EVENT_NOT_LOCATED = range(6)
