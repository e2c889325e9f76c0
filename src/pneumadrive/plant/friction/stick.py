"""True stick with Tustin/Stribeck sliding friction (Eq. 3, 4, 13): the default law.

Friction is a hybrid model. While sliding in direction ``s`` (+1 or -1) the dry friction
force is ``s (F_c + (F_s - F_c) exp(-c |v|))`` with the side's F_s, F_c. While stuck the
velocity is exactly zero and the friction force equals the applied force, as long as it
stays inside the stiction band ``-F_s- <= F_a <= F_s+`` (Eq. 13). The integrators locate
the instants where the band is left (breakaway) or where the velocity reaches zero
(stick, or reversal if the applied force is outside the band), inside a step
(MODEL.md section 2.5). The bristle state z is not used (its rate is 0).
"""

from __future__ import annotations

import math

import numpy as np

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.plugins import ROLES, PlugIn, register
from pneumadrive.plant.mechanics import applied_force, end_stop_margin, impact, with_motion
from pneumadrive.plant.state import EV_BREAKAWAY_NEG, EV_BREAKAWAY_POS, EV_REVERSAL, EV_STICK, V, Y


@kernel
def sliding_friction(v, direction, fs_pos, fs_neg, fc_pos, fc_neg, c):
    """Dry friction force [N] while sliding in ``direction`` (+1 / -1) at velocity v."""
    if direction > 0:
        return fc_pos + (fs_pos - fc_pos) * math.exp(-c * abs(v))
    return -(fc_neg + (fs_neg - fc_neg) * math.exp(-c * abs(v)))


@kernel
def mode_at_rest(applied, fs_pos, fs_neg, blocked):
    """Friction mode of a body at rest under ``applied`` force [N].

    +1 (slip up) if the force exceeds F_s+, -1 if below -F_s-, 0 (stick) inside the band.
    ``blocked`` (+1 or -1) is an end stop in that direction, which forbids moving into it.
    """
    if applied > fs_pos and blocked != 1:
        return 1
    if applied < -fs_neg and blocked != -1:
        return -1
    return 0


@kernel
def resting_friction(applied, fs_pos, fs_neg):
    """Friction force [N] at rest: it balances the applied force up to the band's edge.

    Beyond the edge (possible only against an end stop) the stop takes the rest.
    """
    return min(max(applied, -fs_neg), fs_pos)


# --- the friction plug-in's kernels -----------------------------------------------------

@kernel
def mech_force(x, mode, f_a, P):
    """The net force [N] on the carriage under the applied force f_a: 0 while stuck."""
    if mode == 0:
        return 0.0
    v = x[V]
    f_f = sliding_friction(v, mode, P.fs_pos, P.fs_neg, P.fc_pos, P.fc_neg, P.stribeck)
    return f_a - P.viscous * v - f_f


@kernel
def mech_z_rate(x, mode, P):
    """dz/dt: true stick has no internal state."""
    return 0.0


@kernel
def mech_friction(x, mode, P):
    """The dry friction force [N] in the current mode."""
    if mode == 0:
        return resting_friction(applied_force(x, P), P.fs_pos, P.fs_neg)
    return sliding_friction(x[V], mode, P.fs_pos, P.fs_neg, P.fc_pos, P.fc_neg, P.stribeck)


@kernel
def mech_mode_at_rest(f_a, x, P, stop):
    """The mode of the carriage at rest in state x under f_a [N], against end stop
    ``stop`` (this law's band does not depend on the state)."""
    return mode_at_rest(f_a, P.fs_pos, P.fs_neg, stop)


@kernel
def band_event(which, x, mode, stop, P, fs_pos, fs_neg):
    """Event function ``which`` (0 or 1) of the current mode for the band [-fs_neg,
    fs_pos]; an event is a sign change to < 0.

    Sliding in direction s: 0 is s v (the motion stops), 1 is l/2 - s y (an end stop is
    reached). Stuck: 0 is F_s+ - F_a, 1 is F_a + F_s- (the stiction band is left); an end
    stop that the carriage rests against disables the breakaway into it.
    """
    if mode != 0:
        if which == 0:
            return mode * x[V]
        return end_stop_margin(x, mode, P)
    f_a = applied_force(x, P)
    if which == 0:
        return fs_pos - f_a if stop != 1 else np.inf
    return f_a + fs_neg if stop != -1 else np.inf


@kernel
def band_transition(which, x, D, P, fs_pos, fs_neg):
    """Apply the event ``which`` of the current mode, for the band [-fs_neg, fs_pos]:
    (its kind, the state after it). ``D`` (the discrete state: friction mode, end-stop
    contact) is updated in place. A stop and an impact leave the pressures as they are,
    so the band holds after them too."""
    mode = D.mode
    stop = D.stop
    if mode == 0:
        D.stop = 0
        if which == 0:
            D.mode = 1
            return EV_BREAKAWAY_POS, x
        D.mode = -1
        return EV_BREAKAWAY_NEG, x
    if which == 0:
        x = with_motion(x, x[Y], 0.0)
        new = mode_at_rest(applied_force(x, P), fs_pos, fs_neg, stop)
        D.mode = new
        if new == 0:
            return EV_STICK, x
        if new != mode:
            return EV_REVERSAL, x
        return (EV_BREAKAWAY_POS if new > 0 else EV_BREAKAWAY_NEG), x
    # end stop reached in direction `mode`
    kind, rebound, x = impact(x, mode, P)
    if rebound != 0.0:
        D.mode = -mode
        D.stop = 0
        return kind, x
    new = mode_at_rest(applied_force(x, P), fs_pos, fs_neg, mode)
    D.mode = new
    # resting against the stop, or already pushed away from it (e.g. by the air cushion)
    D.stop = mode if new == 0 else 0
    return kind, x


@kernel
def mech_event(which, x, mode, stop, P):
    """Event function ``which`` of the current mode (:func:`band_event`, this law's
    constant band)."""
    return band_event(which, x, mode, stop, P, P.fs_pos, P.fs_neg)


@kernel
def mech_transition(which, x, D, P):
    """Apply the event ``which`` of the current mode (:func:`band_transition`, this
    law's constant band): (its kind, the state after it)."""
    return band_transition(which, x, D, P, P.fs_pos, P.fs_neg)


def _pack(bench) -> dict:
    fr = bench.friction
    return {"fs_pos": fr.static_force_pos, "fs_neg": fr.static_force_neg,
            "fc_pos": fr.coulomb_force_pos, "fc_neg": fr.coulomb_force_neg,
            "stribeck": fr.stribeck_constant}


TRUE_STICK = register(PlugIn(
    role="friction", name="stick", module=__name__,
    kernels={k: k for k in ROLES["friction"]},
    slots=(Slot("fs_pos", "N", "F_s+, breakaway towards y > 0"),
           Slot("fs_neg", "N", "F_s- magnitude, breakaway towards y < 0"),
           Slot("fc_pos", "N", "F_c+, sliding with v > 0"),
           Slot("fc_neg", "N", "F_c- magnitude, sliding with v < 0"),
           Slot("stribeck", "s/m", "c in exp(-c |v|)")),
    pack=_pack,
    doc="true stick (v = 0 exactly) with Tustin/Stribeck sliding friction"))
