"""Seal friction: true stick with a band and a Stribeck curve that grow with the chambers'
pressures (``friction.model = "seal"``; docs/MODEL.md section 2.8).

A seal's lips are pressed on the bore by their preload and by the pressure of the chamber
each lip faces; dry friction is a coefficient times that normal force. The static and
Coulomb forces are therefore affine in the chambers' gauge pressures, by direction::

    F_s+ = F_s0+ + k_sP+ (p_P - P_atm) + k_sN+ (p_N - P_atm)      (and F_s-, F_c+, F_c-)

with F_s0+ ... the friction section's ``static_force_pos`` ... (the forces at
atmospheric pressure in both chambers) and the gains this plug-in's own parameters
(:class:`SealParams`, [N/Pa], default 0: the stick law). A force is kept at 0 or above,
and a Coulomb force at or below its side's static force. Everything else is
:mod:`~pneumadrive.plant.friction.stick`'s true stick: the velocity is exactly zero while
the applied force stays inside the band of the current pressures; the band's edges are
event functions of the state, smooth in the pressures, located inside a step.

``pneumadrive.fit_friction_tests`` fits the gains to friction tests of a real seal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.layout import Slot
from pneumadrive.params import _q, _Section
from pneumadrive.plant.friction.stick import (band_event, band_transition, mode_at_rest,
                                             resting_friction, sliding_friction)
from pneumadrive.plant.mechanics import applied_force
from pneumadrive.plant.state import PN, PP, V
from pneumadrive.plugins import ROLES, PlugIn, register


@dataclass(frozen=True)
class SealParams(_Section):
    """How the seal's forces grow with each chamber's gauge pressure [N/Pa]; the forces at
    atmospheric pressure and the Stribeck constant are the friction section's."""

    section: ClassVar[str] = "friction"
    static_gain_pos_p: float = _q("N/Pa", -1.0, 1.0, doc="dF_s+/d(p_P - P_atm)", default=0.0)
    static_gain_pos_n: float = _q("N/Pa", -1.0, 1.0, doc="dF_s+/d(p_N - P_atm)", default=0.0)
    static_gain_neg_p: float = _q("N/Pa", -1.0, 1.0, doc="dF_s-/d(p_P - P_atm)", default=0.0)
    static_gain_neg_n: float = _q("N/Pa", -1.0, 1.0, doc="dF_s-/d(p_N - P_atm)", default=0.0)
    coulomb_gain_pos_p: float = _q("N/Pa", -1.0, 1.0, doc="dF_c+/d(p_P - P_atm)", default=0.0)
    coulomb_gain_pos_n: float = _q("N/Pa", -1.0, 1.0, doc="dF_c+/d(p_N - P_atm)", default=0.0)
    coulomb_gain_neg_p: float = _q("N/Pa", -1.0, 1.0, doc="dF_c-/d(p_P - P_atm)", default=0.0)
    coulomb_gain_neg_n: float = _q("N/Pa", -1.0, 1.0, doc="dF_c-/d(p_N - P_atm)", default=0.0)


@kernel
def band(x, P):
    """(F_s+, F_s-, F_c+, F_c-) [N, magnitudes] at the pressures of state x."""
    gp = x[PP] - P.p_atm
    gn = x[PN] - P.p_atm
    fs_pos = max(P.fs_pos + P.ks_pos_p * gp + P.ks_pos_n * gn, 0.0)
    fs_neg = max(P.fs_neg + P.ks_neg_p * gp + P.ks_neg_n * gn, 0.0)
    fc_pos = min(max(P.fc_pos + P.kc_pos_p * gp + P.kc_pos_n * gn, 0.0), fs_pos)
    fc_neg = min(max(P.fc_neg + P.kc_neg_p * gp + P.kc_neg_n * gn, 0.0), fs_neg)
    return fs_pos, fs_neg, fc_pos, fc_neg


@kernel
def _sliding(x, mode, P):
    fs_pos, fs_neg, fc_pos, fc_neg = band(x, P)
    return sliding_friction(x[V], mode, fs_pos, fs_neg, fc_pos, fc_neg, P.stribeck)


# --- the friction plug-in's kernels -----------------------------------------------------

@kernel
def mech_force(x, mode, f_a, P):
    """The net force [N] on the carriage under the applied force f_a: 0 while stuck."""
    if mode == 0:
        return 0.0
    return f_a - P.viscous * x[V] - _sliding(x, mode, P)


@kernel
def mech_z_rate(x, mode, P):
    """dz/dt: seal friction has no internal state."""
    return 0.0


@kernel
def mech_friction(x, mode, P):
    """The dry friction force [N] in the current mode."""
    if mode == 0:
        fs_pos, fs_neg, _, _ = band(x, P)
        return resting_friction(applied_force(x, P), fs_pos, fs_neg)
    return _sliding(x, mode, P)


@kernel
def mech_mode_at_rest(f_a, x, P, stop):
    """The mode of the carriage at rest in state x under f_a [N], against end stop
    ``stop``: the band of x's pressures."""
    fs_pos, fs_neg, _, _ = band(x, P)
    return mode_at_rest(f_a, fs_pos, fs_neg, stop)


@kernel
def mech_event(which, x, mode, stop, P):
    """Event function ``which`` of the current mode: the stick law's, with the band of
    x's pressures (a sign change to < 0 is the event)."""
    fs_pos, fs_neg, _, _ = band(x, P)
    return band_event(which, x, mode, stop, P, fs_pos, fs_neg)


@kernel
def mech_transition(which, x, D, P):
    """Apply the event ``which`` of the current mode: the stick law's transitions, with
    the band of x's pressures (a stop and an impact leave them as they are)."""
    fs_pos, fs_neg, _, _ = band(x, P)
    return band_transition(which, x, D, P, fs_pos, fs_neg)


_SLOTS = {"ks_pos_p": "static_gain_pos_p", "ks_pos_n": "static_gain_pos_n",
          "ks_neg_p": "static_gain_neg_p", "ks_neg_n": "static_gain_neg_n",
          "kc_pos_p": "coulomb_gain_pos_p", "kc_pos_n": "coulomb_gain_pos_n",
          "kc_neg_p": "coulomb_gain_neg_p", "kc_neg_n": "coulomb_gain_neg_n"}


def _pack(bench) -> dict:
    fr = bench.friction
    o = fr.options
    return {"fs_pos": fr.static_force_pos, "fs_neg": fr.static_force_neg,
            "fc_pos": fr.coulomb_force_pos, "fc_neg": fr.coulomb_force_neg,
            "stribeck": fr.stribeck_constant, "p_atm": bench.supply.atmospheric_pressure,
            **{slot: getattr(o, name) for slot, name in _SLOTS.items()}}


SEAL = register(PlugIn(
    role="friction", name="seal", module=__name__,
    kernels={k: k for k in ROLES["friction"]},
    slots=(Slot("fs_pos", "N", "F_s0+, breakaway towards y > 0 at atmospheric pressure"),
           Slot("fs_neg", "N", "F_s0- magnitude"),
           Slot("fc_pos", "N", "F_c0+, sliding with v > 0 at atmospheric pressure"),
           Slot("fc_neg", "N", "F_c0- magnitude"),
           Slot("stribeck", "s/m", "c in exp(-c |v|)"),
           Slot("p_atm", "Pa", "P_atm, the gauge pressures' zero"),
           *(Slot(slot, "N/Pa", f"friction.{name}") for slot, name in _SLOTS.items())),
    pack=_pack,
    doc="true stick with static and Coulomb forces growing with the chambers' pressures",
    extra={"params": SealParams}))
