"""The electropneumatic drive (PHYSICS.md section 2): rates, events, and its integrator.

The plant is integrated by the classical fourth-order Runge-Kutta scheme with a fixed
step aligned on the controller's samples (``sample_time / substeps``). Friction and
end-stop events are located inside a step by regula falsi (Illinois) on the step
fraction, redoing the Runge-Kutta step from the step's start, so that each event time is
as accurate as the scheme; the step then goes on from the event to the step's end.
Everything here is compiled with numba (``cache=True``).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .._compile import kernel
from ..params import Bench
from .flow import FlowMap, flow_law, pack_table, valve_flow
from .friction import mode_at_rest, resting_friction, sliding_friction
from .layout import (A11, A12, A13, AREA_N, AREA_P, B_CR, C_LEAK, C_MAX, EVENT_BUFFER_FULL,
                     EV_BREAKAWAY_NEG, EV_BREAKAWAY_POS, EV_IMPACT_NEG, EV_IMPACT_POS,
                     EV_REVERSAL, EV_STICK, FC_NEG, FC_POS, FLOW_TABLE, FS_NEG, FS_POS,
                     F_EXT, GAS_R, HALF_STROKE, INV_MASS, INV_SPAN, INV_U_MAX, KAPPA,
                     LAM_SLOPE, MASS, NP, OK, PN, PP, P_EXHAUST, P_SUPPLY, RESTITUTION,
                     RHO_0, ROOT_REF_N, ROOT_REF_P, ROOT_SUPPLY, R_EDGE, STRIBECK, TH_N,
                     TH_P, TOO_MANY_EVENTS, T_EXP, T_REF_N, T_REF_P, U_MAX, V, VDEAD_N,
                     VDEAD_P, VISCOUS, Y)

# The event location stops when the bracket on the event time is this narrow [s].
EVENT_TIME_TOL = 1e-13
MAX_EVENTS_PER_STEP = 200
# A rebound slower than this [m/s] ends as a lasting contact: no Zeno bouncing.
MIN_REBOUND_SPEED = 1e-3


def pack(bench: Bench, t_p0: float, t_n0: float) -> np.ndarray:
    """Pack the bench and the chambers' initial temperatures [K] into the kernel's vector.

    The chamber temperatures follow the corrected polytropic law
    ``T_X = T_X0 (p_X / p_X0)^((k - 1) / k)`` from the initial state (p_X0, T_X0), as
    T_X0 theta_X^2 with theta_X integrated from 1 (layout.TH_X).
    """
    c, fr, va, fl, su = bench.cylinder, bench.friction, bench.valve, bench.flow, bench.supply
    P = np.zeros(NP)
    P[MASS] = bench.load.mass
    P[AREA_P], P[AREA_N] = c.area_p, c.area_n
    P[VDEAD_P], P[VDEAD_N] = c.dead_volume_p, c.dead_volume_n
    P[HALF_STROKE] = c.stroke / 2.0
    P[VISCOUS] = bench.load.viscous_friction
    P[F_EXT] = bench.external_force
    P[FS_POS], P[FS_NEG] = fr.static_force_pos, fr.static_force_neg
    P[FC_POS], P[FC_NEG] = fr.coulomb_force_pos, fr.coulomb_force_neg
    P[STRIBECK] = fr.stribeck_constant
    P[RESTITUTION] = bench.end_stops.restitution
    P[KAPPA] = bench.air.polytropic_index
    P[GAS_R] = bench.air.gas_constant
    P[P_SUPPLY], P[P_EXHAUST] = su.supply_pressure, su.exhaust_pressure
    P[A11], P[A12], P[A13] = va.coefficients()
    P[U_MAX] = va.command_limit
    P[C_MAX] = fl.max_conductance
    P[C_LEAK] = fl.leak_fraction * fl.max_conductance
    P[B_CR] = fl.critical_ratio
    P[RHO_0] = fl.reference_density
    P[FLOW_TABLE] = 0.0
    P[T_REF_P], P[T_REF_N] = t_p0, t_n0
    P[T_EXP] = (bench.air.polytropic_index - 1.0) / bench.air.polytropic_index
    # sqrt(T_0 / T) factors of the flow: supply air, and each chamber at its reference
    P[ROOT_SUPPLY] = math.sqrt(fl.reference_temperature / su.supply_temperature)
    P[ROOT_REF_P] = math.sqrt(fl.reference_temperature / t_p0)
    P[ROOT_REF_N] = math.sqrt(fl.reference_temperature / t_n0)
    # constants of the hot path, so that it multiplies instead of dividing
    _, P[INV_SPAN], P[R_EDGE], P[LAM_SLOPE] = flow_law(fl.critical_ratio, fl.laminar_ratio)
    P[INV_U_MAX] = 1.0 / va.command_limit
    P[INV_MASS] = 1.0 / bench.load.mass
    path = bench.map_path()
    if path is None:
        return P
    # a measured map goes at the vector's tail, where the flow stage finds it
    m = FlowMap.from_csv(path)
    P[FLOW_TABLE] = NP
    return np.concatenate([P, pack_table(m.u, m.p, m.q)])


@kernel
def chamber_volumes(y, P):
    """V_P(y), V_N(y) [m^3] (Eq. 2)."""
    return (P[VDEAD_P] + P[AREA_P] * (P[HALF_STROKE] + y),
            P[VDEAD_N] + P[AREA_N] * (P[HALF_STROKE] - y))


@kernel
def chamber_temperatures(x, P):
    """T_P, T_N [K] of the polytropic law T^k p^(1-k) = const (PHYSICS.md section 2):
    T_X = T_X0 theta_X^2 with theta_X = (p_X / p_X0)^((k - 1) / (2 k)) (layout.TH_X)."""
    return P[T_REF_P] * x[TH_P] * x[TH_P], P[T_REF_N] * x[TH_N] * x[TH_N]


@kernel
def applied_force(x, P):
    """F_a = S_P p_P - S_N p_N - F_ext [N]: the force that friction must hold (Eq. 11)."""
    return P[AREA_P] * x[PP] - P[AREA_N] * x[PN] - P[F_EXT]


@kernel
def dry_friction(x, mode, P):
    """The dry friction force [N] in the current mode."""
    if mode == 0:
        return resting_friction(applied_force(x, P), P[FS_POS], P[FS_NEG])
    return sliding_friction(x[V], mode, P[FS_POS], P[FS_NEG], P[FC_POS], P[FC_NEG], P[STRIBECK])


# The state travels through the kernels as a tuple of NX floats: numba keeps it in
# registers, which makes a Runge-Kutta step about 1.6 times faster than with arrays.

@kernel
def rates(x, mode, u_p, u_n, P):
    """dx/dt of the drive (a tuple like x) with commands (u_p, u_n) [V] already saturated
    (Eq. 1, 2)."""
    y, v, p_p, p_n, xp, xp1, xp2, xn, xn1, xn2, th_p, th_n = x
    vol_p, vol_n = chamber_volumes(y, P)
    # the chambers' air: T = T0 theta^2, and the flow's sqrt(T_ref / T) = root0 / theta
    t_p = P[T_REF_P] * th_p * th_p
    t_n = P[T_REF_N] * th_n * th_n
    q_p = valve_flow(xp, p_p, P[ROOT_REF_P] / th_p, P)
    q_n = valve_flow(xn, p_n, P[ROOT_REF_N] / th_n, P)
    dp_p = P[KAPPA] / vol_p * (P[GAS_R] * t_p * q_p - P[AREA_P] * p_p * v)
    dp_n = P[KAPPA] / vol_n * (P[GAS_R] * t_n * q_n + P[AREA_N] * p_n * v)
    # d theta / dt = (k - 1) / (2 k) theta (dp / dt) / p
    dth_p = 0.5 * P[T_EXP] * th_p * dp_p / p_p
    dth_n = 0.5 * P[T_EXP] * th_n * dp_n / p_n
    if mode == 0:
        dy = 0.0
        dv = 0.0
    else:
        f_a = P[AREA_P] * p_p - P[AREA_N] * p_n - P[F_EXT]
        f_f = sliding_friction(v, mode, P[FS_POS], P[FS_NEG], P[FC_POS], P[FC_NEG], P[STRIBECK])
        dy = v
        dv = (f_a - P[VISCOUS] * v - f_f) * P[INV_MASS]
    # spool dynamics, Eq. 1, with k1 = a13 (static gain 1)
    ddxp = -P[A11] * xp2 - P[A12] * xp1 - P[A13] * (xp - u_p)
    ddxn = -P[A11] * xn2 - P[A12] * xn1 - P[A13] * (xn - u_n)
    return (dy, dv, dp_p, dp_n, xp1, xp2, ddxp, xn1, xn2, ddxn, dth_p, dth_n)


@kernel
def _axpy(x, h, k):
    return (x[0] + h * k[0], x[1] + h * k[1], x[2] + h * k[2], x[3] + h * k[3],
            x[4] + h * k[4], x[5] + h * k[5], x[6] + h * k[6], x[7] + h * k[7],
            x[8] + h * k[8], x[9] + h * k[9], x[10] + h * k[10], x[11] + h * k[11])


@kernel
def _rk4_sum(x, h, a, b, c, d):
    w = h / 6.0
    return (x[0] + w * (a[0] + 2.0 * (b[0] + c[0]) + d[0]),
            x[1] + w * (a[1] + 2.0 * (b[1] + c[1]) + d[1]),
            x[2] + w * (a[2] + 2.0 * (b[2] + c[2]) + d[2]),
            x[3] + w * (a[3] + 2.0 * (b[3] + c[3]) + d[3]),
            x[4] + w * (a[4] + 2.0 * (b[4] + c[4]) + d[4]),
            x[5] + w * (a[5] + 2.0 * (b[5] + c[5]) + d[5]),
            x[6] + w * (a[6] + 2.0 * (b[6] + c[6]) + d[6]),
            x[7] + w * (a[7] + 2.0 * (b[7] + c[7]) + d[7]),
            x[8] + w * (a[8] + 2.0 * (b[8] + c[8]) + d[8]),
            x[9] + w * (a[9] + 2.0 * (b[9] + c[9]) + d[9]),
            x[10] + w * (a[10] + 2.0 * (b[10] + c[10]) + d[10]),
            x[11] + w * (a[11] + 2.0 * (b[11] + c[11]) + d[11]))


@kernel
def _flush(z):
    # Spool states decaying under a constant command reach subnormal floats, which make
    # every operation on them ~100 times slower; below 1e-150 V they are zero.
    return z if abs(z) > 1e-150 else 0.0


@kernel
def rk4_step(x, mode, h, u_p, u_n, P):
    """One classical Runge-Kutta step of size h from x (the commands are held)."""
    k1 = rates(x, mode, u_p, u_n, P)
    k2 = rates(_axpy(x, 0.5 * h, k1), mode, u_p, u_n, P)
    k3 = rates(_axpy(x, 0.5 * h, k2), mode, u_p, u_n, P)
    k4 = rates(_axpy(x, h, k3), mode, u_p, u_n, P)
    z = _rk4_sum(x, h, k1, k2, k3, k4)
    return (z[0], z[1], z[2], z[3], _flush(z[4]), _flush(z[5]), _flush(z[6]), _flush(z[7]),
            _flush(z[8]), _flush(z[9]), z[10], z[11])


@kernel
def event_value(which, x, mode, stop, P):
    """Event function ``which`` (0 or 1) of the current mode; an event is a sign change to < 0.

    Sliding in direction s: 0 is s v (the motion stops), 1 is l/2 - s y (an end stop is
    reached). Stuck: 0 is F_s+ - F_a, 1 is F_a + F_s- (the stiction band is left); an end
    stop that the carriage rests against disables the breakaway into it.
    """
    if mode != 0:
        if which == 0:
            return mode * x[V]
        return P[HALF_STROKE] - mode * x[Y]
    f_a = applied_force(x, P)
    if which == 0:
        return P[FS_POS] - f_a if stop != 1 else np.inf
    return f_a + P[FS_NEG] if stop != -1 else np.inf


@kernel
def locate(which, x, mode, stop, h, u_p, u_n, P, x_end, g_end):
    """(fraction of the step h at which event ``which`` happens, the state there).

    The root is bracketed between a fraction with g >= 0 and one with g < 0 (at first the
    step's end), and the returned fraction is on the g <= 0 side of the bracket. A zero
    at the step's start (right after a transition) is first bracketed inside the step.
    """
    lo = 0.0
    g_lo = event_value(which, x, mode, stop, P)
    hi = 1.0
    g_hi = g_end
    x_hi = x_end
    if g_lo <= 0.0:
        found = False
        frac = 0.5
        for _ in range(45):
            x_try = rk4_step(x, mode, frac * h, u_p, u_n, P)
            g = event_value(which, x_try, mode, stop, P)
            if g > 0.0:
                lo, g_lo, found = frac, g, True
                break
            hi, g_hi, x_hi = frac, g, x_try
            frac *= 0.5
        if not found:
            return hi, x_hi
    side = 0
    for _ in range(100):
        if (hi - lo) * h <= EVENT_TIME_TOL:
            break
        frac = hi - g_hi * (hi - lo) / (g_hi - g_lo)
        if not (lo < frac < hi):
            frac = 0.5 * (lo + hi)
        x_try = rk4_step(x, mode, frac * h, u_p, u_n, P)
        g = event_value(which, x_try, mode, stop, P)
        if g <= 0.0:
            hi, g_hi, x_hi = frac, g, x_try
            if g == 0.0:
                break
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            lo, g_lo = frac, g
            if side == 1:
                g_hi *= 0.5
            side = 1
    return hi, x_hi


@kernel
def _with_motion(x, y, v):
    return (y, v) + x[2:]


@kernel
def transition(which, x, modes, P):
    """Apply the event ``which`` of the current mode: (its kind, the state after it).

    ``modes`` (friction mode, end-stop contact) is updated in place.
    """
    mode = modes[0]
    stop = modes[1]
    if mode == 0:
        modes[1] = 0
        if which == 0:
            modes[0] = 1
            return EV_BREAKAWAY_POS, x
        modes[0] = -1
        return EV_BREAKAWAY_NEG, x
    if which == 0:
        x = _with_motion(x, x[Y], 0.0)
        new = mode_at_rest(applied_force(x, P), P[FS_POS], P[FS_NEG], stop)
        modes[0] = new
        if new == 0:
            return EV_STICK, x
        if new != mode:
            return EV_REVERSAL, x
        return (EV_BREAKAWAY_POS if new > 0 else EV_BREAKAWAY_NEG), x
    # end stop reached in direction `mode`
    kind = EV_IMPACT_POS if mode > 0 else EV_IMPACT_NEG
    rebound = -P[RESTITUTION] * x[V]
    if abs(rebound) > MIN_REBOUND_SPEED:
        modes[0] = -mode
        modes[1] = 0
        return kind, _with_motion(x, mode * P[HALF_STROKE], rebound)
    x = _with_motion(x, mode * P[HALF_STROKE], 0.0)
    new = mode_at_rest(applied_force(x, P), P[FS_POS], P[FS_NEG], mode)
    modes[0] = new
    # resting against the stop, or already pushed away from it (e.g. by the air cushion)
    modes[1] = mode if new == 0 else 0
    return kind, x


@kernel(inline=True)
def advance(x, modes, t, h, u_p, u_n, P, ev_t, ev_kind, ev_count):
    """Advance the plant by one integration step h from time t, with events inside.

    Returns (status, new state); ``modes`` is updated in place and events are appended
    to (ev_t, ev_kind) at ev_count[0]. Status is layout.OK, TOO_MANY_EVENTS or
    EVENT_BUFFER_FULL.
    """
    # the common case, inlined into the loop: a step without any event
    mode = modes[0]
    stop = modes[1]
    x_end = rk4_step(x, mode, h, u_p, u_n, P)
    if event_value(0, x_end, mode, stop, P) >= 0.0 and event_value(1, x_end, mode, stop, P) >= 0.0:
        return OK, x_end
    return _advance_with_events(x, modes, t, h, u_p, u_n, P, ev_t, ev_kind, ev_count)


@kernel
def _advance_with_events(x, modes, t, h, u_p, u_n, P, ev_t, ev_kind, ev_count):
    """The step of :func:`advance` when an event happens in it: locate, switch, go on."""
    remaining = h
    t_now = t
    for _ in range(MAX_EVENTS_PER_STEP):
        mode = modes[0]
        stop = modes[1]
        x_end = rk4_step(x, mode, remaining, u_p, u_n, P)
        first = -1
        frac = 2.0
        x_best = x_end
        for which in range(2):
            g = event_value(which, x_end, mode, stop, P)
            if g < 0.0:
                f, x_ev = locate(which, x, mode, stop, remaining, u_p, u_n, P, x_end, g)
                if f < frac:
                    frac, first, x_best = f, which, x_ev
        if first < 0:
            return OK, x_end
        kind, x = transition(first, x_best, modes, P)
        t_now += frac * remaining
        n = ev_count[0]
        if n >= ev_t.shape[0]:
            return EVENT_BUFFER_FULL, x
        ev_t[n] = t_now
        ev_kind[n] = kind
        ev_count[0] = n + 1
        remaining -= frac * remaining
        if remaining <= 0.0:
            return OK, x
    return TOO_MANY_EVENTS, x


def characteristic(bench: Bench) -> "Callable":
    """The plant's static characteristic q_m(u, p) [kg/s] at T = T_S, as a NumPy function.

    This is what a test bench measures when it holds the spool at u [V] and the outlet
    at p [Pa]; the identification of the control model samples it.
    """
    P = pack(bench, bench.supply.supply_temperature, bench.supply.supply_temperature)
    root_s = math.sqrt(bench.flow.reference_temperature / bench.supply.supply_temperature)

    def q_m(u, p):
        u_b, p_b = np.broadcast_arrays(np.asarray(u, float), np.asarray(p, float))
        out = np.empty(u_b.shape)
        for idx in np.ndindex(u_b.shape):
            out[idx] = valve_flow(u_b[idx], p_b[idx], root_s, P)
        return out

    return q_m
