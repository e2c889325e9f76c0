"""LuGre friction (Canudas de Wit, Olsson, Astrom, Lischinsky 1995): the smooth model.

The contact is a bristle of deflection z [m] (the state's slot z)::

    dz/dt = v - sigma0 |v| z / g(v)
    F_f   = sigma0 z + sigma1 dz/dt + sigma2 v
    g(v)  = F_c + (F_s - F_c) exp(-c |v|)      (the side of sgn v: F_s+, F_c+ for v >= 0)

At constant velocity z settles to sgn(v) g(v) / sigma0, and the friction force to
sgn(v) g(v) + sigma2 v: the stick model's Stribeck curve (plus sigma2 v, default 0,
since the load's viscous coefficient b already acts). Below F_s the bristle deflects
by about F_a / sigma0 and the carriage creeps: there is no true stick, v is never
exactly 0 (MODEL.md section 2.6).

So that the Result and the metrics can speak of rest and slip, the plug-in classifies
the motion (it does not switch the dynamics): mode 0 "at rest" while |v| <= rest_speed,
+-1 "sliding" above it; a rise above rest_speed is recorded as a breakaway, the return
below it as a stick. Against an end stop (mode +-2) the carriage is held while the
applied force pushes into the stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.params import _q, _Section
from pneumadrive.plugins import ROLES, PlugIn, register
from pneumadrive.plant.mechanics import applied_force, end_stop_margin, impact, with_motion
from pneumadrive.plant.state import EV_BREAKAWAY_NEG, EV_BREAKAWAY_POS, EV_STICK, V, Y, Z


@dataclass(frozen=True)
class LuGreParams(_Section):
    """LuGre's own parameters; F_s, F_c and the Stribeck constant are the friction
    section's (the Stribeck velocity is v_s = 1 / stribeck_constant)."""

    section: ClassVar[str] = "friction"
    bristle_stiffness: float = _q("N/m", 0.0, 1e10, lo_open=True, doc="sigma0",
                                  default=1e6)
    bristle_damping: float = _q("N s/m", 0.0, 1e7, doc="sigma1", default=4000.0)
    bristle_viscous: float = _q("N s/m", 0.0, 1e6, doc="sigma2 (on top of the load's b)",
                                default=0.0)
    rest_speed: float = _q("m/s", 0.0, 1.0, lo_open=True,
                           doc="|v| below which the carriage is said to be at rest",
                           default=1e-3)


@kernel
def stribeck_level(v, P):
    """g(v) [N]: the sliding friction's magnitude at speed |v| on the side of sgn v."""
    if v >= 0.0:
        return P.fc_pos + (P.fs_pos - P.fc_pos) * math.exp(-P.stribeck * v)
    return P.fc_neg + (P.fs_neg - P.fc_neg) * math.exp(P.stribeck * v)


@kernel
def bristle_rate(v, z, P):
    """dz/dt = v - sigma0 |v| z / g(v) [m/s]."""
    return v - P.sigma0 * abs(v) * z / stribeck_level(v, P)


@kernel
def lugre_force(v, z, P):
    """F_f = sigma0 z + sigma1 dz/dt + sigma2 v [N]."""
    return P.sigma0 * z + P.sigma1 * bristle_rate(v, z, P) + P.sigma2 * v


# --- the friction plug-in's kernels -----------------------------------------------------

@kernel
def mech_force(x, mode, f_a, P):
    """The net force [N] on the carriage; 0 while it is held against an end stop."""
    if mode == 2 or mode == -2:
        return 0.0
    v = x[V]
    return f_a - P.viscous * v - lugre_force(v, x[Z], P)


@kernel
def mech_z_rate(x, mode, P):
    """dz/dt of the bristle (frozen against an end stop, where v = 0)."""
    if mode == 2 or mode == -2:
        return 0.0
    return bristle_rate(x[V], x[Z], P)


@kernel
def mech_friction(x, mode, P):
    """The friction force [N]."""
    if mode == 2 or mode == -2:
        return P.sigma0 * x[Z]
    return lugre_force(x[V], x[Z], P)


@kernel
def mech_mode_at_rest(f_a, x, P, stop):
    """At rest: held against the end stop ``stop`` if f_a pushes into it, else mode 0."""
    if stop != 0 and stop * f_a > 0.0:
        return 2 * stop
    return 0


@kernel
def mech_event(which, x, mode, stop, P):
    """Event ``which`` (0 or 1) of the current mode; an event is a sign change to < 0.

    At rest: 0 is rest_speed - |v| (it starts sliding), 1 the nearer end stop's margin.
    Sliding in direction s: 0 is s v - rest_speed (it comes to rest), 1 l/2 - s y.
    Held against the stop s: 0 is s F_a (the force no longer pushes into it).
    """
    if mode == 0:
        if which == 0:
            return P.rest_speed - abs(x[V])
        return min(end_stop_margin(x, 1, P), end_stop_margin(x, -1, P))
    if mode == 1 or mode == -1:
        if which == 0:
            return mode * x[V] - P.rest_speed
        return end_stop_margin(x, mode, P)
    if which == 0:
        return (mode // 2) * applied_force(x, P)
    return math.inf


@kernel
def _at_stop(x, direction, D, P):
    """The carriage reaches the end stop in ``direction``: rebound, or held, or at rest."""
    kind, rebound, x = impact(x, direction, P)
    if rebound != 0.0:
        D.stop = 0
        D.mode = -direction if abs(rebound) > P.rest_speed else 0
        return kind, x
    D.mode = mech_mode_at_rest(applied_force(x, P), x, P, direction)
    D.stop = direction if D.mode != 0 else 0
    return kind, x


@kernel
def mech_transition(which, x, D, P):
    """Apply the event ``which`` of the current mode: (its kind, the state after it)."""
    mode = D.mode
    if mode == 0:
        if which == 0:
            D.mode = 1 if x[V] > 0.0 else -1
            return (EV_BREAKAWAY_POS if D.mode > 0 else EV_BREAKAWAY_NEG), x
        return _at_stop(x, 1 if x[Y] > 0.0 else -1, D, P)
    if mode == 1 or mode == -1:
        if which == 0:
            D.mode = 0
            return EV_STICK, x
        return _at_stop(x, mode, D, P)
    # leaving the end stop that held the carriage
    direction = mode // 2
    D.mode = 0
    D.stop = 0
    return (EV_BREAKAWAY_NEG if direction > 0 else EV_BREAKAWAY_POS), with_motion(x, x[Y], 0.0)


def _pack(bench) -> dict:
    fr = bench.friction
    o = fr.options
    return {"fs_pos": fr.static_force_pos, "fs_neg": fr.static_force_neg,
            "fc_pos": fr.coulomb_force_pos, "fc_neg": fr.coulomb_force_neg,
            "stribeck": fr.stribeck_constant, "sigma0": o.bristle_stiffness,
            "sigma1": o.bristle_damping, "sigma2": o.bristle_viscous,
            "rest_speed": o.rest_speed}


LUGRE = register(PlugIn(
    role="friction", name="lugre", module=__name__,
    kernels={k: k for k in ROLES["friction"]},
    slots=(Slot("fs_pos", "N", "F_s+"), Slot("fs_neg", "N", "F_s- magnitude"),
           Slot("fc_pos", "N", "F_c+"), Slot("fc_neg", "N", "F_c- magnitude"),
           Slot("stribeck", "s/m", "c in exp(-c |v|), 1 / v_s"),
           Slot("sigma0", "N/m", "bristle stiffness"), Slot("sigma1", "N s/m", "bristle damping"),
           Slot("sigma2", "N s/m", "LuGre's viscous term"),
           Slot("rest_speed", "m/s", "|v| below which the carriage is said to be at rest")),
    pack=_pack,
    doc="LuGre: a bristle state, smooth, no true stick",
    extra={"params": LuGreParams, "internal_state": True}))
