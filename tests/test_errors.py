"""One error path (issue 13): a Python controller's mistakes and the command line's last
resorts are one line saying what, where and when; a bug says it is one."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.cli import commands as cli


@pytest.fixture(scope="module")
def trajectory():
    return pn.load_scenario("paper-fig10").trajectory


class Returns:
    """A controller whose step returns ``value`` from sample ``after`` on."""

    def __init__(self, value, after=0):
        self.value, self.after, self.k = value, after, 0

    def reset(self, m, r):
        self.k = 0

    def step(self, t, m, r):
        self.k += 1
        return self.value if self.k > self.after else (0.1, -0.1)


@pytest.mark.parametrize("value, said", [
    (None, "returned None: expected (u_P, u_N)"),
    ("ab", "returned 'ab': expected (u_P, u_N)"),
    (1.5, "returned 1.5: expected (u_P, u_N)"),
    ((1.0, 2.0, 3.0), "got 3 values"),
    ((1j, 0.0), "got a complex"),
    ((True, 0.0), "got a bool"),
    ((float("nan"), 0.0), "a command is not finite"),
    ((0.0, float("inf")), "a command is not finite"),
])
def test_a_python_controller_returning_a_wrong_value_is_told_when_and_what(
        trajectory, value, said):
    with pytest.raises(pn.SimulationError, match="at t = 0.007000 s") as info:
        pn.simulate(pn.default_bench(), Returns(value, after=7), trajectory=trajectory,
                    duration=0.05)
    text = str(info.value)
    assert said in text and "\n" not in text


def test_numpy_commands_are_accepted(trajectory):
    r = pn.simulate(pn.default_bench(), Returns(np.array([0.5, -0.5])), trajectory=trajectory,
                    duration=0.05)
    assert np.all(r["u_P"] == 0.5)


class Raises:
    def __init__(self, in_reset):
        self.in_reset = in_reset

    def reset(self, m, r):
        if self.in_reset:
            raise KeyError("k_p")

    def step(self, t, m, r):
        if t > 0.01:
            raise ZeroDivisionError("division by zero")
        return 0.0, 0.0


@pytest.mark.parametrize("in_reset, said", [
    (True, "the controller's reset raised KeyError: 'k_p' at t = 0.000000 s"),
    (False, "the controller's step raised ZeroDivisionError: division by zero at t = 0.011000 s"),
])
def test_a_python_controller_that_raises_is_told_where_and_when(trajectory, in_reset, said):
    with pytest.raises(pn.SimulationError) as info:
        pn.simulate(pn.default_bench(), Raises(in_reset), trajectory=trajectory, duration=0.05)
    assert str(info.value).startswith(said)
    assert isinstance(info.value.__cause__, (KeyError, ZeroDivisionError))


def _failing(monkeypatch, exc):
    """`pneumadrive bench` raising ``exc`` (the parser takes the command at each main())."""
    def command(args):
        raise exc
    monkeypatch.setattr(cli, "_cmd_bench", command)


def test_an_os_error_on_the_output_is_one_line(monkeypatch, capsys):
    _failing(monkeypatch, PermissionError(13, "Permission denied", "/data/out/metrics.json"))
    assert cli.main(["bench"]) == 2
    err = capsys.readouterr().err
    assert err == "pneumadrive: error: /data/out/metrics.json: Permission denied\n"


def test_a_missing_extra_is_one_line(monkeypatch, capsys):
    _failing(monkeypatch, ImportError("Result.to_pandas: needs pandas (pip install "
                                      "'pneumadrive[interop]')"))
    assert cli.main(["bench"]) == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_a_bug_asks_for_a_report_with_the_traceback(monkeypatch, capsys):
    _failing(monkeypatch, RuntimeError("an index went wrong"))
    assert cli.main(["bench"]) == 1
    err = capsys.readouterr().err
    first, rest = err.split("\n", 1)
    assert first.startswith("pneumadrive: internal error (a bug in pneumadrive")
    assert "please report" in first
    assert "Traceback (most recent call last)" in rest and "an index went wrong" in rest


def test_a_poorly_fitting_control_model_is_refused_before_anything_is_written(tmp_path, capsys):
    """R^2 below 0.96 (the paper's fit): refused with the figures, nothing written;
    --allow-poor-fit runs it and metrics.json says so."""
    out = tmp_path / "run"
    args = ["run", "paper-fig10", "--set", "valve.overlap=0.5", "--sensors", "ideal",
            "--out", str(out)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert "R^2 psi+ 0.554" in err and "below 0.96" in err and "--allow-poor-fit" in err
    assert [line for line in err.splitlines() if "error" in line] == [
        line for line in err.splitlines() if line.startswith("pneumadrive: error: ")]
    assert "Traceback" not in err and not out.exists() and not list(tmp_path.iterdir())
    assert cli.main(args + ["--allow-poor-fit"]) == 0
    metrics = __import__("json").loads((out / "metrics.json").read_text())
    assert metrics["control_model_poor_fit"] is True
    assert metrics["run"]["scenario"]["identification"]["allow_poor_fit"] is True


def test_a_measured_map_the_model_cannot_fit_is_refused(tmp_path, capsys):
    """A measured map of a lapped spool (a dead band of 1 V) through `identify --map`."""
    from pneumadrive.plant.drive import characteristic

    bench = pn.default_bench()
    lapped = characteristic(bench.replace(**{"valve.overlap": 1.0}))
    u = np.linspace(-10, 10, 41)
    p = np.linspace(1e5, 7e5, 25)
    q = lapped(u[:, None], p[None, :])
    rows = ["u_V,p_Pa,qm_kg_s"] + [f"{a},{b},{float(q[i, j])!r}" for i, a in enumerate(u)
                                   for j, b in enumerate(p)]
    (tmp_path / "map.csv").write_text("\n".join(rows) + "\n")
    out = tmp_path / "id"
    assert cli.main(["identify", "--map", str(tmp_path / "map.csv"), "--out", str(out)]) == 2
    assert "fits the bench's flow stage poorly" in capsys.readouterr().err
    assert not out.exists()
    assert cli.main(["identify", "--map", str(tmp_path / "map.csv"), "--out", str(out),
                     "--allow-poor-fit"]) == 0


@pytest.mark.parametrize("make, said", [
    (lambda p: p.write_bytes("[cylinder]\nbore = \"80 mm\" # \xe9t\xe9\n".encode("latin-1")),
     r"not UTF-8 text \(byte"),
    (lambda p: p.write_bytes(b"\x7fELF\x02\x01\x01\x00" + bytes(range(256))), "not UTF-8 text"),
    (lambda p: p.write_text("x = 1\n" * 200_000), "more than a scenario file may hold"),
    (lambda p: p.mkdir(), "a folder"),
])
def test_a_scenario_file_that_is_not_one_is_refused_in_one_line(tmp_path, make, said):
    path = tmp_path / "s.toml"
    make(path)
    with pytest.raises(pn.ParameterError, match=said) as info:
        pn.load_scenario(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_a_device_is_not_read_until_memory_runs_out(capsys):
    assert cli.main(["identify", "--bench", "/dev/zero", "--out", "/tmp/never"]) == 2
    assert "/dev/zero: not a regular file" in capsys.readouterr().err


@pytest.mark.parametrize("make, said", [
    (lambda p: p.write_bytes(b"u_V,p_Pa,qm_kg_s\n\xff\xfe0,1e5,0\n"), "not UTF-8 text"),
    (lambda p: p.write_bytes(b"u_V,p_Pa,qm_kg_s\n0,1e5\x00,0\n"), "not a number"),
    (lambda p: p.open("wb").truncate(150_000_000), "150 MB, more than a flow map may hold"),
])
def test_a_flow_map_that_is_not_one_is_refused_in_one_line(tmp_path, make, said):
    path = tmp_path / "m.csv"
    make(path)  # the 150 MB one is sparse: no disk is used
    with pytest.raises(pn.ParameterError, match=said):
        pn.FlowMap.from_csv(path)


def test_a_step_too_long_for_the_valves_names_the_cause_and_the_substeps_that_resolve_it():
    """valve.bandwidth = 10 kHz at Ts = 1 ms, one Runge-Kutta step a sample: the state
    goes non-finite; the error names the pole and the substeps, and they do resolve it."""
    scn = pn.load_scenario("paper-fig10").replace(**{"valve.bandwidth": "10 kHz"})
    scn = scn.with_sensors(pn.SensorChain.ideal_sensors())
    with pytest.raises(pn.SimulationError) as info:
        pn.run_scenario(scn)
    text = str(info.value)
    assert "non-finite" in text and "valves' spool dynamics (valve.bandwidth)" in text
    need = int(text.split("give substeps >= ")[1].split()[0])
    assert need == 26  # ceil(1 ms x 2 pi 10 kHz / 2.5)
    m = pn.run_scenario(scn.replace(**{"simulation.substeps": need})).metrics
    assert m["max_dynamic_error_m"] < 2e-3


def test_an_error_raised_while_unwinding_from_ctrl_c_is_the_interrupt(monkeypatch, capsys):
    """A file closed under a KeyboardInterrupt raises again while unwinding: still an
    interrupt (exit 130), not a bug report."""
    def command(args):
        try:
            raise KeyboardInterrupt
        finally:
            raise ValueError("I/O operation on closed file")
    monkeypatch.setattr(cli, "_cmd_bench", command)
    assert cli.main(["bench"]) == 130
    assert capsys.readouterr().err == "pneumadrive: interrupted\n"


def test_an_identification_grid_too_large_is_refused_before_allocating():
    """u_step = 1e-9 V asked for 2e10 commands (149 GiB, a MemoryError): one line now."""
    scn = pn.load_scenario("paper-fig10").replace(**{"identification.u_step": 1e-9})
    with pytest.raises(pn.ParameterError, match=r"500,000,000,025 points, more than "
                                                r"1,000,000; a larger u_step"):
        pn.run_scenario(scn)
