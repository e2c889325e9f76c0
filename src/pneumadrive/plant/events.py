"""The one event locator, for the drive's compiled integrator and the friction rig.

An event is the first zero, inside an integration step, of an event function g of the
state: g >= 0 at the step's start, g < 0 at its end. The locator works on the fraction
f in [0, 1] of the step, redoing the step from its start to f (``step_to(f, args, data)``) and
evaluating g there (``value_at(state, args, data)``), so the event time is as accurate as the
integration scheme (MODEL.md section 3).

It brackets the root between a fraction with g >= 0 and one with g < 0 and narrows the
bracket by regula falsi with the Illinois modification (superlinear on smooth g); after
``ILLINOIS_STEPS`` it falls back to bisection, which halves the bracket whatever g does
(a g that jumps, a flat g), so the time tolerance is always reached; a bracket still
wider than it after ``MAX_STEPS`` is reported (``converged`` False). The fraction
returned is on the g <= 0 side, with the state there.

Written once, as plain Python: the rig calls it with Python functions; the drive's
compiled plant gets the same source (:func:`compiled_source`) with ``step_to`` and
``value_at`` bound to its own kernels, since numba caches no function that takes other
compiled functions as values along with arrays.
"""

from __future__ import annotations

import inspect
import textwrap

ILLINOIS_STEPS = 100
MAX_STEPS = 300
START_HALVINGS = 45


def locate_event(step_to, value_at, args, data, g_start, x_end, g_end, h, tol):
    """(fraction of the step h at which g reaches 0, the state there, converged).

    ``step_to(f, args, data)`` is the state after the fraction f of the step,
    ``value_at(state, args, data)`` the event function there; ``args`` is a tuple of
    scalars and records, ``data`` an array (numba caches a caller only if arrays travel
    outside the tuple). ``g_start`` = g at the step's start, ``x_end``, ``g_end`` < 0 the state and g at its
    end; ``tol`` [s] the width of the final bracket in time. A zero at the step's start
    (g_start <= 0, right after a transition) is first bracketed inside the step by
    halving the fraction.
    """
    lo = 0.0
    g_lo = g_start
    hi = 1.0
    g_hi = g_end
    x_hi = x_end
    if g_lo <= 0.0:
        found = False
        frac = 0.5
        for _ in range(START_HALVINGS):
            x_try = step_to(frac, args, data)
            g = value_at(x_try, args, data)
            if g > 0.0:
                lo, g_lo, found = frac, g, True
                break
            hi, g_hi, x_hi = frac, g, x_try
            frac *= 0.5
        if not found:
            return hi, x_hi, True  # the event is at the step's start
    side = 0
    for i in range(MAX_STEPS):
        if (hi - lo) * h <= tol:
            return hi, x_hi, True
        frac = 0.5 * (lo + hi)
        if i < ILLINOIS_STEPS:
            guess = hi - g_hi * (hi - lo) / (g_hi - g_lo)
            if lo < guess < hi:
                frac = guess
        x_try = step_to(frac, args, data)
        g = value_at(x_try, args, data)
        if g <= 0.0:
            hi, g_hi, x_hi = frac, g, x_try
            if g == 0.0:
                return hi, x_hi, True
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            lo, g_lo = frac, g
            if side == 1:
                g_hi *= 0.5
            side = 1
    return hi, x_hi, (hi - lo) * h <= tol


def compiled_source(step_to: str, value_at: str) -> str:
    """The source of :func:`locate_event` as a kernel of a generated module, with the two
    hooks calling that module's functions ``step_to`` and ``value_at``."""
    src = textwrap.dedent(inspect.getsource(locate_event))
    head = "def locate_event(step_to, value_at, args, data,"
    if not src.startswith(head):
        raise RuntimeError("locate_event's signature changed: update compiled_source")
    src = src.replace(head, "def locate_event(args, data,", 1)
    src = src.replace("step_to(frac, args, data)", f"{step_to}(frac, args, data)")
    src = src.replace("value_at(x_try, args, data)", f"{value_at}(x_try, args, data)")
    return "@kernel\n" + src
