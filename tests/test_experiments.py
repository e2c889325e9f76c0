"""The paper's two experiments on the default bench, both controller paths, sensitivity."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.control.base import Measurement, Reference
from pneumadrive.control.model import identify
from pneumadrive.results.metrics import compute_metrics, detect_slips
from pneumadrive.experiments.scenario import build_controller, load_scenario, run_scenario
from pneumadrive.sensing.sensors import SensorChain


IDEAL = SensorChain.ideal_sensors()


@pytest.fixture(scope="module")
def fig9():
    return run_scenario(load_scenario("paper-fig9").with_sensors(IDEAL))


@pytest.fixture(scope="module")
def fig10():
    return run_scenario(load_scenario("paper-fig10").with_sensors(IDEAL))


def _last_phase(result):
    from pneumadrive.results.metrics import static_phases
    return static_phases(result)[-1]


def test_position_control_alone_sticks_and_slips_with_pressures_evolving(fig9):
    m, r = fig9.metrics, fig9.result
    print(f"fig9: {len(m['slip_events'])} slips in static phases, detected "
          f"{len(m['slip_events_detected'])}; drift {m['pressure_drift_pa_per_s']:.0f} Pa/s")
    assert len(m["slip_events"]) >= 2
    assert len(m["slip_events_detected"]) >= 2
    # the pressures keep evolving while the carriage is stuck
    i0, i1 = _last_phase(r)
    stuck = np.zeros(r.t.size, bool)
    stuck[i0:i1] = r["mode"][i0:i1] == 0
    rate = np.abs(np.diff(r["p_P"]))[stuck[:-1]] / r.sample_time
    assert np.median(rate) > 5e3  # Pa/s while v = 0 exactly
    assert m["pressure_drift_pa_per_s"] > 1e4
    assert m["min_stiction_margin_n"] <= 0.0  # the force reaches the band's edge


def test_switching_removes_the_stick_slip_and_holds_the_pressures(fig10):
    m, r = fig10.metrics, fig10.result
    assert m["slip_events"] == [] and m["slip_events_detected"] == []
    assert m["pressure_drift_pa_per_s"] < 100.0
    assert m["min_stiction_margin_n"] > 10.0
    i0, i1 = _last_phase(r)
    assert np.all(r["ctrl_mode"][i0 + 500:i1] == 1)
    np.testing.assert_allclose(r["p_P"][i0 + 500:i1], r["p_P_d"][i0 + 500:i1], atol=50.0)
    # pressures captured at the switch, then held
    assert np.ptp(r["p_P_d"][i0 + 500:i1]) == 0.0


@pytest.mark.parametrize("name,dynamic_mm,static_mm", [("fig9", 1.5, 0.13), ("fig10", 1.65, 0.18)])
def test_errors_within_a_factor_two_of_the_paper(fig9, fig10, name, dynamic_mm, static_mm):
    m = (fig9 if name == "fig9" else fig10).metrics
    dyn, stat = 1e3 * m["max_dynamic_error_m"], 1e3 * m["mean_static_error_m"]
    print(f"{name}: max dynamic {dyn:.3f} mm (paper {dynamic_mm}), mean static {stat:.3f} mm "
          f"(paper {static_mm})")
    assert dynamic_mm / 2 <= dyn <= 2 * dynamic_mm
    assert static_mm / 2 <= stat <= 2 * static_mm


@pytest.mark.slow
def test_builtin_laws_give_the_same_result_on_both_paths():
    for name in ("paper-fig9", "paper-fig10"):
        scn = load_scenario(name)
        a = run_scenario(scn, compiled=True).result
        b = run_scenario(scn, compiled=False).result
        assert a.info["path"] == "compiled" and b.info["path"] == "generic"
        for sig in a.names:
            np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)
        assert a.events == b.events


class PythonLinearising:
    """Eq. 19 written again in plain Python: a user's controller on the generic path."""

    def __init__(self, bench, model, k_y=96000.0, k_v=6800.0, k_a=150.0):
        self.b, self.m = bench, model
        self.k = (k_y, k_v, k_a)

    def reset(self, measurement, reference):
        pass

    def step(self, t, ms: Measurement, r: Reference):
        b, mdl = self.b, self.m
        c = b.cylinder
        krt = b.air.polytropic_index * b.air.gas_constant * b.supply.supply_temperature
        rt = b.air.gas_constant * b.supply.supply_temperature
        vp = c.dead_volume_p + c.area_p * (c.stroke / 2 + ms.y)
        vn = c.dead_volume_n + c.area_n * (c.stroke / 2 - ms.y)
        mass = b.load.mass
        lf3 = (c.area_p * krt / (mass * vp) * (mdl.leakage(ms.p_P) - c.area_p * ms.p_P * ms.v / rt)
               - c.area_n * krt / (mass * vn) * (mdl.leakage(ms.p_N) + c.area_n * ms.p_N * ms.v / rt)
               - b.load.viscous_friction / mass * ms.a)
        k_y, k_v, k_a = self.k
        num = -lf3 + r.j_d - k_a * (ms.a - r.a_d) - k_v * (ms.v - r.v_d) - k_y * (ms.y - r.y_d)
        s = 1.0 if num >= 0 else -1.0
        g = krt / mass * (c.area_p * mdl.gain(ms.p_P, s) / vp + c.area_n * mdl.gain(ms.p_N, -s) / vn)
        u = float(np.clip(num / g, -10, 10))
        return u, -u


def test_a_python_controller_runs_on_the_generic_path_and_matches_the_compiled_law():
    scn = load_scenario("paper-fig9")
    model, _ = identify(scn.bench)
    traj = scn.trajectory
    ours = pn.simulate(scn.bench, PythonLinearising(scn.bench, model), trajectory=traj, duration=4.0)
    builtin = pn.simulate(scn.bench, build_controller(scn, model), trajectory=traj, duration=4.0)
    assert ours.info["path"] == "generic"
    # the same law, evaluated in a different order: equal to rounding, until stick-slip
    # amplifies the rounding; compare over the first move
    k = int(2.5 / 1e-3)
    np.testing.assert_allclose(ours["y"][:k], builtin["y"][:k], atol=1e-9)
    np.testing.assert_allclose(ours["u_P"][:k], builtin["u_P"][:k], atol=1e-6)


def test_without_stiction_position_control_has_no_slip_events():
    scn = load_scenario("paper-fig9").with_sensors(IDEAL)
    b = scn.bench.replace(**{"friction.static_force_pos": 70.0, "friction.static_force_neg": 70.0})
    m = run_scenario(scn.with_bench(b)).metrics
    assert m["slip_events"] == []


@pytest.mark.parametrize("fs,fc", [(90.0, 70.0), (126.0, 70.0), (200.0, 70.0), (300.0, 150.0)])
def test_switching_stays_free_of_slips_over_friction_and_thresholds(fs, fc):
    scn = load_scenario("paper-fig10").with_sensors(IDEAL)
    b = scn.bench.replace(**{"friction.static_force_pos": fs, "friction.static_force_neg": fs,
                             "friction.coulomb_force_pos": fc, "friction.coulomb_force_neg": fc})
    for eps1 in (0.3e-3, 1e-3):
        for eps2 in (1e-3, 3e-3, 10e-3):
            m = run_scenario(scn.with_bench(b).with_controller(eps1=eps1, eps2=eps2)).metrics
            assert m["slip_events"] == [], (fs, fc, eps1, eps2)
            assert m["pressure_drift_pa_per_s"] < 100.0


def test_a_threshold_below_the_stick_error_never_switches():
    """eps1 = 0.1 mm is below the position loop's stick error (~0.13 mm): the supervisor
    cannot switch, and the stick-slip of position control remains (the paper's trade-off
    between static accuracy and stick-slip)."""
    scn = load_scenario("paper-fig10").with_sensors(IDEAL).with_controller(eps1=0.1e-3, eps2=1e-3)
    m = run_scenario(scn).metrics
    assert len(m["slip_events"]) >= 2


def test_slip_detection_from_a_velocity_signal():
    t = np.arange(1000) * 1e-3
    v = np.zeros(1000)
    v[300:320] = 0.01   # a burst after a standstill
    v[330:340] = 0.01   # too soon after the first: not a new standstill
    v[700:720] = -0.01
    assert detect_slips(t, v, 0, 1000, 2e-3, 50) == [pytest.approx(0.3), pytest.approx(0.7)]


def test_metrics_need_a_closed_loop_result(bench):
    r = pn.simulate(bench, np.zeros((10, 2)))
    with pytest.raises(pn.ParameterError, match="closed-loop Result"):
        compute_metrics(r)


def test_a_static_phase_shorter_than_the_detection_window_is_measured():
    """The last static phase may be a few samples long (it crashed with a broadcast
    error): detection averages over what there is."""
    t = np.arange(5) * 1e-3
    assert detect_slips(t, np.array([0.0, 0.0, 0.0, 0.0, 0.1]), 0, 5, 2e-3, 2, window=10) == [4e-3]
    assert detect_slips(t, np.zeros(5), 0, 1, 2e-3, 2, window=10) == []
    scn = load_scenario("paper-fig10").replace(**{"trajectory.end": "26.005 s"})
    m = run_scenario(scn).metrics
    assert m["static_phases"][-1]["t_end"] == 26.005


@pytest.mark.parametrize("seed, runaways, held_slips", [(9, 1, 0), (0, 1, 1)])
def test_the_papers_supervisor_runs_away_on_the_seeds_that_show_it(seed, runaways, held_slips):
    """paper-fig10 through the bench chain: seed 9 runs to eps_back though no slip began
    while held (the breakaway came before the switch sample); seed 0 breaks away while
    held, at 6.16 s, and runs to eps_back too."""
    scn = load_scenario("paper-fig10")
    m = run_scenario(scn.with_sensors(scn.sensors.with_seed(seed))).metrics
    assert len(m["runaways"]) == runaways
    assert len(m["slip_events_after_switch"]) == held_slips
    assert all(r["travel_m"] > 3e-3 for r in m["runaways"])  # eps_back = 10 eps1


def test_the_papers_supervisor_runs_away_with_ideal_sensors_at_stribeck_150():
    scn = load_scenario("paper-fig10").replace(**{"friction.stribeck_constant": 150})
    m = run_scenario(scn.with_sensors(SensorChain.ideal_sensors())).metrics
    assert [round(r["t"], 3) for r in m["runaways"]] == [3.02]
