"""The one event locator (plant/events.py), used by the drive's kernels and by the rig."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.params import Friction
from pneumadrive.plant.events import ILLINOIS_STEPS, locate_event


def _locate(g, tol=1e-13, h=1e-3):
    """Locate the zero of g(f) on a 'step' whose state is the fraction itself."""
    return locate_event(lambda f, a, d: f, lambda s, a, d: g(s), (), None, g(0.0), 1.0,
                        g(1.0), h, tol)


@pytest.mark.parametrize("root", [1e-9, 0.123456789, 0.5, 0.999999])
def test_a_smooth_event_function_is_located_to_the_tolerance(root):
    frac, state, ok = _locate(lambda f: (root - f) * (2.0 + np.cos(3.0 * f)))
    assert ok and state == frac
    assert root <= frac <= root + 1e-10  # on the g <= 0 side, within tol / h


def test_an_event_function_that_jumps_is_located_by_bisection():
    """Illinois stalls on a jump (g = +1 then -1); the bisection that follows still
    narrows the bracket to the tolerance."""
    frac, _, ok = _locate(lambda f: 1.0 if f < 0.3 else -1.0)
    assert ok and 0.3 <= frac <= 0.3 + 1e-10
    # a nearly flat g with a root: regula falsi crawls, the fallback finishes
    frac, _, ok = _locate(lambda f: 1e-300 if f < 0.7 else -1.0)
    assert ok and 0.7 <= frac <= 0.7 + 1e-10


def test_a_tolerance_that_cannot_be_reached_is_reported():
    frac, _, ok = _locate(lambda f: 1.0 if f < 0.4 else -1.0, tol=0.0)
    assert not ok and frac == pytest.approx(0.4)


def test_a_zero_at_the_step_start_is_bracketed_inside():
    frac, _, ok = _locate(lambda f: -1.0 if f > 0.0 else 0.0)  # g(0) = 0, then < 0
    assert ok and frac <= 2.0 ** -44


FR = Friction(static_force_pos=10.0, static_force_neg=10.0, coulomb_force_pos=6.0,
              coulomb_force_neg=6.0, stribeck_constant=20.0)


def _final_x(force, step):
    r = pn.friction_rig(FR, 1.0, force, duration=0.4, step=step)
    return r["x"][-1]


def test_the_rig_passes_the_sliding_direction_to_the_force():
    """A force with a jump at v = 0 (a load that depends on the sliding direction): given
    the mode, RK4 keeps its order through the breakaway; evaluated from sign(v) it sees
    v = 0 in the first stage of the slip and loses it."""
    def by_mode(t, x, v, mode):
        return 40.0 * t + 3.0 * mode

    def by_sign(t, x, v):
        return 40.0 * t + 3.0 * np.sign(v)

    steps = (4e-3, 2e-3, 1e-3)
    ref = _final_x(by_mode, 1e-5)
    err_mode = [abs(_final_x(by_mode, h) - ref) for h in steps]
    err_sign = [abs(_final_x(by_sign, h) - ref) for h in steps]
    order_mode = np.log2(err_mode[1] / err_mode[2])
    order_sign = np.log2(err_sign[1] / err_sign[2])
    print(f"order with the mode {order_mode:.2f}, from sign(v) {order_sign:.2f}")
    assert order_mode > 3.5
    assert err_sign[2] > 10 * err_mode[2]
    assert ILLINOIS_STEPS == 100  # the drive's pinned runs rely on Illinois first


def test_the_illinois_steps_locate_a_smooth_root_in_few_evaluations():
    """Regula falsi with the Illinois modification converges superlinearly: a smooth g
    is located to 1e-12 of the step in about ten evaluations (halving the wrong end's g
    takes ten times as many, and bisection about forty)."""
    calls = []

    def value_at(f, args, data):
        calls.append(f)
        return np.exp(-3.0 * f) - 0.4

    g = lambda f: np.exp(-3.0 * f) - 0.4  # noqa: E731
    frac, _, converged = locate_event(lambda f, a, d: f, value_at, (), None, g(0.0), 1.0,
                                      g(1.0), 1.0, 1e-12)
    assert converged and frac == pytest.approx(np.log(2.5) / 3.0, abs=1e-12)
    assert len(calls) <= 15
