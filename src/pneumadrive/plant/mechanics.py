"""The carriage's forces and end stops, shared by every friction law (MODEL.md 2.4, 2.7)."""

from __future__ import annotations

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.plant.state import EV_IMPACT_NEG, EV_IMPACT_POS, PN, PP, V, Y

# A rebound slower than this [m/s] ends as a lasting contact: no Zeno bouncing.
MIN_REBOUND_SPEED = 1e-3


@kernel
def applied_force(x, P):
    """F_a = S_P p_P - S_N p_N - F_ext [N]: the force that friction must hold (Eq. 11)."""
    return P.area_p * x[PP] - P.area_n * x[PN] - P.f_ext


@kernel
def with_motion(x, y, v):
    """The state x with the carriage's position and velocity replaced."""
    return (y, v) + x[2:]


@kernel
def impact(x, mode, P):
    """The end stop in direction ``mode`` is reached: (event kind, rebound speed, state at
    the stop with the rebound velocity). A rebound slower than MIN_REBOUND_SPEED is 0."""
    kind = EV_IMPACT_POS if mode > 0 else EV_IMPACT_NEG
    rebound = -P.restitution * x[V]
    if abs(rebound) > MIN_REBOUND_SPEED:
        return kind, rebound, with_motion(x, mode * P.half_stroke, rebound)
    return kind, 0.0, with_motion(x, mode * P.half_stroke, 0.0)


@kernel
def end_stop_margin(x, direction, P):
    """l/2 - s y [m]: < 0 once the carriage has passed the end stop in direction s."""
    return P.half_stroke - direction * x[Y]
