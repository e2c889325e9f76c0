"""Template of the compiled plant for one (friction, flow, chamber) set of plug-ins.

Not imported as it is: :func:`pneumadrive.engine.loop.build.plant_module` writes a module of
this text with the marked blocks replaced by the imports of the chosen plug-ins'
kernels (``mech_*``, ``flow_rate``, ``chamber_rates``) and by the state-tuple helpers
derived from :data:`pneumadrive.plant.state.STATE`; numba caches that module.

The plant is integrated by the classical fourth-order Runge-Kutta scheme with a fixed
step aligned on the controller's samples (``sample_time / substeps``). Friction and
end-stop events are located inside a step by regula falsi (Illinois, then bisection:
:mod:`pneumadrive.plant.events`) on the step fraction, redoing the Runge-Kutta step from
the step's start, so that each event time is
as accurate as the scheme; the step then goes on from the event to the step's end
(MODEL.md section 3).

Arguments: P the plant's record, T its flow table, D its discrete state (friction mode,
end-stop contact), S and SM the sensor chain's record and memory, out the recorded
signals (SIGNALS: a row a signal, a column a sample), ev_t / ev_kind / ev_count the event buffer.
"""
# <plug-ins>
# </plug-ins>
# <state helpers>
# </state helpers>
import numpy as np

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.engine.loop.signals import SIG
from pneumadrive.plant.chamber import chamber_temperatures, chamber_volumes
from pneumadrive.plant.events import ILLINOIS_STEPS, MAX_STEPS, START_HALVINGS
from pneumadrive.plant.mechanics import applied_force
from pneumadrive.plant.state import (EVENT_BUFFER_FULL, EVENT_NOT_LOCATED, EVENT_TIME_TOL,
                                     MAX_EVENTS_PER_STEP,
                                     NON_FINITE, NON_POSITIVE_PRESSURE, NX, OK, PN, PP,
                                     TOO_MANY_EVENTS, V, XN, XP, Y, Z)
from pneumadrive.faults.guard import guard_step, safe_plant
from pneumadrive.faults.kernels import (T_LOAD, T_SUPPLY, T_VALVE_N, T_VALVE_P, V_BLOCKED,
                                        stuck_commands, supply_pressure)
from pneumadrive.sensing.sensors import measure, velocity_stage

# event 0 (below, the first event function) as an int64, not a literal: numba compiles a
# kernel again for each literal argument it is passed (mech_event for 0 and for 1 besides
# int64, mech_transition for -1: 0.36 s of a first run)
_FIRST = np.int64(0)

@kernel
def rates(x, mode, u_p, u_n, P, T):
    """dx/dt of the drive (a tuple like x) with commands (u_p, u_n) [V] already saturated
    (Eq. 1, 2)."""
    y, v, p_p, p_n, xp, xp1, xp2, xn, xn1, xn2, th_p, th_n, z = x
    vol_p, vol_n = chamber_volumes(y, P)
    # the chambers' air: T = T0 theta^2, and the flow's sqrt(T_ref / T) = root0 / theta
    t_p = P.t_ref_p * th_p * th_p
    t_n = P.t_ref_n * th_n * th_n
    # (a blocked line, a fault, passes nothing: q_gain 0; else 1, bit for bit the flow)
    q_p = flow_rate(xp, p_p, P.root_ref_p / th_p, P, T) * P.q_gain_p
    q_n = flow_rate(xn, p_n, P.root_ref_n / th_n, P, T) * P.q_gain_n
    # the chambers' air (the chamber plug-in: polytropic, or the energy balance)
    dp_p, dp_n, dth_p, dth_n = chamber_rates(v, p_p, p_n, th_p, th_n, t_p, t_n, q_p, q_n,
                                             vol_p, vol_n, P)
    # the carriage: dy/dt = v (exactly 0 while stuck), M dv/dt = the net force
    dv = mech_force(x, mode, applied_force(x, P), P) * P.inv_mass
    dz = mech_z_rate(x, mode, P)
    # spool dynamics, Eq. 1, with k1 = a13 (static gain 1)
    ddxp = -P.a11 * xp2 - P.a12 * xp1 - P.a13 * (xp - u_p)
    ddxn = -P.a11 * xn2 - P.a12 * xn1 - P.a13 * (xn - u_n)
    return (v, dv, dp_p, dp_n, xp1, xp2, ddxp, xn1, xn2, ddxn, dth_p, dth_n, dz)


@kernel
def rk4_step(x, mode, h, u_p, u_n, P, T):
    """One classical Runge-Kutta step of size h from x (the commands are held)."""
    k1 = rates(x, mode, u_p, u_n, P, T)
    k2 = rates(_axpy(x, 0.5 * h, k1), mode, u_p, u_n, P, T)
    k3 = rates(_axpy(x, 0.5 * h, k2), mode, u_p, u_n, P, T)
    k4 = rates(_axpy(x, h, k3), mode, u_p, u_n, P, T)
    return _flush_spools(_rk4_sum(x, h, k1, k2, k3, k4))


@kernel
def _step_to(frac, args, T):
    x, mode, h, u_p, u_n, P, which, stop = args
    return rk4_step(x, mode, frac * h, u_p, u_n, P, T)


@kernel
def _value_at(state, args, T):
    x, mode, h, u_p, u_n, P, which, stop = args
    return mech_event(which, state, mode, stop, P)


@kernel
def locate(which, x, mode, stop, h, u_p, u_n, P, T, x_end, g_end):
    """(fraction of the step h at which event ``which`` happens, the state there,
    converged): :func:`pneumadrive.plant.events.locate_event` on this step (its source is
    placed below, calling _step_to and _value_at)."""
    args = (x, mode, h, u_p, u_n, P, which, stop)
    return locate_event(args, T, mech_event(which, x, mode, stop, P), x_end, g_end, h,
                        EVENT_TIME_TOL)


# <event locator>
# </event locator>


@kernel(inline=True)
def advance(x, D, t, h, u_p, u_n, P, T, ev_t, ev_kind, ev_count):
    """Advance the plant by one integration step h from time t, with events inside.

    Returns (status, new state); ``D`` is updated in place and events are appended
    to (ev_t, ev_kind) at ev_count[0]. Status is OK, TOO_MANY_EVENTS or
    EVENT_BUFFER_FULL (plant.state).
    """
    # the common case, inlined into the loop: a step without any event
    mode = D.mode
    stop = D.stop
    x_end = rk4_step(x, mode, h, u_p, u_n, P, T)
    if (mech_event(_FIRST, x_end, mode, stop, P) >= 0.0
            and mech_event(_FIRST + 1, x_end, mode, stop, P) >= 0.0):
        return OK, x_end
    return _advance_with_events(x, D, t, h, u_p, u_n, P, T, ev_t, ev_kind, ev_count)


@kernel
def _advance_with_events(x, D, t, h, u_p, u_n, P, T, ev_t, ev_kind, ev_count):
    """The step of :func:`advance` when an event happens in it: locate, switch, go on."""
    remaining = h
    t_now = t
    for _ in range(MAX_EVENTS_PER_STEP):
        mode = D.mode
        stop = D.stop
        x_end = rk4_step(x, mode, remaining, u_p, u_n, P, T)
        first = _FIRST - 1  # none yet (int64, see _FIRST)
        frac = 2.0
        x_best = x_end
        for which in range(2):
            g = mech_event(which, x_end, mode, stop, P)
            if g < 0.0:
                f, x_ev, converged = locate(which, x, mode, stop, remaining, u_p, u_n, P, T,
                                            x_end, g)
                if not converged:
                    return EVENT_NOT_LOCATED, x
                if f < frac:
                    frac, first, x_best = f, which, x_ev
        if first < 0:
            return OK, x_end
        kind, x = mech_transition(first, x_best, D, P)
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


@kernel(inline=True)
def acceleration(x, D, P):
    """The carriage's acceleration [m/s^2] (exactly 0 while stuck), as in rates().

    Divided by M where rates() multiplies by 1/M (at most 1 ulp apart): the runs pinned
    before the plug-in change stay bitwise the same (tests/test_pinned.py).
    """
    return mech_force(x, D.mode, applied_force(x, P), P) / P.mass


@kernel(inline=True)
def record(out, k, x, D, acc, u_p, u_n, P):
    """Record the plant at sample k (SIGNALS)."""
    t_p, t_n = chamber_temperatures(x, P)
    out[SIG.y, k] = x[Y]
    out[SIG.v, k] = x[V]
    out[SIG.a, k] = acc
    out[SIG.p_P, k] = x[PP]
    out[SIG.p_N, k] = x[PN]
    out[SIG.T_P, k] = t_p
    out[SIG.T_N, k] = t_n
    out[SIG.x_P, k] = x[XP]
    out[SIG.x_N, k] = x[XN]
    out[SIG.u_P, k] = u_p
    out[SIG.u_N, k] = u_n
    out[SIG.F_a, k] = applied_force(x, P)
    out[SIG.F_f, k] = mech_friction(x, D.mode, P)
    out[SIG.mode, k] = D.mode
    out[SIG.z, k] = x[Z]


@kernel(inline=True)
def healthy(x):
    for i in range(NX):
        if not np.isfinite(x[i]):
            return NON_FINITE
    if x[PP] <= 0.0 or x[PN] <= 0.0:
        return NON_POSITIVE_PRESSURE
    return OK


@kernel
def saturate(u, lim):
    return min(max(u, -lim), lim)


@kernel
def store(state, x):
    for i in range(NX):
        state[i] = x[i]


@kernel(inline=True)
def sample(P, T, S, SM, x, D, acc, k, t, u_p, u_n, sample_time, substeps, out, ev_t, ev_kind,
           ev_count):
    """Record the plant at sample k (its acceleration there is acc), then integrate it to
    the next sample with the commands held, and the velocity sensor's analogue stage
    with it: (status, new state)."""
    u_p = saturate(u_p, P.u_max)
    u_n = saturate(u_n, P.u_max)
    record(out, k, x, D, acc, u_p, u_n, P)
    if P.hyst_half > 0.0:
        # the spools' hysteresis: a play of width 2 hyst_half between command and spool
        D.u_in_p = min(max(D.u_in_p, u_p - P.hyst_half), u_p + P.hyst_half)
        D.u_in_n = min(max(D.u_in_n, u_n - P.hyst_half), u_n + P.hyst_half)
        u_p = D.u_in_p
        u_n = D.u_in_n
    h = sample_time / substeps
    status = OK
    for j in range(substeps):
        status, x = advance(x, D, t + j * h, h, u_p, u_n, P, T, ev_t, ev_kind, ev_count)
        if status != OK:
            return status, x
        velocity_stage(S, SM, x[Y], x[V])
    return healthy(x), x


@kernel(inline=True)
def measure_plant(S, SM, noise, k, x, acc, F, kg, sample_time):
    """The measurement chain at the sample (acc, exactly 0 while stuck, is the true
    acceleration that ideal sensors give), with the sensors' faults F at the run's
    sample kg."""
    return measure(S, SM, noise, k, x[Y], x[V], acc, x[PP], x[PN], F, kg, sample_time)


@kernel
def plant_faults(F, P, x, D, k, t, ev_t, ev_kind, ev_count):
    """The plant's faults at sample k (time t): P_S, F_ext and the chambers' flow gains
    set in P (restored when a fault ends); a spool seized (its derivatives zeroed, its
    position kept for :func:`~pneumadrive.faults.kernels.stuck_commands`). A load step
    that takes a stuck carriage's force out of the band breaks it away at t (an event).
    Returns (status, state)."""
    for i in range(F.shape[0]):
        f = F[i]
        tg = f.target
        if tg != T_SUPPLY and tg != T_LOAD and tg != T_VALVE_P and tg != T_VALVE_N:
            continue
        active = f.k_start <= k < f.k_end
        if active:
            if tg == T_SUPPLY:
                P.p_supply = supply_pressure(f, k)
            elif tg == T_LOAD:
                P.f_ext = f.base - f.level
            elif f.shape == V_BLOCKED:
                if tg == T_VALVE_P:
                    P.q_gain_p = 0.0
                else:
                    P.q_gain_n = 0.0
            elif not f.on:
                first = XP if tg == T_VALVE_P else XN
                f.held = x[first]
                x = _seize_spool(x, first)
        elif f.on:
            if tg == T_SUPPLY:
                P.p_supply = f.base
            elif tg == T_LOAD:
                P.f_ext = f.base
            elif f.shape == V_BLOCKED:
                if tg == T_VALVE_P:
                    P.q_gain_p = 1.0
                else:
                    P.q_gain_n = 1.0
        f.on = active
        if tg == T_LOAD:
            # the force jumps: an event the integrator cannot see happens now
            for which in range(2):
                if mech_event(which, x, D.mode, D.stop, P) < 0.0:
                    kind, x = mech_transition(which, x, D, P)
                    n = ev_count[0]
                    if n >= ev_t.shape[0]:
                        return EVENT_BUFFER_FULL, x
                    ev_t[n] = t
                    ev_kind[n] = kind
                    ev_count[0] = n + 1
    return OK, x


@kernel
def run_open_loop(P, T, S, SM, state, D, commands, sample_time, substeps, out, ev_t, ev_kind,
                  ev_count):
    """Open-loop sampled-data run: commands[k] is held over [k Ts, (k+1) Ts).

    ``state`` (NX floats) and ``D`` are updated in place; out[k] records the plant at
    t = k Ts (before the k-th command acts) and out[n] the final state.
    Returns (status, samples done).
    """
    n = commands.shape[0]
    x = _as_tuple(state)
    status = OK
    k = 0
    for k in range(n):
        status, x = sample(P, T, S, SM, x, D, acceleration(x, D, P), k, k * sample_time,
                           commands[k, 0], commands[k, 1], sample_time, substeps, out, ev_t,
                           ev_kind, ev_count)
        if status != OK:
            break
    store(state, x)
    if status != OK:
        return status, k
    record(out, n, x, D, acceleration(x, D, P), saturate(commands[n - 1, 0], P.u_max),
           saturate(commands[n - 1, 1], P.u_max), P)
    return OK, n


@kernel
def plant_sample(Pc, T, Sc, SMc, state, Dc, k, u_p, u_n, sample_time, substeps, out, ev_t,
                 ev_kind, ev_count):
    """The generic path's step: one sample of the plant from Python; returns the status.

    The records come as one-element arrays (layout.cell), which numba types faster."""
    P, S, SM, D = Pc[0], Sc[0], SMc[0], Dc[0]
    x = _as_tuple(state)
    status, x = sample(P, T, S, SM, x, D, acceleration(x, D, P), k, k * sample_time, u_p, u_n,
                       sample_time, substeps, out, ev_t, ev_kind, ev_count)
    store(state, x)
    return status


@kernel
def plant_measure(Pc, state, Dc, Sc, SMc, noise, k, F):
    """The generic path's measurement (the same chain as the compiled loop, its sensors'
    faults F: none there, faults.NO_FAULTS); records as one-element arrays."""
    P, D, S, SM = Pc[0], Dc[0], Sc[0], SMc[0]
    x = _as_tuple(state)
    return measure_plant(S, SM, noise, k, x, acceleration(x, D, P), F, k, 0.0)


@kernel
def plant_faults_measure(Pc, state, Dc, Sc, SMc, noise, k, F, sample_time, ev_t, ev_kind,
                         ev_count):
    """The generic path's and the Drive's sample k with faults F, as the compiled loop
    begins it: the plant's faults (:func:`plant_faults`), then the measurement with the
    sensors' faults. Returns (status, y, v, a, p_P, p_N)."""
    P, D, S, SM = Pc[0], Dc[0], Sc[0], SMc[0]
    x = _as_tuple(state)
    status, x = plant_faults(F, P, x, D, k, k * sample_time, ev_t, ev_kind, ev_count)
    store(state, x)
    y, v, a, p_p, p_n = measure_plant(S, SM, noise, k, x, acceleration(x, D, P), F, k,
                                      sample_time)
    return status, y, v, a, p_p, p_n


@kernel
def plant_commands(Pc, F, GDc, GMc, k, y, v, p_p, p_n, u_p, u_n, y_d):
    """The generic path's commands at sample k as the compiled loop makes them of the
    controller's (u_p, u_n): the guard GD (memory GM; its safe state, the dump valve and
    the clamp), then a seized spool's (faults F). Either may be None. Returns (u_P, u_N,
    the guard has tripped)."""
    tripped = False
    if GDc is not None:
        GD, GM = GDc[0], GMc[0]
        if GD.enabled:
            u_p, u_n = guard_step(GD, GM, k, y, v, p_p, p_n, u_p, u_n, y_d)
            if GM.tripped:
                safe_plant(GD, GM, Pc[0], k)
        tripped = GM.tripped
    if F is not None:
        u_p, u_n = stuck_commands(F, k, u_p, u_n)
    return u_p, u_n, tripped


@kernel
def plant_record(P, state, D, k, u_p, u_n, out):
    x = _as_tuple(state)
    record(out, k, x, D, acceleration(x, D, P), saturate(u_p, P.u_max), saturate(u_n, P.u_max),
           P)


@kernel
def start_mode(P, state, stop):
    """The friction mode of the carriage at rest in ``state`` against end stop ``stop``."""
    x = _as_tuple(state)
    return mech_mode_at_rest(applied_force(x, P), x, P, stop)
