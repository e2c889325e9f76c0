"""A friction rig: a 1-DOF mass under an applied force F(t, x, v), with the drive's friction.

The same hybrid friction as the drive (:mod:`pneumadrive.plant.friction`: stick with
v exactly 0 while the applied force stays in the stiction band, breakaway and re-stick
located inside a step) on a body of its own, so that friction models can be studied
and checked alone, e.g. a mass dragged through a spring whose end moves at constant
speed. The force is any Python function, so the rig runs in Python (about 10 us a step).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pneumadrive.errors import ParameterError, SimulationError
from pneumadrive.params import Friction
from pneumadrive.results.result import Event, Result
from pneumadrive.plant.events import locate_event
from pneumadrive.plant.friction.stick import mode_at_rest, resting_friction, sliding_friction
from pneumadrive.plant.state import EVENT_TIME_TOL


def friction_rig(friction: Friction, mass: float, force: Callable[[float, float, float], float],
                 *, duration: float, step: float = 1e-4, position: float = 0.0,
                 velocity: float = 0.0, viscous: float = 0.0) -> Result:
    """Integrate m x'' = F(t, x, x') - b x' - F_f with true stick, by RK4 with events.

    Parameters
    ----------
    friction : Friction
        Stiction, Coulomb and Stribeck parameters (Eq. 3).
    mass : float
        [kg], > 0.
    force : callable
        The applied force F(t [s], x [m], v [m/s]) -> [N], or F(t, x, v, mode) with the
        friction mode (+1, 0, -1) when it requires a fourth argument (a fourth with a
        default, ``F(t, x, v, k=2.0)``, keeps its default): while sliding in a direction, the force is always
        evaluated with that mode, also at v = 0 in the first stage of a slip, so a force
        that depends on the sliding direction keeps the scheme's order.
    duration, step : float
        [s]; the fixed integration step (events are located inside it).
    position, velocity : float
        Initial x [m] and v [m/s].
    viscous : float
        b [N s/m], >= 0.

    Returns
    -------
    Result
        Signals x, v, F_a, F_f, mode at t = k step; events breakaway+/-, stick, reversal.
    """
    if not (mass > 0 and np.isfinite(mass)):
        raise ParameterError(f"mass = {mass!r} kg: allowed range (0, inf) kg")
    if not (duration > 0 and step > 0 and step <= duration):
        raise ParameterError(f"step = {step!r} s, duration = {duration!r} s: need 0 < step <= duration")
    if viscous < 0:
        raise ParameterError(f"viscous = {viscous!r} N s/m: allowed range [0, inf) N s/m")
    import inspect

    try:
        # the mode is passed to a force that *requires* a fourth argument: F(t, x, v, k=2.0)
        # binds a loop variable by a default, as is usual, and must keep its k
        required = [q for q in inspect.signature(force).parameters.values()
                    if q.kind in (q.POSITIONAL_ONLY, q.POSITIONAL_OR_KEYWORD)
                    and q.default is q.empty]
        with_mode = len(required) >= 4
    except (TypeError, ValueError):
        with_mode = False
    user_force = force

    def force(t, x, v, mode):  # noqa: F811 (the user's force, always given the mode)
        return user_force(t, x, v, mode) if with_mode else user_force(t, x, v)

    fs_p, fs_n = friction.static_force_pos, friction.static_force_neg
    fc_p, fc_n, c = friction.coulomb_force_pos, friction.coulomb_force_neg, friction.stribeck_constant

    def accel(t, x, v, mode):
        if mode == 0:
            return 0.0
        dry = sliding_friction(v, mode, fs_p, fs_n, fc_p, fc_n, c)
        return (force(t, x, v, mode) - viscous * v - dry) / mass

    def rk4(t, x, v, mode, h):
        if mode == 0:
            return x, v
        a1 = accel(t, x, v, mode)
        a2 = accel(t + h / 2, x + h / 2 * v, v + h / 2 * a1, mode)
        v2 = v + h / 2 * a1
        a3 = accel(t + h / 2, x + h / 2 * v2, v + h / 2 * a2, mode)
        v3 = v + h / 2 * a2
        a4 = accel(t + h, x + h * v3, v + h * a3, mode)
        v4 = v + h * a3
        return (x + h / 6 * (v + 2 * v2 + 2 * v3 + v4),
                v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4))

    def event_values(t, x, v, mode):
        # the same event functions as the drive: < 0 means the event has happened
        if mode != 0:
            return (mode * v,)
        f = force(t, x, 0.0, 0)
        return (fs_p - f, f + fs_n)

    n = int(round(duration / step))
    t_out = np.arange(n + 1) * step
    cols = np.zeros((n + 1, 5))
    events: list[Event] = []
    x, v = float(position), float(velocity)
    mode = int(np.sign(v)) if v != 0 else int(mode_at_rest(force(0.0, x, 0.0, 0), fs_p, fs_n, 0))

    def record(k, t):
        f = force(t, x, v, mode)
        dry = resting_friction(f, fs_p, fs_n) if mode == 0 else sliding_friction(
            v, mode, fs_p, fs_n, fc_p, fc_n, c)
        cols[k] = (x, v, f, dry, mode)

    for k in range(n):
        t0 = k * step
        record(k, t0)
        t, remaining = t0, step
        for _ in range(50):
            x1, v1 = rk4(t, x, v, mode, remaining)
            g_end = event_values(t + remaining, x1, v1, mode)
            g_start = event_values(t, x, v, mode)
            best = None
            for i, g in enumerate(g_end):
                if g < 0.0:
                    # the state carries its fraction of the step, for the event function
                    frac, (xe, ve, _), converged = locate_event(
                        lambda f, a, d: (*rk4(t, x, v, mode, f * remaining), f),
                        lambda s, a, d, i=i: event_values(t + s[2] * remaining, s[0], s[1],
                                                          mode)[i],
                        (), None, g_start[i], (x1, v1, 1.0), g, remaining, EVENT_TIME_TOL)
                    if not converged:
                        raise SimulationError("an event could not be located within "
                                              f"{EVENT_TIME_TOL:g} s", time=t,
                                              state={"x": x, "v": v})
                    if best is None or frac < best[0]:
                        best = (frac, i, xe, ve)
            if best is None:
                x, v = x1, v1
                break
            frac, which, x, v = best
            t += frac * remaining
            remaining -= frac * remaining
            if mode == 0:
                mode = 1 if which == 0 else -1
                events.append(Event(t, "breakaway+" if mode > 0 else "breakaway-"))
            else:
                v = 0.0
                new = int(mode_at_rest(force(t, x, 0.0, 0), fs_p, fs_n, 0))
                kind = ("stick" if new == 0 else "reversal" if new != mode
                        else "breakaway+" if new > 0 else "breakaway-")
                mode = new
                events.append(Event(t, kind))
            if remaining <= 0.0:
                break
        else:
            raise SimulationError("more than 50 friction events in one step", time=t,
                                  state={"x": x, "v": v})
        if not np.isfinite(x) or not np.isfinite(v):
            raise SimulationError("the state became non-finite", time=t0 + step,
                                  state={"x": x, "v": v})
    record(n, n * step)
    names = (("x", "m"), ("v", "m/s"), ("F_a", "N"), ("F_f", "N"), ("mode", "1"))
    return Result(t=t_out, signals={nm: cols[:, i].copy() for i, (nm, _) in enumerate(names)},
                  units=dict(names), events=events, sample_time=step, info={"rig": True})
