"""FMUs of the drive and of the controller (FMI 2.0 co-simulation through pythonfmu):
valid by fmpy's checker, and co-simulated through fmpy they are run_scenario's loop.

The co-simulations run in a process of their own (tests/fmu_master.py), as an FMU runs in
a simulation tool: a pythonfmu binary shares its host's interpreter."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.cli.commands import main

pytestmark = pytest.mark.extras

pytest.importorskip("pythonfmu")
fmpy_validation = pytest.importorskip("fmpy.validation")

MASTER = Path(__file__).with_name("fmu_master.py")
COSIM = Path(__file__).with_name("cosim_master.py")
DURATION = 40.0


def _master(*args, timeout=600, stderr=False):
    done = subprocess.run([sys.executable, str(MASTER), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-3000:]
    return (done.stdout, done.stderr) if stderr else done.stdout


def _warm():
    """Compile here what the FMUs run (the Drive's kernels, the controller's), so that the
    FMU processes load them from numba's cache: numba compiling inside a pythonfmu FMU
    may crash its host's garbage collector (README, the FMU's limit)."""
    from pneumadrive.control.base import Measurement, Reference
    from pneumadrive.experiments.scenario import build_controller

    scn = pn.load_scenario("paper-fig10")
    drive = pn.Drive(scn.bench, substeps=scn.substeps, sensors=pn.SensorChain.ideal_sensors())
    m = drive.reset()
    drive.step(0.1, -0.1)
    drive.signals()
    ctrl = build_controller(scn, pn.identify(scn.bench)[0])
    ctrl.reset(m, Reference(0.0, 0.0, 0.0, 0.0))
    ctrl.step(0.0, Measurement(*m), Reference(0.0, 0.0, 0.0, 0.0))


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    _warm()
    folder = tmp_path_factory.mktemp("fmu")
    drive, ctrl = folder / "drive.fmu", folder / "controller.fmu"
    # through the command line, as a user does it
    assert main(["export-fmu", "drive", "paper-fig10", "--sensors", "ideal",
                 "--out", str(drive)]) == 0
    assert main(["export-fmu", "controller", "paper-fig10", "--out", str(ctrl)]) == 0
    return drive, ctrl


@pytest.fixture(scope="module")
def fmus3(tmp_path_factory):
    pytest.importorskip("pythonfmu3")
    folder = tmp_path_factory.mktemp("fmu3")
    drive, ctrl = folder / "drive.fmu", folder / "controller.fmu"
    assert main(["export-fmu", "drive", "paper-fig10", "--sensors", "ideal", "--fmi", "3",
                 "--out", str(drive)]) == 0
    assert main(["export-fmu", "controller", "paper-fig10", "--fmi", "3",
                 "--out", str(ctrl)]) == 0
    return drive, ctrl


@pytest.fixture(scope="module")
def binary(tmp_path_factory):
    """The binary controller FMUs (compiled C, no Python) of paper-fig10, for ideal
    sensors (it reads a_meas) and the bench chain (it runs Levant's differentiator), and
    a drive FMU on the bench chain."""
    if shutil.which("cc") is None and os.environ.get("PNEUMADRIVE_REQUIRE_COMPILER") != "1":
        pytest.skip("no C compiler")
    _warm()
    folder = tmp_path_factory.mktemp("binary")
    out = {"ideal": folder / "c-ideal.fmu", "bench": folder / "c-bench.fmu",
           "drive-bench": folder / "drive-bench.fmu", "ideal3": folder / "c-ideal3.fmu"}
    assert main(["export-fmu", "controller", "paper-fig10", "--binary", "--sensors", "ideal",
                 "--out", str(out["ideal"])]) == 0
    assert main(["export-fmu", "controller", "paper-fig10", "--binary",
                 "--out", str(out["bench"])]) == 0
    assert main(["export-fmu", "drive", "paper-fig10", "--out", str(out["drive-bench"])]) == 0
    assert main(["export-fmu", "controller", "paper-fig10", "--binary", "--fmi", "3",
                 "--sensors", "ideal", "--out", str(out["ideal3"])]) == 0
    return out


@pytest.fixture(scope="module")
def reference():
    scn = pn.load_scenario("paper-fig10").with_sensors(pn.SensorChain.ideal_sensors())
    return pn.run_scenario(scn).result


def test_fmpy_finds_no_problem_and_units_are_si(fmus):
    for path in fmus:
        assert fmpy_validation.validate_fmu(str(path)) == []
    pint = pytest.importorskip("pint")
    ureg = pint.UnitRegistry()
    with zipfile.ZipFile(fmus[0]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    units = {u.get("name"): {k: int(v) for k, v in u.find("BaseUnit").attrib.items()}
             for u in root.iter("Unit")}
    assert {"m", "Pa", "V", "N", "m^3/(s Pa)", "J/(kg K)"} <= set(units)
    symbols = {"[length]": "m", "[mass]": "kg", "[time]": "s", "[temperature]": "K",
               "[current]": "A"}
    for name, exps in units.items():  # pint's dimensions of the same spelling
        dim = ureg(name.replace("^", "**")).dimensionality
        assert {symbols[k]: int(v) for k, v in dim.items()} == exps, name
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    supply = variables["supply.supply_pressure"]
    assert supply.get("causality") == "parameter"
    assert supply.find("Real").get("unit") == "Pa"
    assert float(supply.find("Real").get("start")) == 7e5
    assert variables["mode"].get("variability") == "discrete"  # an Integer output
    assert variables["u_P"].get("causality") == "input"


@pytest.mark.subprocess
@pytest.mark.slow
def test_drive_and_controller_fmus_are_run_scenario(fmus, reference, tmp_path):
    out = tmp_path / "loop.npy"
    _master("loop", fmus[0], fmus[1], DURATION, out)
    rows = np.load(out)
    r = reference
    assert rows.shape[0] == r.t.size
    assert np.max(np.abs(rows[:, 0] - r["y"])) <= 1e-12
    for i, name in ((3, "p_P"), (4, "p_N")):
        assert np.max(np.abs(rows[:, i] - r[name])) <= 1e-6, name
    np.testing.assert_allclose(rows[:, 1], r["v"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rows[:, 6], r["mode"])
    np.testing.assert_allclose(rows[:, 2], r["a"], rtol=0, atol=1e-9)    # Drive.signals()
    np.testing.assert_allclose(rows[:, 5], r["F_a"], rtol=0, atol=1e-6)
    np.testing.assert_allclose(rows[:, 7], r["y_meas"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rows[:-1, 12], r["u_P"][:-1], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(rows[:, 14], r["ctrl_mode"])
    assert 0 < np.count_nonzero(rows[:, 14]) < rows.shape[0]  # the supervisor switched


def _four_equal_runs(drive, ctrl, duration, tmp_path):
    """The pair run, freed and run again, then two pairs side by side (fmu_master.py
    twice): the four runs, checked equal to the bit."""
    out = tmp_path / "twice.npy"
    _master("twice", drive, ctrl, duration, out)
    runs = np.load(out)
    assert runs.shape[0] == 4
    for other in runs[1:]:
        np.testing.assert_array_equal(other, runs[0])
    return runs


@pytest.mark.subprocess
def test_the_fmi2_fmus_instantiate_again_and_side_by_side(fmus, reference, tmp_path):
    """In one process: the drive and controller FMUs run, freed and run again, then two
    pairs side by side, stepped in turn: four runs equal to the bit, and to run_scenario
    (pythonfmu 0.7 released the script module's namespace once per instantiation; the
    second one failed: fmi/slaves.py, pin)."""
    runs = _four_equal_runs(fmus[0], fmus[1], 2.0, tmp_path)
    n = runs.shape[1]
    assert np.max(np.abs(runs[0][:, 0] - reference["y"][:n])) <= 1e-12
    assert np.ptp(runs[0][:, 0]) > 1e-3


def test_the_binary_controller_fmu_is_valid_and_has_no_python(binary):
    from fmpy.validation import validate_fmu

    for key in ("ideal", "bench", "ideal3"):
        assert validate_fmu(str(binary[key])) == []
        with zipfile.ZipFile(binary[key]) as z:
            names = z.namelist()
            md = z.read("modelDescription.xml").decode()
        assert not any(n.endswith(".py") for n in names)
        if key == "ideal3":
            assert 'fmiVersion="3.0"' in md and 'canGetAndSetFMUState="true"' in md
            assert "binaries/x86_64-linux/pneumadrive_controller.so" in names
            assert {"sources/fmi3_controller.c", "sources/buildDescription.xml"} <= set(names)
        else:
            assert "binaries/linux64/pneumadrive_controller.so" in names
            assert "sources/fmi2_controller.c" in names
            assert 'needsExecutionTool="false"' in md and 'canGetAndSetFMUstate="true"' in md
        assert "sources/pneumadrive_controller.c" in names


@pytest.mark.subprocess
@pytest.mark.slow
@pytest.mark.parametrize("chain", ["ideal", "bench"])
def test_the_binary_controller_with_the_drive_fmu_is_run_scenario(binary, fmus, chain,
                                                                   tmp_path):
    """40 s of paper-fig10 co-simulated by fmpy: the C controller FMU with the drive FMU
    gives run_scenario's commands, modes and positions to the bit, on ideal sensors and
    on the bench chain (whose acceleration the C code estimates itself)."""
    out = tmp_path / "loop.npy"
    drive = fmus[0] if chain == "ideal" else binary["drive-bench"]
    _master("loop", drive, binary[chain], DURATION, out)
    rows = np.load(out)
    scn = pn.load_scenario("paper-fig10")
    if chain == "ideal":
        scn = scn.with_sensors(pn.SensorChain.ideal_sensors())
    r = pn.run_scenario(scn).result
    assert rows.shape[0] == r.t.size
    np.testing.assert_array_equal(rows[:, 0], r["y"])
    np.testing.assert_array_equal(rows[:-1, 12], r["u_P"][:-1])
    np.testing.assert_array_equal(rows[:-1, 13], r["u_N"][:-1])
    np.testing.assert_array_equal(rows[:, 14], r["ctrl_mode"])
    assert 0 < np.count_nonzero(rows[:, 14]) < rows.shape[0]


@pytest.mark.subprocess
def test_the_fmi3_fmus_and_the_closed_loop_fmu_instantiate_again(fmus3, closed_loop, tmp_path):
    """The other Python FMUs: the FMI 3.0 pair run, freed, run again and two side by side;
    the closed-loop FMU simulated twice in one process, then two instances side by side,
    all equal to run_scenario's run."""
    _four_equal_runs(fmus3[0], fmus3[1], 1.0, tmp_path)
    _master("closed", closed_loop, 1.0, tmp_path / "closed2.npy", 2)
    runs = np.load(tmp_path / "closed2.npy")
    assert runs.shape[0] == 2 and runs.shape[1] == 1001
    np.testing.assert_array_equal(runs[1], runs[0])
    _master("sidebyside", closed_loop, 1.0, tmp_path / "side.npy")
    side = np.load(tmp_path / "side.npy")
    r = pn.run_scenario("paper-fig10").result
    for run in side:
        np.testing.assert_array_equal(run[:, 0], r["y"][:1001])
        np.testing.assert_array_equal(run[:, 2], r["u_P"][:1001])
        np.testing.assert_array_equal(run[:, 0], runs[0][:, 1])


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_fmi3_binary_controller_with_the_fmi3_drive_is_run_scenario(binary, fmus3,
                                                                         reference, tmp_path):
    out = tmp_path / "loop3.npy"
    _master("loop", fmus3[0], binary["ideal3"], DURATION, out)
    rows = np.load(out)
    assert rows.shape[0] == reference.t.size
    np.testing.assert_array_equal(rows[:, 0], reference["y"])
    np.testing.assert_array_equal(rows[:-1, 12], reference["u_P"][:-1])
    np.testing.assert_array_equal(rows[:, 14], reference["ctrl_mode"])


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_binary_settle_controller_with_the_drive_fmu_is_run_scenario(tmp_path):
    """no-stick-slip (the settle supervisor, the most stateful), bench chain: the binary
    controller FMU with the drive FMU in fmpy gives run_scenario's commands to the bit
    (tests/fmu_master.py follows paper-fig10's trajectory: the master is told the
    scenario)."""
    drive, ctrl = tmp_path / "drive.fmu", tmp_path / "ctrl.fmu"
    assert main(["export-fmu", "drive", "no-stick-slip", "--out", str(drive)]) == 0
    assert main(["export-fmu", "controller", "no-stick-slip", "--binary",
                 "--out", str(ctrl)]) == 0
    out = tmp_path / "loop.npy"
    scn = pn.load_scenario("no-stick-slip")
    _master("loop", drive, ctrl, scn.trajectory.end, out, "--scenario=no-stick-slip")
    rows = np.load(out)
    r = pn.run_scenario(scn).result
    assert rows.shape[0] == r.t.size
    np.testing.assert_array_equal(rows[:-1, 12], r["u_P"][:-1])
    np.testing.assert_array_equal(rows[:, 14], r["ctrl_mode"])
    assert np.count_nonzero(rows[:, 14] == 2) > 0     # the knocks ran


@pytest.mark.subprocess
def test_the_binary_controller_instantiates_again_and_side_by_side(binary, fmus, fmus3,
                                                                   tmp_path):
    """FMI 2.0 and 3.0: run, freed, run again, two side by side; four equal runs, the
    same as run_scenario's."""
    scn = pn.load_scenario("paper-fig10").with_sensors(pn.SensorChain.ideal_sensors())
    ref = pn.run_scenario(scn).result
    for drive, ctrl in ((fmus[0], binary["ideal"]), (fmus3[0], binary["ideal3"])):
        runs = _four_equal_runs(drive, ctrl, 2.0, tmp_path)
        n = runs.shape[1]
        np.testing.assert_array_equal(runs[0][:-1, 12], ref["u_P"][:n - 1])


@pytest.mark.subprocess
def test_the_binary_controller_started_on_zeros_says_so_without_debug_logging(binary):
    """Through the FMI logger, which fmpy prints whether or not debug logging is on."""
    out, _ = _master("zeros", binary["ideal"], stderr=True)
    assert "refused: fmi2DoStep failed" in out
    assert "[ERROR] pneumadrive controller: the first measurement is not a drive's: " \
           "p_P_meas = 0 Pa" in out


def _cosim(*args, timeout=900):
    done = subprocess.run([sys.executable, str(COSIM), *map(str, args)], capture_output=True,
                          text=True, timeout=timeout)
    assert done.returncode == 0, done.stderr[-3000:]


@pytest.fixture(scope="module")
def closed_loop(tmp_path_factory):
    _warm()
    path = tmp_path_factory.mktemp("loop") / "loop.fmu"
    assert main(["export-fmu", "closed-loop", "paper-fig10", "--out", str(path)]) == 0
    return path


@pytest.mark.subprocess
@pytest.mark.slow
def test_the_closed_loop_fmu_is_run_scenario_in_fmpy_and_in_libcosim(closed_loop, tmp_path):
    """Drive, bench chain and controller in one FMU: 40 s of paper-fig10 in fmpy's
    simulate_fmu and in libcosim (a master that exchanges values between steps) equal
    run_scenario's positions, pressures, commands and modes to the bit at every step."""
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(closed_loop)) == []
    r = pn.run_scenario("paper-fig10").result
    _master("closed", closed_loop, DURATION, tmp_path / "fmpy.npy")
    rows = np.load(tmp_path / "fmpy.npy")
    k = np.rint(rows[:, 0] / 1e-3).astype(int)
    assert rows.shape[0] == r.t.size and np.array_equal(k, np.arange(r.t.size))
    for j, name in ((1, "y"), (2, "p_N"), (3, "u_P"), (4, "ctrl_mode")):
        np.testing.assert_array_equal(rows[:, j], r[name][k], err_msg=name)
    _cosim("closed", closed_loop, DURATION, tmp_path / "cosim.npy")
    rows = np.load(tmp_path / "cosim.npy")
    k = np.rint(rows[:, 0] / 1e-3).astype(int)
    assert rows.shape[0] >= r.t.size - 2 and k[-1] >= r.t.size - 2
    for j, name in ((1, "y"), (2, "p_N"), (3, "u_P")):
        np.testing.assert_array_equal(rows[:, j], r[name][k], err_msg=name)


class _OneSampleLate:
    """A controller's command one sample late (0 V at the first sample)."""

    def __init__(self, inner):
        self.inner = inner

    def reset(self, m, r):
        self.inner.reset(m, r)
        self.last = (0.0, 0.0)

    def step(self, t, m, r):
        out, self.last = self.last, tuple(self.inner.step(t, m, r))
        return out


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_jacobi_master_hands_the_split_pair_its_command_one_sample_late(fmus, tmp_path):
    """The drive FMU (ideal sensors) and the controller FMU in libcosim: the run of
    run_scenario's loop with the controller's command one sample late, to the bit, and
    so not run_scenario's (the docs give how far)."""
    from pneumadrive.experiments.scenario import build_controller

    _cosim("split", fmus[0], fmus[1], DURATION, tmp_path / "split.npy")
    rows = np.load(tmp_path / "split.npy")
    k = np.rint(rows[:, 0] / 1e-3).astype(int)
    scn = pn.load_scenario("paper-fig10").with_sensors(pn.SensorChain.ideal_sensors())
    late = pn.simulate(scn.bench, _OneSampleLate(build_controller(scn, pn.identify(scn.bench)[0])),
                       trajectory=scn.trajectory, sample_time=scn.sample_time,
                       substeps=scn.substeps, initial=scn.initial, sensors=scn.sensors)
    np.testing.assert_array_equal(rows[:, 1], late["y"][k])
    np.testing.assert_array_equal(rows[:, 2], late["p_N"][k])
    on_time = pn.run_scenario(scn).result
    assert np.abs(rows[:, 1] - on_time["y"][k]).max() > 1e-5


@pytest.mark.subprocess
def test_the_controller_follows_its_own_trajectory(fmus, reference, tmp_path):
    out = tmp_path / "own.npy"
    _master("loop", fmus[0], fmus[1], 4.0, out, "--scenario-trajectory")
    rows = np.load(out)
    n = rows.shape[0]
    assert np.max(np.abs(rows[:, 0] - reference["y"][:n])) <= 1e-12


@pytest.mark.subprocess
def test_the_drive_fmu_in_fmpys_own_master_is_simulate(fmus, tmp_path):
    """fmpy's simulate_fmu (another master: inputs from a table, its own stepping), with a
    parameter set: the open-loop simulate of the changed bench, to 1e-9 m."""
    out = tmp_path / "open.npy"
    _master("openloop", fmus[0], 2.0, out, "supply.supply_pressure=600000",
            "load.mass=12")
    rows = np.load(out)
    bench = pn.default_bench().replace(**{"supply.supply_pressure": 6e5, "load.mass": 12.0})
    t = np.arange(2001) * 1e-3
    u = 1.5 * np.sin(2 * np.pi * t)
    ref = pn.simulate(bench, np.column_stack([u, -u]), sample_time=1e-3,
                      substeps=pn.load_scenario("paper-fig10").substeps)
    n = min(rows.shape[0], ref.t.size)
    assert n >= 2000
    np.testing.assert_allclose(rows[:n, 0], ref.t[:n], atol=1e-12)
    assert np.max(np.abs(rows[:n, 1] - ref["y"][:n])) <= 1e-9
    assert np.max(np.abs(rows[:n, 2] - ref["p_P"][:n])) <= 1e-6
    assert np.ptp(ref["y"]) > 1e-3  # it moved


@pytest.mark.subprocess
@pytest.mark.parametrize("which", [0, 1])
def test_a_host_without_pneumadrive_is_told_in_one_line(fmus, which):
    """Instantiated where pneumadrive cannot be imported, debug logging off: the FMU is
    refused, and one line on the host's stderr names the module, the version needed and
    the install command (pythonfmu's logger passes nothing without debug logging)."""
    out, err = _master("missing", fmus[which], stderr=True)
    assert out.startswith("refused")
    lines = [x for x in err.splitlines() if x.startswith("pneumadrive FMU:")]
    assert len(lines) == 1, err
    assert "cannot import pneumadrive.fmi.slaves" in lines[0]
    assert f"pneumadrive {pn.__version__}" in lines[0] and "pip install" in lines[0]


@pytest.mark.subprocess
def test_a_controller_started_on_zeros_says_so(fmus):
    """A master that never passed the drive's initial outputs: the controller's first
    step fails, and says why (the zero pressures), on stderr and through the logger."""
    out, err = _master("zeros", fmus[1], stderr=True)
    assert out.startswith("refused")
    assert "the first measurement is not a drive's: p_P_meas = 0 Pa" in err
    assert "p_N_meas = 0 Pa" in err


@pytest.mark.subprocess
def test_a_step_that_is_not_whole_samples_is_refused(fmus):
    assert _master("badstep", fmus[0]).startswith("refused")


def test_export_refusals_are_one_line(tmp_path, capsys):
    assert main(["export-fmu", "drive", "paper-fig10", "--out", str(tmp_path / "x.zip")]) == 2
    assert "ends in .fmu" in capsys.readouterr().err
    target = tmp_path / "d.fmu"
    target.write_bytes(b"someone's file")
    assert main(["export-fmu", "drive", "paper-fig10", "--out", str(target)]) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert target.read_bytes() == b"someone's file"
    assert main(["export-fmu", "drive", "paper-fig10", "--out",
                 str(tmp_path / "no" / "d.fmu")]) == 2
    assert "no folder" in capsys.readouterr().err
    assert not list(tmp_path.glob(".*"))  # nothing half written beside


@pytest.mark.subprocess
@pytest.mark.slow
def test_fmi3_fmus_are_valid_and_run_scenario(fmus3, reference, tmp_path):
    """FMI 3.0 (pythonfmu3): the same cores, so the same loop to the bit."""
    for path in fmus3:
        assert fmpy_validation.validate_fmu(str(path)) == []
    with zipfile.ZipFile(fmus3[0]) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert root.get("fmiVersion") == "3.0"
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    assert variables["p_P"].tag == "Float64" and variables["p_P"].get("unit") == "Pa"
    assert variables["mode"].tag == "Int32"
    assert variables["time"].get("causality") == "independent"
    out = tmp_path / "loop3.npy"
    _master("loop", fmus3[0], fmus3[1], DURATION, out)
    rows = np.load(out)
    assert rows.shape[0] == reference.t.size
    assert np.max(np.abs(rows[:, 0] - reference["y"])) <= 1e-12
    assert np.max(np.abs(rows[:, 3] - reference["p_P"])) <= 1e-6
    np.testing.assert_array_equal(rows[:, 14], reference["ctrl_mode"])
    said = _master("badstep", fmus3[0])  # pythonfmu3 prints the log, fmpy raises
    assert "refused" in said and "whole number of samples" in said


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_scenarios_faults_act_in_its_drive_fmu(fmus, tmp_path):
    """A scenario file with faults (a seized N spool, a load step) exported as a drive FMU:
    the loop with the controller FMU is run_scenario's faulty run."""
    from pneumadrive.experiments.scenario import _toml

    scn = pn.load_scenario("paper-fig10").with_sensors(pn.SensorChain.ideal_sensors())
    data = scn.to_dict()
    data["faults"] = [{"target": "valve_n", "shape": "stuck", "start": 13.0},
                      {"target": "load", "shape": "step", "level": 200.0, "start": 14.0}]
    path = tmp_path / "faulty.toml"
    path.write_text(_toml(data), encoding="utf-8")
    drive = tmp_path / "faulty-drive.fmu"
    assert main(["export-fmu", "drive", str(path), "--sensors", "ideal",
                 "--out", str(drive)]) == 0
    ref = pn.run_scenario(pn.load_scenario(path)).result
    free = pn.run_scenario(scn).result
    out = tmp_path / "faulty.npy"
    _master("loop", drive, fmus[1], 16.0, out)
    rows = np.load(out)
    n = rows.shape[0]
    assert n == 16001
    assert np.max(np.abs(rows[:, 0] - ref["y"][:n])) <= 1e-12
    assert np.max(np.abs(rows[:, 4] - ref["p_N"][:n])) <= 1e-6
    assert np.max(np.abs(ref["y"][:n] - free["y"][:n])) > 1e-3  # the faults acted
