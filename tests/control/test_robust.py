"""The robust switching supervisor: its rule on constructed measurements (the still
window, the held force moved into the assumed band with the pressure sum kept, the
brake), the generic path equal to the compiled one, and the runs where the paper's
supervisor runs away."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.control.base import MODE_POSITION, MODE_PRESSURE, Measurement, Reference
from pneumadrive.control.laws import PositionTracking
from pneumadrive.control.model import identify
from pneumadrive.control.supervisors import RobustSwitching
from pneumadrive.errors import ParameterError
from pneumadrive.experiments.scenario import load_scenario, run_scenario
from pneumadrive.sensing.sensors import SensorChain


@pytest.fixture(scope="module")
def model(bench):
    return identify(bench)[0]


def supervisor(bench, model, **params):
    return RobustSwitching(PositionTracking(bench, model), sample_time=1e-3, **params)


def force(bench, p_p, p_n):
    c = bench.cylinder
    return c.area_p * p_p - c.area_n * p_n - bench.external_force


def test_it_switches_only_after_the_still_window(bench, model):
    ctrl = supervisor(bench, model, still_time=0.005)
    ref = Reference(0.1, 0.0, 0.0, 0.0)
    p_p, p_n = 5.0e5, 5.2e5
    m = Measurement(0.1 + 1e-4, 0.0, 0.0, p_p, p_n)
    ctrl.reset(m, ref)
    modes = []
    for k in range(8):
        ctrl.step(k * 1e-3, m, ref)
        modes.append(ctrl.monitor()[0])
    # the test holds from sample 0: the fifth sample in a row switches
    assert modes == [MODE_POSITION] * 4 + [MODE_PRESSURE] * 4
    # a measured position that wanders more than still_travel restarts the window
    ctrl = supervisor(bench, model, still_time=0.005, still_travel=10e-6)
    ctrl.reset(m, ref)
    for k in range(8):
        y = 0.1 + 1e-4 + (15e-6 if k == 3 else 0.0)
        ctrl.step(k * 1e-3, m._replace(y=y), ref)
        modes.append(ctrl.monitor()[0])
    assert modes[8:] == [MODE_POSITION] * 8  # 0-2, then 3, then 4-7: never 5 in a row


@pytest.mark.parametrize("f0, moved", [(10.0, False), (-80.0, True), (110.0, True)])
def test_the_held_force_lies_in_the_assumed_band_with_the_sum_kept(bench, model, f0, moved):
    ctrl = supervisor(bench, model, still_time=0.001, hold_force=30.0)
    ref = Reference(0.0, 0.0, 0.0, 0.0)
    p_p = 5.0e5
    # the pressure in N that gives F = f0 with p_P
    p_n = (bench.cylinder.area_p * p_p - bench.external_force - f0) / bench.cylinder.area_n
    m = Measurement(0.0, 0.0, 0.0, p_p, p_n)
    ctrl.reset(m, ref)
    ctrl.step(0.0, m, ref)
    mode, p_p_d, p_n_d = ctrl.monitor()
    assert mode == MODE_PRESSURE
    f0, f1 = force(bench, p_p, p_n), force(bench, p_p_d, p_n_d)
    c = bench.cylinder
    if moved:
        assert abs(f1) == pytest.approx(30.0, rel=1e-9) and np.sign(f1) == np.sign(f0)
        # equal and opposite force shifts: S_P dp_P = -S_N dp_N
        assert c.area_p * (p_p_d - p_p) == pytest.approx(-c.area_n * (p_n_d - p_n), rel=1e-9)
    else:
        assert force(bench, p_p, p_n) == pytest.approx(f0) and (p_p_d, p_n_d) == (p_p, p_n)


def test_it_brakes_when_the_carriage_leaves_y_stop_while_held(bench, model):
    ctrl = supervisor(bench, model, still_time=0.001, brake_travel=0.1e-3)
    ref = Reference(0.0, 0.0, 0.0, 0.0)
    m = Measurement(0.0, 0.0, 0.0, 5e5, 5.2e5)
    ctrl.reset(m, ref)
    ctrl.step(0.0, m, ref)
    ctrl.step(1e-3, m._replace(y=0.09e-3), ref)
    assert ctrl.monitor()[0] == MODE_PRESSURE
    ctrl.step(2e-3, m._replace(y=0.11e-3), ref)
    assert ctrl.monitor()[0] == MODE_POSITION


def test_its_thresholds_are_checked(bench, model):
    with pytest.raises(ParameterError, match="brake_travel"):
        supervisor(bench, model, brake_travel=1e-5, still_travel=2e-5)
    with pytest.raises(ParameterError, match="hold_force"):
        supervisor(bench, model, hold_force=-1.0)


@pytest.mark.slow
def test_a_python_law_under_it_runs_as_the_compiled_one(bench, model):
    class Wrapped:
        def __init__(self):
            self.law = PositionTracking(bench, model)

        def reset(self, m, r):
            self.law.reset(m, r)

        def step(self, t, m, r):
            return self.law.step(t, m, r)

    traj = load_scenario("robust-switching").trajectory
    traj = pn.Trajectory(traj.start_position, traj.moves[:1], 3.5, traj.max_speed,
                         traj.half_stroke)
    compiled = pn.simulate(bench, supervisor(bench, model), trajectory=traj)
    generic = pn.simulate(bench, RobustSwitching(Wrapped(), bench=bench, model=model,
                                                 sample_time=1e-3), trajectory=traj)
    assert generic.info["path"] == "generic"
    assert (compiled["ctrl_mode"] == 1).any()
    for name in ("y", "p_P", "p_N", "ctrl_mode", "p_P_d"):
        np.testing.assert_array_equal(compiled[name], generic[name])


@pytest.mark.parametrize("change, seed", [({}, 0), ({}, 9),
                                          ({"friction.stribeck_constant": 150}, None)])
def test_where_the_papers_supervisor_runs_away_it_does_not(change, seed):
    """paper-fig10's failing runs (seeds 0 and 9 of the bench chain, two of the five in
    seeds 0 to 59; stribeck_constant 150 with ideal sensors) under the robust supervisor:
    no runaway, no slip while held."""
    for name, runaways in (("paper-fig10", 1), ("robust-switching", 0)):
        scn = load_scenario(name).replace(**change)
        chain = SensorChain.ideal_sensors() if seed is None else scn.sensors.with_seed(seed)
        m = run_scenario(scn.with_sensors(chain)).metrics
        assert len(m["runaways"]) == runaways, name
        if name == "robust-switching":
            assert m["slip_events_after_switch"] == [] and m["slip_events"] == []


# --- the settling supervisor (no-stick-slip) ------------------------------------------

def settle(bench, model, **params):
    from pneumadrive.control.supervisors import SettleSwitching

    return SettleSwitching(PositionTracking(bench, model), sample_time=1e-3, **params)


def test_a_knock_ramps_towards_the_target_and_drops_at_its_peak(bench, model):
    """Stuck 0.1 mm short: after the rest, the force the model predicts ramps towards +y
    (fast, then slowly within slow_band of the peak) and is put back to the centre at
    the peak; a knock that did not move raises the next peak by peak_step."""
    from pneumadrive.control.base import MODE_CORRECTING

    ctrl = settle(bench, model, rest_time=0.005, stop_time=0.002, ramp=10000.0,
                  first_peak=33.0, slow_band=12.0, slow_fraction=0.5, peak_step=8.0)
    ref = Reference(0.0, 0.0, 0.0, 0.0)
    p_n = (bench.cylinder.area_p * 5e5 - bench.external_force) / bench.cylinder.area_n
    m = Measurement(-1e-4, 0.0, 0.0, 5e5, p_n)   # F = 0 at the capture
    ctrl.reset(m, ref)
    forces, modes, peaks = [], [], []
    for k in range(40):
        ctrl.step(k * 1e-3, m, ref)   # the carriage never moves
        mode, p_p_d, p_n_d = ctrl.monitor()
        modes.append(mode)
        forces.append(force(bench, p_p_d, p_n_d))
        peaks.append(float(ctrl._H["peak_pos"]))
    assert modes[:5] == [MODE_PRESSURE] * 5 and modes[5] == MODE_CORRECTING
    # 10 N a sample while below peak - slow_band = 21 N, then 5 N a sample; at the 33 N
    # peak, back to the centre
    np.testing.assert_allclose(forces[5:11], [0.0, 10.0, 20.0, 30.0, 35.0, 0.0], atol=1e-6)
    # after each rest, a knock that did not move raises the next peak by 8 N
    assert list(dict.fromkeys(peaks)) == [33.0, 41.0, 49.0]
    assert max(forces[11:25]) == pytest.approx(45.0, abs=1e-6)  # 0..30 fast, 35, 40, 45


def test_a_knock_ended_by_the_noise_does_not_lower_the_peak(bench, model):
    """One reading 13 um off (more than ``detect``) ends the first knock's ramp at 10 N,
    but the rest after it finds the carriage where it was: that was the noise, not a
    breakaway at 10 N, and the next knock aims at the 33 N peak plus peak_step. (Taking
    that for the breakaway force left 4 runs of 200 above 0.05 mm of static error: their
    knocks restarted low after each such reading and ran out before the carriage moved.)"""
    from pneumadrive.control.base import MODE_CORRECTING

    ctrl = settle(bench, model, rest_time=0.005, stop_time=0.002, ramp=10000.0,
                  first_peak=33.0, slow_band=12.0, slow_fraction=0.5, peak_step=8.0,
                  detect=12e-6)
    ref = Reference(0.0, 0.0, 0.0, 0.0)
    p_n = (bench.cylinder.area_p * 5e5 - bench.external_force) / bench.cylinder.area_n
    still = Measurement(-1e-4, 0.0, 0.0, 5e5, p_n)
    spike = Measurement(-1e-4 + 13e-6, 0.0, 0.0, 5e5, p_n)
    ctrl.reset(still, ref)
    modes, peaks = [], []
    for k in range(30):
        ctrl.step(k * 1e-3, spike if k == 7 else still, ref)
        modes.append(ctrl.monitor()[0])
        peaks.append(float(ctrl._H["peak_pos"]))
    assert modes[5:7] == [MODE_CORRECTING] * 2 and modes[7] == MODE_CORRECTING
    assert peaks[7] == pytest.approx(10.0)   # the ramp stopped where the reading jumped
    # the rest saw no travel: the peak goes back to the one aimed at, raised, and the
    # next knock that does not move raises it again (was 33, 10, 18, 26)
    assert list(dict.fromkeys(peaks)) == pytest.approx([33.0, 10.0, 41.0, 49.0])


def test_a_move_from_a_hold_is_preloaded_towards_it_then_handed_to_position_control(
        bench, model):
    """preload = 0.8: when v_d turns positive after a hold whose knocks learnt a 33 N
    breakaway force towards +y, the pressure loop first aims at 0.8 x 33 N towards the
    move; once the carriage has moved ``detect`` (or after preload_time), position
    control takes over. Without preload, position control at once."""
    from pneumadrive.control.base import MODE_CORRECTING

    p_n = (bench.cylinder.area_p * 5e5 - bench.external_force) / bench.cylinder.area_n
    still = Measurement(-1e-4, 0.0, 0.0, 5e5, p_n)   # F = 0 at the capture
    rest, move = Reference(0.0, 0.0, 0.0, 0.0), Reference(0.0, 1e-4, 0.0, 0.0)
    for preload, expected in ((0.8, MODE_CORRECTING), (0.0, MODE_POSITION)):
        ctrl = settle(bench, model, rest_time=0.005, stop_time=0.002, ramp=10000.0,
                      first_peak=33.0, slow_band=12.0, slow_fraction=0.5, peak_step=8.0,
                      preload=preload, preload_time=0.01, detect=12e-6)
        ctrl.reset(still, rest)
        for k in range(8):   # captured, rested, the first knock ramping (peak 33 N)
            ctrl.step(k * 1e-3, still, rest)
        assert float(ctrl._H["peak_pos"]) == 33.0
        ctrl.step(8e-3, still, move)
        mode, p_p_d, p_n_d = ctrl.monitor()
        assert mode == expected
        if preload:
            assert force(bench, p_p_d, p_n_d) == pytest.approx(0.8 * 33.0, abs=1e-6)
            ctrl.step(9e-3, still, move)   # not moved yet: still preloading
            assert ctrl.monitor()[0] == MODE_CORRECTING
            moved = Measurement(-1e-4 + 13e-6, 0.0, 0.0, 5e5, p_n)
            ctrl.step(10e-3, moved, move)
            assert ctrl.monitor()[0] == MODE_POSITION


@pytest.mark.slow
def test_no_stick_slip_on_the_bench_chain():
    """The strategy of issue 10 item 4 on two seeds of the bench chain: no slip, no
    runaway, the measured static error under 0.05 mm (in all 200 runs, README; seed 8
    was 0.052 mm before a knock ended by the noise stopped lowering the peak), its knocks
    reported apart."""
    scn = load_scenario("no-stick-slip")
    for seed in (0, 8):
        m = run_scenario(scn.with_sensors(scn.sensors.with_seed(seed))).metrics
        assert m["slip_events"] == [] and m["runaways"] == []
        assert m["settling_slip_events"] == [] and m["slip_events_after_switch"] == []
        assert m["mean_static_error_measured_m"] < 0.05e-3
        assert len(m["correction_moves"]) > 0
        # the preloaded moves: below position control alone on the same seed
        fig9 = run_scenario(load_scenario("paper-fig9").with_sensors(
            scn.sensors.with_seed(seed))).metrics
        assert m["max_dynamic_error_measured_m"] < fig9["max_dynamic_error_measured_m"]


def test_no_stick_slip_with_exact_measurements():
    """With ideal sensors (the controller reads the plant exactly; the friction is still
    unknown to it): no slip, the static error under 0.05 mm, the dynamic error below
    position control alone's."""
    fig9 = run_scenario(load_scenario("paper-fig9").with_sensors(SensorChain.ideal_sensors()))
    m = run_scenario(load_scenario("no-stick-slip").with_sensors(
        SensorChain.ideal_sensors())).metrics
    assert m["slip_events"] == [] and m["runaways"] == [] and m["micro_slip_events"] == []
    assert m["mean_static_error_m"] < 0.05e-3
    assert m["max_dynamic_error_m"] < fig9.metrics["max_dynamic_error_m"]
