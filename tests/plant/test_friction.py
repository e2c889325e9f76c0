"""True stick, breakaway and stick-slip: the friction rig and the drive (Eq. 3, 4, 13)."""

import math

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.params import Friction
from pneumadrive.plant.rig import friction_rig

from conftest import balanced_pressures

FS, FC = 126.0, 70.0
TUSTIN = Friction(static_force_pos=FS, static_force_neg=FS, coulomb_force_pos=FC,
                  coulomb_force_neg=FC, stribeck_constant=100.0)


@pytest.mark.parametrize("step", [1e-3, 1e-4])
def test_stuck_mass_under_rippling_force_moves_by_exactly_zero(step):
    force = lambda t, x, v: 0.9 * FS * (1 + 0.1 * math.sin(2 * math.pi * 5 * t))  # noqa: E731
    r = friction_rig(TUSTIN, 17.0, force, duration=10.0, step=step)
    assert np.all(r["x"] == 0.0) and np.all(r["v"] == 0.0)
    assert np.all(r["mode"] == 0) and r.events == []
    # friction balances the applied force exactly
    np.testing.assert_array_equal(r["F_f"], r["F_a"])


@pytest.mark.parametrize("rate,step", [(100.0, 1e-3), (37.0, 1e-3), (1000.0, 1e-4)])
def test_force_ramp_breaks_away_within_one_step_of_fs_over_rate(rate, step):
    r = friction_rig(TUSTIN, 17.0, lambda t, x, v: rate * t, duration=2 * FS / rate, step=step)
    first = r.events[0]
    assert first.kind == "breakaway+"
    assert abs(first.t - FS / rate) < step
    assert abs(first.t - FS / rate) < 1e-9  # located inside the step, not at its end
    k = int(FS / rate / step)
    assert np.all(r["x"][: k + 1] == 0.0)


def test_asymmetric_band():
    fr = Friction(static_force_pos=100.0, static_force_neg=40.0, coulomb_force_pos=60.0,
                  coulomb_force_neg=30.0, stribeck_constant=100.0)
    r = friction_rig(fr, 5.0, lambda t, x, v: -20.0 * t, duration=3.0, step=1e-3)
    assert r.events[0].kind == "breakaway-"
    assert r.events[0].t == pytest.approx(2.0, abs=1e-9)


def test_spring_dragged_at_constant_speed_sticks_and_slips_with_the_closed_form_period():
    """Mass m pulled through a spring k whose end moves at v_d, with stiction F_s and
    Coulomb friction F_c (a Stribeck drop far faster than the motion). Each stick lasts
    2 (F_s - F_c) / (k v_d) and each slip (pi + 2 atan(k v_d / (w (F_s - F_c)))) / w."""
    k, v_d, m = 2000.0, 0.05, 17.0
    fr = Friction(static_force_pos=FS, static_force_neg=FS, coulomb_force_pos=FC,
                  coulomb_force_neg=FC, stribeck_constant=1e5)
    r = friction_rig(fr, m, lambda t, x, v: k * (v_d * t - x), duration=6.0, step=1e-4)
    w, d = math.sqrt(k / m), FS - FC
    slip = (math.pi + 2 * math.atan(k * v_d / (w * d))) / w
    stick = 2 * d / (k * v_d)
    away = [e.t for e in r.events if e.kind == "breakaway+"]
    stops = [e.t for e in r.events if e.kind == "stick"]
    assert len(away) >= 4
    assert away[0] == pytest.approx(FS / (k * v_d), abs=1e-9)
    np.testing.assert_allclose(np.array(stops[:3]) - away[:3], slip, rtol=2e-3)
    np.testing.assert_allclose(np.array(away[1:4]) - stops[:3], stick, rtol=2e-3)
    # while stuck the velocity is exactly zero
    assert np.all(r["v"][r["mode"] == 0] == 0.0)


def test_drive_stuck_under_rippling_pressure_force_does_not_move(bench):
    """The drive's own carriage, held by stiction while the valves ripple the pressures
    (the applied force stays inside the band): its position is exactly constant. The
    band is widened to 400 N so that the leakage drift of the pressures stays inside it."""
    bench = bench.replace(**{"friction.static_force_pos": 400.0, "friction.static_force_neg": 400.0})
    p_p, p_n = balanced_pressures(bench)
    t = np.arange(10_000) * 1e-3
    u = 0.05 * np.sin(2 * np.pi * 5 * t)
    r = pn.simulate(bench, np.column_stack([u, u]), initial=pn.InitialState(
        position=0.01, pressure_p=p_p, pressure_n=p_n))
    assert np.ptp(r["F_a"]) > 5.0  # the force really varies...
    assert np.max(np.abs(r["F_a"])) < bench.friction.static_force_pos
    assert np.all(r["y"] == 0.01) and np.all(r["v"] == 0.0) and np.all(r["a"] == 0.0)
    assert r.events == []


def test_drive_breakaway_happens_where_the_force_leaves_the_band(bench):
    p_p, p_n = balanced_pressures(bench)
    u = np.full((3000, 2), 0.3)  # fill P slowly: F_a ramps up
    r = pn.simulate(bench, u, initial=pn.InitialState(pressure_p=p_p, pressure_n=p_n),
                    substeps=4)
    away = r.events_of("breakaway+")[0]
    k = int(away.t / 1e-3)
    assert r["F_a"][k] <= bench.friction.static_force_pos < r["F_a"][k + 1]
    assert np.all(r["y"][: k + 1] == 0.0)
    assert r["y"][k + 2] > 0.0


@pytest.mark.parametrize("direction", [1, -1])
def test_a_drive_stopping_in_an_asymmetric_band_sticks_on_the_wide_side(bench, direction):
    """The carriage slides against a force F_a that lies inside the band on the side
    where the band is wide (F_s of 400 N that way, 100 N the other): the motion stops and
    it sticks, though |F_a| is beyond the narrow side's F_s. Both the start at rest and
    the stop test the side F_a lies on, with that side's F_s."""
    wide, narrow = 400.0, 100.0
    fs_pos, fs_neg = (narrow, wide) if direction > 0 else (wide, narrow)
    bench = bench.replace(**{"friction.static_force_pos": fs_pos,
                             "friction.static_force_neg": fs_neg,
                             "friction.coulomb_force_pos": 60.0,
                             "friction.coulomb_force_neg": 60.0})
    c = bench.cylinder
    p_p = 4.0e5
    f_a = -direction * 250.0        # against the motion, inside the wide side only
    p_n = (p_p * c.area_p - bench.external_force - f_a) / c.area_n
    r = pn.simulate(bench, np.zeros((600, 2)), initial=pn.InitialState(
        position=0.0, velocity=direction * 0.02, pressure_p=p_p, pressure_n=p_n))
    assert [e.kind for e in r.events] == ["stick"]
    k = int(r.events[0].t / 1e-3) + 1
    assert np.all(r["v"][k:] == 0.0) and np.ptp(r["y"][k:]) == 0.0
    assert np.all(direction * r["F_a"][k:] < -narrow)    # beyond the narrow side's F_s
