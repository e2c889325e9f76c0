"""The guard: a supervisor layer that checks the measurements' plausibility at every
sample and, at the first implausible one, latches the valves in a safe state.

Checks (each names its reason in the metrics):

- **out of range**: the position beyond the stroke by more than ``position_margin``,
  the velocity at or above ``velocity_limit``, a pressure outside
  [``pressure_low``, ``pressure_high``] (a chamber cannot leave it: a dropped-out
  pressure sensor reads 0 Pa);
- **frozen**: the position reading unchanged for ``frozen_time`` while the force from the
  measured pressures is outside the stiction band widened by ``force_margin`` (the
  carriage must move) away from the end stops; a pressure reading unchanged for
  ``frozen_time`` while its valve is open by more than a fifth and the reading is more than
  10 % of (P_S - P_E) away from the pressure the valve drives it to;
- **inconsistent position and velocity**: over two consecutive windows of ``window``,
  the change of the position reading and the (trapezoidal) integral of the velocity
  reading differ by more than ``tolerance``, with the same sign both times (a one-sample
  spike gives a mismatch and its opposite, and is let through);
- **following error**: the measured position more than ``following_error`` from the
  desired one (0 turns it off): what a drive's following-error monitor does, and the one
  check that sees a fault of the plant (supply, valve, load) rather than of a sensor.

The safe state: ``hold`` (both spools centred: the chambers nearly sealed, the carriage
stopped by its air springs; the default), ``exhaust`` (both spools to exhaust: no force
from the air, if the spools obey) or ``dump`` (``exhaust``, and the supply line vented by
a dump valve upstream of both servovalves, the safety circuit that ISO 4414 asks of a
pneumatic machine: a seized spool open to supply then vents its chamber through the
dumped line; the line's volume and the dump valve's own flow limit are not modelled, the
line is at P_E from the trip on). With ``clamp``, a rod clamp (the mechanical brake of
a pneumatic positioning axis) also engages ``clamp_delay`` after the trip: its holding
force ``clamp_force`` adds to the friction's static and sliding forces in both
directions, so a moving carriage brakes and, once stopped, stays held unless the air
pushes beyond friction and clamp together. The guard latches: a real drive needs an
operator to reset it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Record, Slot
from pneumadrive.params import _q, _Section

#: reason codes (GUARD_MEMORY.reason) -> the metrics' words
GUARD_REASONS = {
    1: "position out of range", 2: "velocity out of range", 3: "pressure_p out of range",
    4: "pressure_n out of range", 5: "position frozen under a breakaway force",
    6: "pressure_p frozen under an open valve", 7: "pressure_n frozen under an open valve",
    8: "position and velocity inconsistent", 9: "following error beyond the limit",
}
SAFE_STATES = ("hold", "exhaust", "dump")
#: GUARD.safe of the dump valve's safe state (the loop vents the plant's supply line)
SAFE_DUMP = SAFE_STATES.index("dump")
#: ctrl_mode recorded while the guard holds the safe state
GUARD_MODE = -1.0


@dataclass(frozen=True)
class Guard(_Section):
    """The guard's settings (a scenario's ``[guard]`` table); off unless ``enabled``."""

    section: ClassVar[str] = "guard"
    enabled: bool = False
    safe_state: str = "hold"
    position_margin: float = _q("m", 0.0, 1.0, default=2e-3)
    velocity_limit: float = _q("m/s", 0.0, 100.0, lo_open=True, default=0.95)
    pressure_low: float = _q("Pa", 0.0, 1e8, default=3e4)
    pressure_high: float = _q("Pa", 0.0, 1e8, lo_open=True, default=1e7)
    frozen_time: float = _q("s", 0.0, 10.0, lo_open=True, default=0.1)
    force_margin: float = _q("N", 0.0, 1e5, default=30.0)
    window: float = _q("s", 0.0, 10.0, lo_open=True, default=0.05)
    tolerance: float = _q("m", 0.0, 1.0, lo_open=True, default=2e-3)
    following_error: float = _q("m", 0.0, 1.0, default=0.02)
    clamp: bool = False
    clamp_force: float = _q("N", 0.0, 1e6, lo_open=True, default=3000.0)
    clamp_delay: float = _q("s", 0.0, 1.0, default=0.02)

    def _check(self) -> None:
        if not isinstance(self.enabled, bool):
            raise ParameterError(f"guard.enabled = {self.enabled!r}: expected true or false")
        if not isinstance(self.clamp, bool):
            raise ParameterError(f"guard.clamp = {self.clamp!r}: expected true or false")
        if self.safe_state not in SAFE_STATES:
            raise ParameterError(f"guard.safe_state = {self.safe_state!r}: must be one of "
                                 f"{', '.join(SAFE_STATES)}")
        if not self.pressure_high > self.pressure_low:
            raise ParameterError(f"guard.pressure_high = {self.pressure_high:g} Pa: must be > "
                                 f"guard.pressure_low = {self.pressure_low:g} Pa")


GUARD = Record("guard", (
    Slot("enabled", "1", "the guard checks", kind="?"),
    Slot("safe", "1", "0 hold (spools centred), 1 exhaust, 2 dump (exhaust, supply vented)",
         kind="i8"),
    Slot("y_low", "m", "lowest plausible position reading"),
    Slot("y_high", "m", "highest plausible position reading"),
    Slot("end_zone", "m", "a reading this close to an end is at the stop"),
    Slot("half_stroke", "m", "l / 2"),
    Slot("v_limit", "m/s", "velocity limit"),
    Slot("p_low", "Pa", "lowest plausible pressure"),
    Slot("p_high", "Pa", "highest plausible pressure"),
    Slot("frozen", "1", "samples a reading may stay unchanged under a demand", kind="i8"),
    Slot("f_low", "N", "the stiction band's low edge minus the margin"),
    Slot("f_high", "N", "its high edge plus the margin"),
    Slot("area_p", "m^2", "S_P"),
    Slot("area_n", "m^2", "S_N"),
    Slot("f_ext", "N", "F_ext (nominal)"),
    Slot("u_open", "V", "a valve open by more than a fifth"),
    Slot("u_max", "V", "command limit"),
    Slot("p_supply", "Pa", "P_S (nominal)"),
    Slot("p_exhaust", "Pa", "P_E"),
    Slot("p_near", "Pa", "10 % of P_S - P_E"),
    Slot("window", "1", "samples of a consistency window", kind="i8"),
    Slot("tolerance", "m", "allowed mismatch over a window"),
    Slot("following", "m", "following-error limit (0: off)"),
    Slot("sample_time", "s", "Ts"),
    Slot("clamp_force", "N", "the rod clamp's holding force (0: no clamp)"),
    Slot("clamp_samples", "1", "samples from the trip to the clamp's engagement", kind="i8"),
))
GUARD_MEMORY = Record("guard memory", (
    Slot("tripped", "1", "the safe state is latched", kind="?"),
    Slot("k_trip", "1", "the sample it tripped at", kind="i8"),
    Slot("reason", "1", "GUARD_REASONS' code", kind="i8"),
    Slot("started", "1", "a sample has been checked", kind="?"),
    Slot("y_last", "m", "last position reading"),
    Slot("pp_last", "Pa", "last pressure P reading"),
    Slot("pn_last", "Pa", "last pressure N reading"),
    Slot("n_y", "1", "samples the position reading stayed under a breakaway force", kind="i8"),
    Slot("n_pp", "1", "samples pressure P stayed under an open valve", kind="i8"),
    Slot("n_pn", "1", "samples pressure N stayed under an open valve", kind="i8"),
    Slot("y0", "m", "position reading at the window's start"),
    Slot("v0", "m/s", "velocity reading at the window's start"),
    Slot("v_sum", "m", "integral of the velocity reading over the window"),
    Slot("n_window", "1", "samples in the window so far", kind="i8"),
    Slot("last_mismatch", "m", "the last window's mismatch beyond the tolerance, or 0"),
    Slot("clamped", "1", "the rod clamp is engaged", kind="?"),
))


def pack_guard(guard: Guard | None, bench, sample_time: float):
    """(the guard as the kernels read it, its memory)."""
    g = guard or Guard()
    c, fr, su = bench.cylinder, bench.friction, bench.supply
    rec = GUARD.pack(
        enabled=g.enabled, safe=SAFE_STATES.index(g.safe_state),
        y_low=-c.stroke / 2 - g.position_margin, y_high=c.stroke / 2 + g.position_margin,
        end_zone=1e-3, half_stroke=c.stroke / 2, v_limit=g.velocity_limit,
        p_low=g.pressure_low, p_high=g.pressure_high,
        frozen=max(1, int(round(g.frozen_time / sample_time))),
        f_low=-fr.static_force_neg - g.force_margin, f_high=fr.static_force_pos + g.force_margin,
        area_p=c.area_p, area_n=c.area_n, f_ext=bench.external_force,
        u_open=0.2 * bench.valve.command_limit, u_max=bench.valve.command_limit,
        p_supply=su.supply_pressure, p_exhaust=su.exhaust_pressure,
        p_near=0.1 * (su.supply_pressure - su.exhaust_pressure),
        window=max(2, int(round(g.window / sample_time))), tolerance=g.tolerance,
        following=g.following_error,
        sample_time=sample_time,
        clamp_force=g.clamp_force if g.clamp else 0.0,
        clamp_samples=int(round(g.clamp_delay / sample_time)))
    return rec, GUARD_MEMORY.zeros()


@kernel
def _frozen_pressure(p, p_last, u, G, count):
    """The count of samples a pressure reading stayed put while its valve drives it."""
    if p != p_last or abs(u) <= G.u_open:
        return 0
    target = G.p_supply if u > 0.0 else G.p_exhaust
    if abs(p - target) <= G.p_near:
        return 0
    return count + 1


@kernel
def _check(G, M, y, v, p_p, p_n, u_p, u_n, y_d):
    """The first implausibility of this sample's readings (GUARD_REASONS' code), or 0."""
    if not G.y_low <= y <= G.y_high:
        return 1
    if not abs(v) < G.v_limit:
        return 2
    if not G.p_low <= p_p <= G.p_high:
        return 3
    if not G.p_low <= p_n <= G.p_high:
        return 4
    if G.following > 0.0 and not abs(y - y_d) <= G.following:
        return 9
    if not M.started:
        M.started = True
        M.y_last, M.pp_last, M.pn_last = y, p_p, p_n
        M.y0, M.v0, M.v_sum, M.n_window = y, v, 0.0, 0
        return 0
    force = G.area_p * p_p - G.area_n * p_n - G.f_ext
    pushed = force > G.f_high or force < G.f_low
    at_end = abs(y) > G.half_stroke - G.end_zone
    if y == M.y_last and pushed and not at_end:
        M.n_y += 1
    else:
        M.n_y = 0
    M.n_pp = _frozen_pressure(p_p, M.pp_last, u_p, G, M.n_pp)
    M.n_pn = _frozen_pressure(p_n, M.pn_last, u_n, G, M.n_pn)
    M.y_last, M.pp_last, M.pn_last = y, p_p, p_n
    if M.n_y >= G.frozen:
        return 5
    if M.n_pp >= G.frozen:
        return 6
    if M.n_pn >= G.frozen:
        return 7
    # the window: y(end) - y(start) against the trapezoidal integral of the velocity
    M.v_sum += G.sample_time * v
    M.n_window += 1
    if M.n_window >= G.window:
        travel = M.v_sum - 0.5 * G.sample_time * (v - M.v0)
        mismatch = (y - M.y0) - travel
        M.y0, M.v0, M.v_sum, M.n_window = y, v, 0.0, 0
        if not abs(mismatch) <= G.tolerance:
            if M.last_mismatch * mismatch > 0.0 or not math.isfinite(mismatch):
                return 8
            M.last_mismatch = mismatch
        else:
            M.last_mismatch = 0.0
    return 0


@kernel
def guard_step(G, M, k, y, v, p_p, p_n, u_p, u_n, y_d):
    """The commands after the guard at sample k (y_d the desired position): the law's,
    or the safe state once an implausible reading has been seen (latched; M records when
    and why)."""
    if not G.enabled:
        return u_p, u_n
    if not M.tripped:
        reason = _check(G, M, y, v, p_p, p_n, u_p, u_n, y_d)
        if reason != 0:
            M.tripped = True
            M.k_trip = k
            M.reason = reason
    if M.tripped:
        if G.safe == 0:
            return 0.0, 0.0
        return -G.u_max, -G.u_max
    return u_p, u_n


@kernel
def safe_plant(G, M, P, k):
    """What the tripped guard does beyond the valves' commands, on the plant's record P at
    sample k: the dump valve vents the supply line; the rod clamp, once engaged, adds its
    holding force to the friction's static and sliding forces (once): the slots fs_pos,
    fs_neg, fc_pos, fc_neg that every friction plug-in declares (true stick, LuGre)."""
    if G.safe == SAFE_DUMP:
        P.p_supply = G.p_exhaust
    if G.clamp_force > 0.0 and not M.clamped and k >= M.k_trip + G.clamp_samples:
        M.clamped = True
        P.fs_pos += G.clamp_force
        P.fs_neg += G.clamp_force
        P.fc_pos += G.clamp_force
        P.fc_neg += G.clamp_force


def trip_report(memory, sample_time: float, guard=None) -> dict | None:
    """What the guard did, for the metrics: None (it never tripped) or its time and
    reason, and when its rod clamp engaged (``guard``: its packed record)."""
    if not bool(memory["tripped"]):
        return None
    out = {"time_s": round(float(memory["k_trip"]) * sample_time, 9),
           "reason": GUARD_REASONS[int(memory["reason"])]}
    if bool(memory["clamped"]) and guard is not None:
        out["clamp_s"] = round(float(memory["k_trip"] + guard["clamp_samples"]) * sample_time,
                               9)
    return out

