"""Dry friction with true stick (Eq. 3, 4, 13), shared by the drive and the friction rig.

Friction is a hybrid model. While sliding in direction ``s`` (+1 or -1) the dry friction
force is ``s (F_c + (F_s - F_c) exp(-c |v|))`` with the side's F_s, F_c. While stuck the
velocity is exactly zero and the friction force equals the applied force, as long as it
stays inside the stiction band ``-F_s- <= F_a <= F_s+`` (Eq. 13). The integrators locate
the instants where the band is left (breakaway) or where the velocity reaches zero
(stick, or reversal if the applied force is outside the band), inside a step.
"""

from __future__ import annotations

import math

from .._compile import kernel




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
