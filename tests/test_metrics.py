"""The metrics on constructed Results whose answers are known by construction: visible
slips, micro-slips and settling slips, slips while held (one that began before the switch
included), runaways, errors on the measured and on the true position, drift and slope."""

import json

import numpy as np
import pytest

from pneumadrive import MetricOptions, compute_metrics
from pneumadrive.results.result import Event, Result

TS = 1e-3


def experiment(n=4000, move_end=1000):
    """A move over [0, 1 s) then a static phase to 4 s at y_d = 0.1 m; the carriage at
    rest on the target, pressures constant, ideal measurement."""
    t = np.arange(n) * TS
    v_d = np.where(np.arange(n) < move_end, 0.1, 0.0)
    y_d = np.where(np.arange(n) < move_end, 0.1 * t - 0.1 * t[move_end] + 0.1, 0.1)
    s = {"y": y_d.copy(), "y_d": y_d, "v_d": v_d, "v": v_d.copy(), "y_meas": y_d.copy(),
         "p_P": np.full(n, 5e5), "p_N": np.full(n, 5e5), "F_a": np.zeros(n),
         "ctrl_mode": np.zeros(n)}
    return t, s


def result(t, s, events=()):
    return Result(t=t, signals=s, units={k: "" for k in s}, events=list(events),
                  sample_time=TS, info={"stiction_band": (-100.0, 100.0)})


def slip(s, t, i0, i1, travel):
    """The carriage slips over samples [i0, i1) by ``travel`` and sticks there; the
    plant's events at the instants between samples."""
    s["y"][i0:] += np.minimum(np.arange(s["y"].size - i0) / (i1 - i0), 1.0) * travel
    return [Event(t[i0] - 0.4 * TS, "breakaway+"), Event(t[i1] - 0.6 * TS, "stick")]


def test_visible_slips_micro_slips_and_settling_are_told_apart():
    t, s = experiment()
    events = (slip(s, t, 1100, 1150, 0.2e-3)     # within the settling time: settling
              + slip(s, t, 2000, 2004, 4e-6)     # 4 um: a micro-slip
              + slip(s, t, 3000, 3040, 0.25e-3))  # a visible slip
    m = compute_metrics(result(t, s, events), MetricOptions(settling_time=0.5))
    assert json.loads(json.dumps(m)) == m  # plain JSON types only (metrics.json)
    assert [e["t"] for e in m["slip_events"]] == [pytest.approx(t[3000] - 0.4 * TS)]
    assert m["slip_events"][0]["travel_m"] == pytest.approx(0.25e-3)
    assert m["slip_events"][0]["duration_s"] == pytest.approx(0.040 - 0.2 * TS, abs=1e-9)
    assert [e["travel_m"] for e in m["micro_slip_events"]] == [pytest.approx(4e-6)]
    assert [e["travel_m"] for e in m["settling_slip_events"]] == [pytest.approx(0.2e-3)]
    assert m["slip_events_after_switch"] == [] and m["runaways"] == []
    # the static error: 0 until the first slip, 0.2 mm, 0.204 mm, then 0.454 mm
    y_err = np.abs(s["y"] - s["y_d"])[1500:]
    assert m["mean_static_error_m"] == pytest.approx(y_err.mean())


def test_the_first_slip_of_each_static_phase_is_timed_from_its_stop():
    """Three static phases (stops at 1, 5 and 8 s); the first has a visible slip 2.0 s
    after its stop (a micro-slip before it does not count), the second one 0.8 s after
    its stop, the third none. The run's first slip is the first phase's, not the
    earliest delay."""
    n = 11000
    t = np.arange(n) * TS
    k = np.arange(n)
    moving = (k < 1000) | ((k >= 4000) & (k < 5000)) | ((k >= 7000) & (k < 8000))
    _, s = experiment(n=n)
    s["v_d"] = np.where(moving, 0.1, 0.0)
    events = (slip(s, t, 2500, 2504, 3e-6) + slip(s, t, 3000, 3040, 0.3e-3)
              + slip(s, t, 5800, 5840, 0.3e-3))
    m = compute_metrics(result(t, s, events), MetricOptions(settling_time=0.5))
    first, second, third = m["static_phases"]
    assert [p["slip_events"] for p in (first, second, third)] == [1, 1, 0]
    assert first["first_slip_after_stop_s"] == pytest.approx(2.0 - 0.4e-3, abs=1e-6)
    assert second["first_slip_after_stop_s"] == pytest.approx(0.8 - 0.4e-3, abs=1e-6)
    assert third["first_slip_after_stop_s"] is None
    assert m["static_phases_without_slip"] == 1
    assert m["first_slip_after_stop_s"] == first["first_slip_after_stop_s"]
    quiet = compute_metrics(result(t, experiment(n=n)[1]), MetricOptions(settling_time=0.5))
    assert quiet["first_slip_after_stop_s"] is None


def test_a_slip_that_began_before_the_switch_and_went_on_counts_as_held():
    t, s = experiment()
    events = slip(s, t, 2000, 2100, 0.1e-3)
    s["ctrl_mode"][2050:] = 1     # the switch came in the middle of the slip
    m = compute_metrics(result(t, s, events))
    assert len(m["slip_events_after_switch"]) == 1
    assert m["runaways"] == []    # 50 um from y_stop: under the 0.3 mm of a runaway
    s2 = experiment()[1]
    events = slip(s2, t, 2000, 2100, 0.1e-3)
    s2["ctrl_mode"][2101:] = 1    # after the stick: not held during the slip
    assert compute_metrics(result(t, s2, events))["slip_events_after_switch"] == []


def test_a_runaway_while_held_reports_when_it_left_and_how_far():
    t, s = experiment()
    s["ctrl_mode"][1500:] = 1
    s["ctrl_mode"][2600:] = 0     # a switch back (eps_back) inside the static phase
    events = slip(s, t, 2000, 2500, 3e-3)
    m = compute_metrics(result(t, s, events))
    (run,) = m["runaways"]
    # y_stop = y at the hold's first sample; 0.3 mm is crossed after a tenth of the slip
    first = 2000 + int(np.floor(0.1 * 500)) + 1
    assert run["t"] == pytest.approx(t[first])
    assert run["travel_m"] == pytest.approx(3e-3)
    assert len(m["slip_events_after_switch"]) == 1
    # a hold during a move is not a static phase's: no runaway
    t, s = experiment()
    s["ctrl_mode"][:500] = 1
    s["y"][:500] += np.linspace(0, 1e-3, 500)
    assert compute_metrics(result(t, s))["runaways"] == []


def test_errors_on_the_measured_and_the_true_position():
    t, s = experiment()
    # a sensor that reads 0.125 mm high, and a controller that zeroes what it reads
    s["y"] = s["y_d"] - 0.125e-3
    s["y"][200] += 1e-3               # one sample of dynamic error
    s["y_meas"] = s["y"] + 0.125e-3
    m = compute_metrics(result(t, s))
    assert m["mean_static_error_m"] == pytest.approx(0.125e-3)
    assert m["mean_static_error_measured_m"] == pytest.approx(0.0, abs=1e-15)
    assert m["max_dynamic_error_m"] == pytest.approx(0.875e-3)
    assert m["max_dynamic_error_measured_m"] == pytest.approx(1e-3)


def test_drift_and_slope_of_a_pressure_ramp():
    t, s = experiment()
    s["p_P"] = 5e5 + 2000.0 * t                          # 2 kPa/s
    s["p_N"] = 5e5 + 300.0 * np.sin(2 * np.pi * 10 * t)  # 10 Hz, averaged out
    m = compute_metrics(result(t, s), MetricOptions(smoothing=0.1))
    assert m["pressure_slope_pa_per_s"] == pytest.approx(2000.0, rel=1e-9)
    # total variation of the smoothed ramp: 2500 samples after settling, 100 a window,
    # 2400 steps of 2 Pa, over t[3999] - t[1500] = 2.499 s
    assert m["pressure_drift_pa_per_s"] == pytest.approx(2400 * 2.0 / 2.499, rel=1e-9)
    assert m["static_phases"][0]["p_N_drift_pa_per_s"] < 1.0


def test_metrics_without_samples_are_null_with_the_reason_not_zero():
    import pneumadrive as pn

    scn = pn.load_scenario("paper-fig10")
    m = pn.run_scenario(scn.replace(**{"metrics.settling_time": "100 s"})).metrics
    assert m["mean_static_error_m"] is None and m["mean_static_error_measured_m"] is None
    assert m["pressure_drift_pa_per_s"] is None
    assert "shorter than metrics.settling_time = 100 s" in m["static_metrics_missing"]
    assert m["max_dynamic_error_m"] > 0  # the moves are still measured
    from pneumadrive.experiments.scenario import build_controller

    still = pn.Trajectory(0.0, [], end=5.0, max_speed=0.5, half_stroke=0.125)
    controller = build_controller(scn, pn.identify(scn.bench)[0])
    m = pn.compute_metrics(pn.simulate(scn.bench, controller, trajectory=still,
                                       sample_time=scn.sample_time, substeps=scn.substeps))
    assert m["max_dynamic_error_m"] is None and m["mean_static_error_m"] is None
    assert m["static_metrics_missing"].startswith("no static phase")
    assert pn.run_scenario(scn).metrics["static_metrics_missing"] is None


def _sequential_statistics(t, y, y_m, y_d, v_d, p_p, p_n, f_a, phases, settle, m, lo, hi):
    """metrics._statistics written as plain loops, sample by sample (what a compiled pass
    did before): the reference the NumPy passes are checked against."""
    dyn = max((abs(y[k] - y_d[k]) for k in range(t.size) if v_d[k] != 0.0), default=0.0)
    dyn_m = max((abs(y_m[k] - y_d[k]) for k in range(t.size) if v_d[k] != 0.0), default=0.0)
    stats = np.zeros((len(phases), 8))
    for q, (i0, i1) in enumerate(phases):
        stats[q, 7] = min(min(hi - f_a[k], f_a[k] - lo) for k in range(i0, i1))
        j0 = min(i0 + settle, i1)
        n = i1 - j0
        if n < 2:
            continue
        ks = range(j0, i1)
        stats[q, 0] = n
        stats[q, 1] = sum(abs(y[k] - y_d[k]) for k in ks)
        stats[q, 2] = sum(abs(y_m[k] - y_d[k]) for k in ks)
        t_mean = sum(t[k] for k in ks) / n
        w = m if n >= m else 1
        for c, p in ((0, p_p), (1, p_n)):
            tv = sum(abs(p[k + w] - p[k]) for k in range(j0, i1 - w))
            stats[q, 3 + c] = tv / w / (t[i1 - 1] - t[j0])
            p_mean = sum(p[k] for k in ks) / n
            stats[q, 5 + c] = (sum((t[k] - t_mean) * (p[k] - p_mean) for k in ks)
                               / sum((t[k] - t_mean) ** 2 for k in ks))
    return dyn, dyn_m, stats


@pytest.mark.parametrize("seed", range(5))
def test_the_statistics_are_the_sample_by_sample_ones(seed):
    """Random signals and phases (one shorter than the settling time, one shorter than
    the smoothing window included): the NumPy passes give what plain loops give."""
    from pneumadrive.results.metrics import _statistics

    rng = np.random.default_rng(seed)
    n = 3000
    t = np.arange(n) * TS
    sig = [rng.standard_normal(n).cumsum() * s for s in (1e-4, 1e-4, 1e-4, 1.0, 1e3, 1e3, 50)]
    y, y_m, y_d, v_d, p_p, p_n, f_a = sig
    v_d = np.where(rng.random(n) < 0.3, v_d, 0.0)
    phases = [(10, 900), (900, 905), (1200, 1260), (1300, 2999)]
    args = (t, y, y_m, y_d, v_d, p_p, p_n, f_a, phases, 50, 100, -40.0, 35.0)
    dyn, dyn_m, stats = _statistics(*args)
    ref = _sequential_statistics(*args)
    assert dyn == ref[0] and dyn_m == ref[1]       # maxima and minima: exact
    assert stats[:, [0, 7]].tolist() == ref[2][:, [0, 7]].tolist()
    np.testing.assert_allclose(stats, ref[2], rtol=1e-9, atol=0.0)


def test_the_metrics_have_the_same_bits_wherever_the_signals_lie():
    """The same signals at other places in memory (each copied to a buffer at another
    offset): the same metrics to the bit (NumPy's pairwise sums group by length only)."""
    t, s = experiment()
    rng = np.random.default_rng(3)
    s["y"] = s["y"] + 1e-4 * rng.standard_normal(t.size)
    s["p_P"] = s["p_P"] + 3e3 * rng.standard_normal(t.size).cumsum() / 50
    a = compute_metrics(result(t, s))
    for offset in (1, 3, 7):
        moved = {}
        for k, v in s.items():
            buf = np.empty(v.size + offset)
            buf[offset:] = v
            moved[k] = buf[offset:]
        assert compute_metrics(result(t, moved)) == a, offset


def test_a_slip_while_held_inside_the_settling_window_is_a_slip_not_settling():
    """Held pressures (ctrl_mode 1) make a breakaway a slip of the cure, even within the
    settling time after the stop: it is not the move settling under position control."""
    t, s = experiment()
    s["ctrl_mode"][1050:] = 1.0                      # held from 1.05 s on
    events = slip(s, t, 1100, 1150, 0.2e-3)          # 0.1 s after the stop
    m = compute_metrics(result(t, s, events), MetricOptions(settling_time=0.5))
    assert m["settling_slip_events"] == []
    assert [e["t"] for e in m["slip_events"]] == [pytest.approx(t[1100] - 0.4 * TS)]
    assert [e["t"] for e in m["slip_events_after_switch"]] == [pytest.approx(t[1100] - 0.4 * TS)]
