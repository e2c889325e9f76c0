"""Calibration, first part: recordings read and checked, the friction test's force
balance on constructed data, seal friction recovered from synthetic tests, and fitted to
the real friction tests in tests/data/friction-tests (a bound that fails if the pressure dependence is
dropped)."""

import gzip
from pathlib import Path

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.calibration.friction_tests import (SealFriction, breakaway_peaks,
                                                    fit_friction_tests, friction_samples,
                                                    leave_one_pressure_out, motion)
from pneumadrive.calibration.recording import check_commands, read_recording
from pneumadrive.errors import ParameterError

#: the shipped friction tests (CC0, their README beside them)
REAL = Path(__file__).parent / "data" / "friction-tests"
ATM = 101325.0


@pytest.fixture(scope="module")
def rig():
    """The shipped tests' rig: 25.7 mm bore, light piston, no viscous term of the bench."""
    return pn.default_bench().replace(**{
        "cylinder.bore": "25.7 mm", "cylinder.rod_diameter": "8 mm", "load.mass": "0.1 kg",
        "load.viscous_friction": 0.0, "supply.atmospheric_pressure": f"{ATM} Pa"})


def _write(path, header, rows):
    text = ",".join(header) + "\n" + "\n".join(",".join(str(x) for x in r) for r in rows) + "\n"
    if path.suffix == ".gz":
        path.write_bytes(gzip.compress(text.encode()))
    else:
        path.write_text(text)
    return path


HEADER = ["t [s]", "y_meas [m]", "p_P_meas [Pa]", "F_ext_meas [N]", "y_d [m]"]


def _rows(n=50):
    return [[0.01 * i, 1e-3 * i, 3e5, 10.0, 0.0] for i in range(n)]


# --- reading -------------------------------------------------------------------------------

def test_a_friction_test_is_read_in_si_units_gzipped_or_not(tmp_path):
    plain = read_recording(_write(tmp_path / "a.csv", HEADER, _rows()))
    packed = read_recording(_write(tmp_path / "a.csv.gz", HEADER, _rows()))
    assert plain.kind == packed.kind == "friction" and packed.name == "a"
    assert set(plain.signals) == {"y_meas", "p_P_meas", "F_ext_meas"}  # y_d ignored
    for name in plain.signals:
        np.testing.assert_array_equal(plain[name], packed[name])
    assert plain.duration == pytest.approx(0.49)


def test_a_drive_recording_is_recognised_and_its_commands_checked(tmp_path):
    rows = [[0.001 * i, 0.5, -0.5, 0.0] for i in range(30)]
    rows[7][1] = 12.0
    rec = read_recording(_write(tmp_path / "d.csv", ["t [s]", "u_P [V]", "u_N [V]",
                                                     "y_meas [m]"], rows))
    assert rec.kind == "drive"
    with pytest.raises(ParameterError, match=r"d.csv: line 9, column 'u_P \[V\]': 12 V is "
                                             r"outside the valve's range \[-10, 10\] V"):
        check_commands(rec, 10.0)


@pytest.mark.parametrize("header, rows, message", [
    (["t [s]", "y_meas [m]", "p_P_meas [Pa]"], _rows(), "neither a drive recording"),
    (["t [s]", "y_meas [mm]", "p_P_meas [Pa]", "F_ext_meas [N]"], _rows(),
     r"column 'y_meas \[mm\]': the unit must be \[m\]"),
    (["t [s]", "Y_meas [m]", "p_P_meas [Pa]", "F_ext_meas [N]"], _rows(),
     r"did you mean 'y_meas \[m\]'"),
    (["time [s]", "y_meas [m]", "p_P_meas [Pa]", "F_ext_meas [N]"], _rows(),
     r"no column 't \[s\]'"),
    (["t [s]", "y_meas", "p_P_meas [Pa]", "F_ext_meas [N]"], _rows(),
     r"column 2 'y_meas' has no unit"),
    (HEADER, _rows()[:5] + [[0.04, 1e-3, 3e5, 10.0, 0]] + _rows()[6:], r"line 7: the time "
     r"repeats 0.04 s"),
    (HEADER, _rows()[:5] + [[0.01, 1e-3, 3e5, 10.0, 0]] + _rows()[6:], r"line 7: the time "
     r"goes back from 0.04 s"),
    (HEADER, _rows()[:3] + [[0.03, "abc", 3e5, 10.0, 0]] + _rows()[4:],
     r"line 5, column 'y_meas \[m\]': 'abc' is not a number"),
    (HEADER, _rows()[:3] + [[0.03, "nan", 3e5, 10.0, 0]] + _rows()[4:],
     r"line 5, column 'y_meas \[m\]': 'nan'; a recording holds finite numbers only"),
    (HEADER, _rows(10), r"10 samples; a recording needs at least 20"),
    (HEADER, _rows()[:3] + [[0.03, 0.0, -1.0, 10.0, 0]] + _rows()[4:],
     r"line 5, column 'p_P_meas \[Pa\]': -1 Pa; pressures are absolute"),
])
def test_a_bad_recording_is_one_line_naming_the_file_and_what_is_allowed(
        tmp_path, header, rows, message):
    path = _write(tmp_path / "bad.csv", header, rows)
    with pytest.raises(ParameterError, match=message) as err:
        read_recording(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_a_folder_or_an_empty_file_is_refused(tmp_path):
    with pytest.raises(ParameterError, match="a folder"):
        read_recording(tmp_path)
    (tmp_path / "e.csv").write_text("")
    with pytest.raises(ParameterError, match="empty"):
        read_recording(tmp_path / "e.csv")


# --- the force balance ------------------------------------------------------------------------

def test_motion_is_exact_for_a_quadratic_on_irregular_samples():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.uniform(0.002, 0.02, 400))
    y = 0.01 + 0.05 * t - 0.3 * t**2
    v, a = motion(t, y)
    np.testing.assert_allclose(v, 0.05 - 0.6 * t, atol=1e-9)
    np.testing.assert_allclose(a, -0.6, atol=1e-7)


def test_the_force_balance_leaves_the_friction_of_constructed_data(tmp_path):
    """Both chambers, a rod, mass and viscous terms: F_f = S_P p_P - S_N p_N - P_atm
    (S_P - S_N) - F_ext - M a - b v, with the motion a quadratic (exact estimates)."""
    bench = pn.default_bench().replace(**{"load.mass": "3 kg", "load.viscous_friction": 40.0})
    c, atm = bench.cylinder, bench.supply.atmospheric_pressure
    t = np.linspace(0.0, 1.0, 300)
    y = 0.02 * t + 0.1 * t**2
    v, a = 0.02 + 0.2 * t, 0.2
    p_p, p_n = 4e5 + 1e5 * t, 3e5 - 5e4 * t
    friction = 30.0 + 5.0 * t
    f_ext = (c.area_p * p_p - c.area_n * p_n - atm * (c.area_p - c.area_n)
             - bench.load.mass * a - bench.load.viscous_friction * v - friction)
    rows = np.stack([t, y, p_p, p_n, f_ext], axis=1)
    rec = read_recording(_write(tmp_path / "b.csv", ["t [s]", "y_meas [m]", "p_P_meas [Pa]",
                                                     "p_N_meas [Pa]", "F_ext_meas [N]"],
                                [[repr(float(x)) for x in r] for r in rows]))
    got = friction_samples(rec, bench)
    np.testing.assert_allclose(got.friction, friction, atol=1e-6)
    np.testing.assert_allclose(got.gauge_p, p_p - atm)


def test_a_missing_chamber_column_is_the_atmosphere(tmp_path, rig):
    rec = read_recording(_write(tmp_path / "v.csv", ["t [s]", "y_meas [m]", "F_ext_meas [N]"],
                                [[0.01 * i, 0.0, -2.0] for i in range(30)]))
    got = friction_samples(rec, rig)
    np.testing.assert_allclose(got.gauge_p, 0.0)
    np.testing.assert_allclose(got.friction, 2.0, atol=1e-9)


# --- seal friction recovered ------------------------------------------------------------------

TRUE = SealFriction(static_force_pos=9.0, static_gain_pos_p=2.0e-5, static_gain_pos_n=0.0,
                    static_force_neg=11.0, static_gain_neg_p=3.0e-5, static_gain_neg_n=0.0,
                    coulomb_force_pos=4.0, coulomb_gain_pos_p=0.8e-5, coulomb_gain_pos_n=0.0,
                    coulomb_force_neg=6.0, coulomb_gain_neg_p=1.2e-5, coulomb_gain_neg_n=0.0,
                    stribeck_constant=150.0, viscous_friction=20.0)


def _synthetic_test(path, model, gauge, rig, seed):
    """A test machine's triangle-ish motion (+-20 mm, 30 mm/s, rounded reversals) on the
    rig, with a stick at each reversal until the breakaway force is reached, sampled
    irregularly, with load-cell noise."""
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.005, 0.015, 6000))
    phase = 2 * np.pi * t / 3.0
    y = 0.02 * np.sin(phase) + 0.002 * np.sin(3 * phase)
    v = np.gradient(y, t)
    f = model.sliding(np.where(v == 0, 1e-9, v), gauge, 0.0)
    # near each reversal the carriage sticks: friction ramps to the breakaway force
    turn = np.abs(v) < 2e-3
    s_next = np.sign(np.gradient(v, t))
    fs = np.where(s_next > 0, model.static(1, gauge, 0.0), model.static(-1, gauge, 0.0))
    f = np.where(turn, s_next * fs * (1 - np.abs(v) / 2e-3) + f * np.abs(v) / 2e-3, f)
    c = rig.cylinder
    f_ext = c.area_p * gauge - f + rng.normal(0, 0.05, t.size)
    rows = np.stack([t, y, np.full(t.size, gauge + ATM), f_ext], axis=1)
    return read_recording(_write(path, ["t [s]", "y_meas [m]", "p_P_meas [Pa]",
                                        "F_ext_meas [N]"], [[repr(float(x)) for x in r] for r in rows]))


def test_seal_friction_is_recovered_from_synthetic_tests_at_four_pressures(tmp_path, rig):
    recs = [_synthetic_test(tmp_path / f"s{b}.csv", TRUE, b * 1e5, rig, b) for b in (1, 3, 5, 7)]
    fit = fit_friction_tests(recs, rig)
    for name in ("coulomb_force_pos", "coulomb_force_neg", "coulomb_gain_pos_p",
                 "coulomb_gain_neg_p"):
        assert fit.estimates[name].value == pytest.approx(getattr(TRUE, name), rel=0.1), name
    for side in ("pos", "neg"):  # the breakaway line at mid pressure
        got = fit.model.static(1 if side == "pos" else -1, 4e5, 0.0)
        want = TRUE.static(1 if side == "pos" else -1, 4e5, 0.0)
        assert got == pytest.approx(want, rel=0.1), side
    assert set(fit.unpinned()) == {f"{k}_gain_{s}_n" for k in ("static", "coulomb")
                                   for s in ("pos", "neg")}
    assert all("vented" in why for why in fit.unpinned().values())


# --- the real tests ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def oring():
    return [read_recording(REAL / f"O-ring257_{b}bar.csv") for b in (1, 3, 5, 7)]


def test_the_real_o_ring_friction_grows_with_pressure_and_the_fit_sees_it(oring, rig):
    fit = fit_friction_tests(oring, rig)
    for side in ("pos", "neg"):
        gain = fit.estimates[f"coulomb_gain_{side}_p"]
        assert gain.pinned and gain.value > 3 * gain.stderr > 0  # significant growth
    # a pressure-free model (the gains at zero) is much worse on the sliding samples
    flat = SealFriction(**{**fit.model.as_dict(),
                           **{k: 0.0 for k in fit.model.as_dict() if "gain" in k}})
    v = np.concatenate([t.v for t in fit.tests])
    gp = np.concatenate([t.gauge_p for t in fit.tests])
    f = np.concatenate([t.friction for t in fit.tests])
    keep = np.abs(v) > 2e-3
    flat_rms = np.sqrt(np.mean((flat.sliding(v[keep], gp[keep], 0.0) - f[keep]) ** 2))
    assert fit.rms_sliding < 0.5 * flat_rms
    assert len(fit.breakaways) > 40


@pytest.mark.slow
def test_the_o_ring_at_each_pressure_is_predicted_from_the_other_three(oring, rig):
    rows = leave_one_pressure_out(oring, rig)
    assert len(rows) == 8
    assert max(abs(r["error"]) for r in rows) < 0.2  # 14.9 % measured here


@pytest.mark.slow
def test_the_stick_seal_and_lugre_models_are_compared_and_the_held_out_pressure_decides(
        oring, rig, tmp_path):
    """Both fitted the same way; the stick model, refitted with its own constant forces
    (not the seal fit with its gains zeroed), predicts a held-out pressure three times
    worse than seal friction; calibration.json carries the comparison."""
    from pneumadrive.calibration.friction_tests import compare_friction_models

    models = compare_friction_models(oring, rig)
    stick, seal = models["stick"], models["seal"]
    assert seal["parameters"] == stick["parameters"] + 4  # a gain a direction and force
    assert seal["rms_sliding_n"] < stick["rms_sliding_n"]
    assert seal["aic"] < stick["aic"] and seal["bic"] < stick["bic"]
    assert seal["held_out_worst_error"] < 0.2 < 2 * seal["held_out_worst_error"] < \
        stick["held_out_worst_error"]
    assert models["preferred"] == "seal" and models["preferred_by"] == "the held-out pressures"
    # LuGre (a bristle, constant forces): it slides closer than the stick model (measured
    # 1.09 against 1.55 N RMS) but, as pressure-blind, predicts a held-out pressure no
    # better (42 % against 47 %; seal friction 15 %)
    lugre = models["lugre"]
    assert lugre["parameters"] == stick["parameters"] + 2
    assert lugre["rms_sliding_n"] < stick["rms_sliding_n"]
    assert lugre["held_out_worst_error"] > 2 * seal["held_out_worst_error"]
    cal = pn.calibrate(oring, bench=rig, progress=False, figures=False)
    assert cal.to_json()["friction_models"]["preferred"] == "seal"


@pytest.mark.slow
def test_lugre_is_recovered_from_a_friction_test_it_made(rig):
    """A friction test made by LuGre (its bristle equation integrated by scipy's LSODA
    to 1e-10, a sine of 10 mm at 0.25 Hz, both chambers vented), fitted from the stick
    model's fit: the forces within 3 %, the Stribeck constant within 15 %, the bristle's
    stiffness within 10 %. Its damping sigma1 is pinned only within a factor of three
    (measured 148 for 300 N s/m: the velocity is estimated from the position, which
    blurs the reversals where sigma1 acts), and sigma2 trades with F_c and c at these
    speeds: neither is asserted closer."""
    from scipy.integrate import solve_ivp

    from pneumadrive.calibration.friction_tests import fit_lugre_tests
    from pneumadrive.calibration.recording import Recording

    true = {"static_force_pos": 40.0, "static_force_neg": 35.0, "coulomb_force_pos": 25.0,
            "coulomb_force_neg": 22.0, "stribeck_constant": 80.0, "s2": 5.0,
            "bristle_stiffness": 2e5, "bristle_damping": 300.0}

    def level(v):
        side = "pos" if v >= 0 else "neg"
        fc, fs = true[f"coulomb_force_{side}"], true[f"static_force_{side}"]
        return fc + (fs - fc) * np.exp(-true["stribeck_constant"] * abs(v))

    amplitude, w = 0.01, 2 * np.pi * 0.25

    def rate(t, z):
        v = amplitude * w * np.cos(w * t)
        return [v - true["bristle_stiffness"] * abs(v) * z[0] / level(v)]

    t = np.arange(16001) * 1e-3
    z = solve_ivp(rate, (0, 16), [0.0], t_eval=t, rtol=1e-10, atol=1e-14, method="LSODA").y[0]
    v = amplitude * w * np.cos(w * t)
    dz = np.array([rate(a, [b])[0] for a, b in zip(t, z)])
    force = true["bristle_stiffness"] * z + true["bristle_damping"] * dz + true["s2"] * v
    accel = -amplitude * w * w * np.sin(w * t)
    f_ext = -force - rig.load.mass * accel - rig.load.viscous_friction * v
    rec = Recording(path=Path("lugre.csv"), kind="friction", t=t,
                    signals={"y_meas": amplitude * np.sin(w * t), "F_ext_meas": f_ext})
    fit = fit_lugre_tests([rec], rig)
    for name in ("static_force_pos", "static_force_neg", "coulomb_force_pos",
                 "coulomb_force_neg"):
        assert fit.values[name] == pytest.approx(true[name], rel=0.03), name
    assert fit.values["stribeck_constant"] == pytest.approx(80.0, rel=0.15)
    assert fit.values["bristle_stiffness"] == pytest.approx(2e5, rel=0.10)
    assert 100.0 < fit.values["bristle_damping"] < 900.0
    assert fit.rms < 0.01 * 40.0
