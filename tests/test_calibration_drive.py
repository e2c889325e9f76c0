"""Calibration to drive recordings: the parts checked against what they must give (the
spools' history, the replay on the true bench, the mass from the momentum balance),
parameter recovery from recordings the tool made on a bench of its own, the command
line end to end, and the bad inputs."""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.calibration import drive as D
from pneumadrive.calibration.recording import Recording
from pneumadrive.cli.commands import main
from pneumadrive.errors import ParameterError

FRICTION = Path(__file__).parent / "data" / "friction-tests"


def _true_bench():
    """A drive that differs from the built-in bench in every fitted parameter."""
    b = pn.default_bench()
    f, c = b.friction, b.cylinder
    return b.replace(**{
        "load.mass": b.load.mass * 1.1, "load.viscous_friction": 84.0,
        "friction.static_force_pos": f.static_force_pos * 1.15,
        "friction.static_force_neg": f.static_force_neg * 0.9,
        "friction.coulomb_force_pos": f.coulomb_force_pos * 1.1,
        "friction.coulomb_force_neg": f.coulomb_force_neg * 0.92,
        "friction.stribeck_constant": f.stribeck_constant * 1.25,
        "cylinder.dead_volume_p": c.dead_volume_p * 1.15,
        "cylinder.dead_volume_n": c.dead_volume_n * 0.85})


def _recording(scenario: str, bench, *, seed: int = 0, name=None) -> Recording:
    scn = dataclasses.replace(pn.load_scenario(scenario), bench=bench)
    scn = scn.with_sensors(scn.sensors.with_seed(seed))
    r = pn.run_scenario(scn).result
    return Recording(path=Path(f"{name or scenario}.csv"), kind="drive", t=np.asarray(r.t),
                     signals={k: np.asarray(r[k]) for k in
                              ("u_P", "u_N", "y_meas", "p_P_meas", "p_N_meas")})


@pytest.fixture(scope="module")
def truth():
    bench = _true_bench()
    return bench, [_recording("paper-fig9", bench), _recording("calibration-moves", bench)]


def test_the_spools_history_is_the_plants_spool(truth):
    bench, (rec, _) = truth
    scn = dataclasses.replace(pn.load_scenario("paper-fig9"), bench=bench)
    r = pn.run_scenario(scn).result
    u = np.stack([r["u_P"], r["u_N"]], axis=1)
    starts = np.arange(0, u.shape[0], 1000)
    s = D.spools_at(bench, u, starts, 1e-3, scn.substeps)
    # the plant splits a step at a friction event, and Runge-Kutta's steps split in two
    # are not the one step spools_at takes: the difference (RK4's truncation on a 200 Hz
    # spool) decays with the spool over a few ms. Exact where no event came in the 20 ms
    # before a start, within that truncation where one did
    times = np.array([e.t for e in r.events])
    split = np.array([np.any((times < k * 1e-3) & (times > k * 1e-3 - 0.02)) for k in starts])
    assert split.sum() <= 5
    for side, name in ((0, "x_P"), (1, "x_N")):
        np.testing.assert_allclose(s[~split, side, 0], r[name][starts[~split]], atol=1e-9)
        np.testing.assert_allclose(s[split, side, 0], r[name][starts[split]], rtol=1e-3,
                                   atol=1e-6)


def test_a_window_restarted_from_the_true_state_replays_the_run(truth):
    """With the true state at each window's start (ideal sensors' readings), the replay
    is the run itself: the plant and the recorded commands agree to round-off."""
    bench, _ = truth
    scn = dataclasses.replace(pn.load_scenario("paper-fig9"), bench=bench)
    r = pn.run_scenario(scn.with_sensors(pn.SensorChain.ideal_sensors())).result
    rec = Recording(path=Path("ideal.csv"), kind="drive", t=np.asarray(r.t),
                    signals={"u_P": r["u_P"], "u_N": r["u_N"], "y_meas": r["y"],
                             "p_P_meas": r["p_P"], "p_N_meas": r["p_N"]})
    ideal = pn.SensorChain.ideal_sensors()
    rp = D.prepare(rec, bench, ideal, window=0.5)
    # the true velocity at each start, where the estimate may miss it
    rp.restart = [q._replace(v=float(r["v"][i])) for q, i in zip(rp.restart, rp.starts)]
    out = D.predict(rp, bench, ideal, substeps=scn.substeps)
    window = rp.window_of
    worst = {name: np.array([np.max(np.abs(out[name] - r[true])[window == w])
                             for w in range(rp.starts.size)])
             for name, true in (("y_meas", "y"), ("p_P_meas", "p_P"), ("p_N_meas", "p_N"))}
    # the start's pressures come from a local fit (exact to a fraction of a pascal), and
    # a stop that grazes the band's edge turns that into a slip or not (2 windows of 80
    # here): the others replay the run to a micrometre and a pascal, most to round-off
    assert np.mean(worst["y_meas"] < 1e-6) >= 0.9 and np.median(worst["y_meas"]) < 1e-9
    for name in ("p_P_meas", "p_N_meas"):
        assert np.mean(worst[name] < 1.0) >= 0.9, name


def test_the_velocity_reading_is_the_chains_velocity_stage():
    """The fit's model of v_meas (the potentiometer's slope times v, low-passed exactly
    for an input linear between samples, then the A/D) against the chain itself, stepped
    with one Runge-Kutta step a sample (where the chain advances its stage at the
    samples too): equal to the bit."""
    b = pn.default_bench()
    chain = pn.SensorChain().with_changes(pressure_precision=0.0, position_precision=0.0,
                                          velocity_noise=0.0)
    d = pn.Drive(b, sensors=chain, substeps=1)
    u = 3.0 * np.sin(2 * np.pi * 1.5 * np.arange(2000) * 1e-3)
    readings, ys, vs = [d.measurement.v], [d.state["y"]], [d.state["v"]]
    for c in u:
        readings.append(d.step(c, -c).v)
        ys.append(d.state["y"])
        vs.append(d.state["v"])
    model = D._Chain.of(D._quiet(chain), b.cylinder.stroke)
    assert np.max(np.abs(readings)) > 0.3
    np.testing.assert_array_equal(model.velocity(np.array(ys), np.array(vs), readings[0],
                                                 1e-3), readings)


def test_a_recorded_velocity_is_fitted_and_scored(truth):
    """v_meas, where recorded, is one more fitted signal: replayed on the true bench it
    follows the recording (the median within the channel's noise) and the residuals name
    it."""
    bench, _ = truth
    scn = dataclasses.replace(pn.load_scenario("paper-fig9"), bench=bench)
    r = pn.run_scenario(scn).result
    rec = Recording(path=Path("with-v.csv"), kind="drive", t=np.asarray(r.t),
                    signals={k: np.asarray(r[k]) for k in
                             ("u_P", "u_N", "y_meas", "v_meas", "p_P_meas", "p_N_meas")})
    chain = D._quiet(pn.SensorChain())
    rp = D.prepare(rec, bench, chain)
    assert rp.signals == ("y_meas", "p_P_meas", "p_N_meas", "v_meas")
    out = D.predict(rp, bench, chain, substeps=scn.substeps)
    miss = np.abs(out["v_meas"] - rec["v_meas"])
    noise = pn.SensorChain().velocity_noise
    assert np.median(miss) < 1.5 * noise and np.mean(miss < 5 * noise) > 0.95
    _, raw = D._residuals([rp], bench, chain, scn.substeps)
    assert set(D._summary([rp], raw)["with-v"]) == {"y_meas", "p_P_meas", "p_N_meas",
                                                    "v_meas"}


def test_an_estimate_stopped_at_its_bound_is_not_called_pinned(truth):
    """Bounds that exclude the drive's value (dead volume P 1.15e-4 m^3, bounds up to
    1.05e-4): the fit ends on the bound, and calibration.json says so by name."""
    bench, (rec, _) = truth
    short = Recording(path=Path("short.csv"), kind="drive", t=rec.t[:8000],
                      signals={k: v[:8000] for k, v in rec.signals.items()})
    cal = pn.calibrate([short], free=["cylinder.dead_volume_p=0.9e-4 m^3:1.05e-4 m^3"],
                       progress=False, figures=False)
    e = cal.estimates["cylinder.dead_volume_p"]
    assert e["estimate"] == pytest.approx(1.05e-4, rel=1e-4)
    assert not e["pinned"] and "stopped at its upper bound" in e["why_not_pinned"]
    assert "cylinder.dead_volume_p" in cal.summary()


def test_the_force_balance_gives_the_mechanics_from_any_start(truth):
    """The momentum balance and the breakaways, from the built-in bench and from one
    far off: the same estimates (a least-squares problem without a replay), close to
    the true bench's."""
    bench, recs = truth
    quiet = D._quiet(pn.SensorChain())
    results = []
    for start in (pn.default_bench(), pn.default_bench().replace(**{
            "load.mass": "40 kg", "friction.coulomb_force_pos": "20 N",
            "friction.stribeck_constant": "300 s/m", "load.viscous_friction": 5.0})):
        found, (names, corr) = D.friction_from_force_balance(recs, start, quiet, D.BALANCE)
        results.append(found)
        assert set(names) == set(D.BALANCE) - {"friction.static_force_pos",
                                               "friction.static_force_neg"}
        assert corr.shape == (len(names), len(names))
    tolerance = {"load.mass": 0.01, "load.viscous_friction": 0.05,
                 "friction.coulomb_force_pos": 0.01, "friction.coulomb_force_neg": 0.01,
                 "friction.stribeck_constant": 0.1, "friction.static_force_pos": 0.05,
                 "friction.static_force_neg": 0.05}
    for name, rel in tolerance.items():
        want = D._value_and_unit(bench, name)[0]
        assert results[0][name][0] == pytest.approx(want, rel=rel), name
        assert results[1][name][0] == pytest.approx(results[0][name][0], rel=1e-3), name


@pytest.mark.slow
def test_nine_parameters_are_recovered_from_two_recordings(truth):
    """From the built-in bench, through the bench chain: the tolerances of the issue
    (mass 5 %, stiction and Coulomb forces 10 %, dead volumes 20 %, viscous friction and
    Stribeck constant 30 %)."""
    bench, recs = truth
    start = pn.default_bench().replace(**{"load.viscous_friction": 50.0})
    cal = pn.calibrate(recs, bench=start, progress=False, figures=False)
    tolerance = {"load.mass": 0.05, "load.viscous_friction": 0.3,
                 "friction.stribeck_constant": 0.3, "cylinder.dead_volume_p": 0.2,
                 "cylinder.dead_volume_n": 0.2}
    for name in D.DEFAULT_FREE:
        want = D._value_and_unit(bench, name)[0]
        got = cal.estimates[name]["estimate"]
        assert got == pytest.approx(want, rel=tolerance.get(name, 0.1)), name
    assert cal.converged
    assert set(cal.recordings) == {"paper-fig9", "calibration-moves"}
    fitted = cal.bench
    assert fitted.load.mass == cal.estimates["load.mass"]["estimate"]


@pytest.mark.slow
def test_the_command_line_calibrates_friction_tests_and_writes_the_folder(tmp_path, capsys):
    out = tmp_path / "oring"
    tests = [str(FRICTION / f"O-ring257_{b}bar.csv") for b in (1, 3, 5)]
    args = ["calibrate", *tests, "--validate", str(FRICTION / "O-ring257_7bar.csv"),
            "--bench", str(FRICTION / "rig.toml"), "--out", str(out)]
    assert main(args) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert line.startswith("calibrated 14 parameters") and "not pinned:" in line
    data = json.loads((out / "calibration.json").read_text())
    gain = data["parameters"]["friction.coulomb_gain_neg_p"]
    assert gain["pinned"] and gain["unit"] == "N/Pa" and gain["stderr"] > 0
    assert gain["interval_95"][0] < gain["estimate"] < gain["interval_95"][1]
    assert "friction.coulomb_gain_pos_n" in data["not_pinned"]   # chamber N vented
    assert data["recordings"]["O-ring257_7bar"]["role"] == "validated"
    assert len(data["correlation"]["matrix"]) == len(data["correlation"]["parameters"])
    fitted = pn.Bench.from_dict(__import__("tomllib").loads((out / "bench.toml").read_text()))
    assert fitted.friction.model == "seal"
    predicted = np.genfromtxt(out / "validation" / "O-ring257_7bar.csv", delimiter=",",
                              names=True)
    assert predicted.dtype.names == ("t_s", "F_f_N") and predicted.size > 1000
    assert (out / "friction-curve.png").stat().st_size > 10_000
    assert main(args) == 2                                    # an earlier result: refused
    assert "--overwrite" in capsys.readouterr().err
    assert main(args + ["--overwrite"]) == 0


def _write(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows))
    return path


def test_bad_calibrations_are_one_line_errors(tmp_path, capsys):
    drive = _write(tmp_path / "d.csv", ["t [s]", "u_P [V]", "u_N [V]", "y_meas [m]"],
                   [[0.001 * i, 0.1, -0.1, 0.0] for i in range(2000)])
    friction = FRICTION / "O-ring257_1bar.csv"
    cases = [
        (["calibrate", str(drive), "--out", str(tmp_path / "a")],
         "is fitted on the position and both pressures"),
        (["calibrate", str(drive), str(friction), "--out", str(tmp_path / "b")],
         "mix drive recordings and friction tests"),
        (["calibrate", str(friction), "--free", "load.mass", "--out", str(tmp_path / "c")],
         "a friction test fits the seal model's parameters"),
    ]
    for args, message in cases:
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
        assert not Path(args[-1]).exists()


@pytest.mark.parametrize("spec, message", [
    ("load.mass=20 kg:30 kg", "the starting value 17 kg (the bench's) is outside [20, 30] kg"),
    ("load.mass=30 kg:20 kg", "the low bound 30 kg must be below the high bound 20 kg"),
    ("load.mass=5 kg", "bounds are LO:HI"),
    ("load.weight", "has no numeric parameter 'weight'"),
    ("mass", "not a bench parameter"),
    ("load.mass=1 m:2 m", "load.mass (low bound)"),
])
def test_a_free_parameter_is_checked_before_any_fit(spec, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):
        D.free_parameter(pn.default_bench(), spec)


def test_an_initial_spool_state_is_checked(bench):
    ok = pn.simulate(bench, np.zeros((5, 2)), initial=pn.InitialState(spool_p=(0.5, 1.0, 0.0)))
    assert ok["x_P"][0] == 0.5
    for bad in (11.0, (0.1, 2.0), (0.1, float("nan"), 0.0), "x"):
        with pytest.raises(ParameterError, match="initial.spool_p"):
            pn.simulate(bench, np.zeros((5, 2)), initial=pn.InitialState(spool_p=bad))
