"""The command line, end to end (in-process through main(argv), and as the installed script)."""

import csv
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.cli.commands import main


def test_simulate_writes_series_events_and_figure(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--out", str(out), "--duration", "3"]) == 0
    printed = capsys.readouterr().out
    assert "breakaway+" in printed and "stick" in printed
    with (out / "timeseries.csv").open() as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "t [s]" and len(rows) == 3002
    with (out / "events.csv").open() as f:
        events = list(csv.reader(f))[1:]
    assert {"breakaway+", "stick"} <= {k for _, k in events}
    png = (out / "simulation.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_bench_round_trip_through_the_cli(tmp_path, capsys):
    path = tmp_path / "b.toml"
    assert main(["bench", "--out", str(path)]) == 0
    # the packaged file as written: units and each value's provenance kept
    text = path.read_text()
    assert 'bore = "80 mm"' in text and "# reconstruction" in text and "# paper" in text
    assert pn.Bench.from_toml(path) == pn.default_bench()
    assert main(["bench", "--bench", str(path)]) == 0
    assert "[friction]" in capsys.readouterr().out
    assert main(["bench", "--out", str(path)]) == 2  # never replaced without --overwrite
    assert "exists" in capsys.readouterr().err
    assert main(["bench", "--out", str(path), "--overwrite"]) == 0


@pytest.mark.parametrize("content,fragment", [
    ("[load\n", "not valid TOML"),
    ("[load]\nmass = -1\n", "[cylinder]: missing section"),
])
def test_bad_bench_file_one_line_no_traceback(tmp_path, capsys, content, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(content)
    out = tmp_path / "never"
    assert main(["simulate", "--bench", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pneumadrive: error: ")
    assert fragment in err and "Traceback" not in err
    assert not out.exists()  # nothing written


def test_bad_value_in_bench_names_the_field(tmp_path, capsys):
    assert main(["bench", "--out", str(tmp_path / "b.toml")]) == 0
    import re

    text = re.sub(r'(?m)^mass = "17 kg"', 'mass = "-17 kg"', (tmp_path / "b.toml").read_text())
    assert 'mass = "-17 kg"' in text
    (tmp_path / "b.toml").write_text(text)
    assert main(["simulate", "--bench", str(tmp_path / "b.toml"), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "load.mass = -17 kg: outside the allowed range (0, 100000] kg" in err


def test_bad_command_and_option(capsys):
    assert main(["fly"]) == 2
    assert main(["simulate", "--duration", "abc"]) == 2
    assert main(["simulate", "--duration", "-1"]) == 2
    for line in capsys.readouterr().err.splitlines():
        assert line.startswith("pneumadrive: error: ")


@pytest.mark.subprocess
def test_installed_console_script(tmp_path):
    exe = shutil.which("pneumadrive")
    cmd = [exe] if exe else [sys.executable, "-m", "pneumadrive"]
    from pneumadrive import default_bench
    bad = tmp_path / "bad.toml"
    bad.write_text(default_bench().to_toml().replace("[load]\n", "[load]\nsize = 3\n"))
    proc = subprocess.run(cmd + ["simulate", "--bench", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "load.size: unknown parameter" in proc.stderr


def test_run_writes_series_metrics_and_figure(tmp_path, capsys):
    import json
    out = tmp_path / "fig10"
    # seed 1: a run where the paper's supervisor holds (seed 0 runs away once)
    assert main(["run", "paper-fig10", "--set", "sensors.seed=1", "--out", str(out)]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("max_dynamic_error_m", "mean_static_error_m", "slip_events",
                "slip_events_detected", "pressure_drift_pa_per_s", "min_stiction_margin_n"):
        assert key in metrics
    assert metrics["slip_events"] == [] and metrics["run"]["seed"] == 1
    header = (out / "timeseries.csv").read_text().splitlines()[0]
    assert "y_d [m]" in header and "ctrl_mode [1]" in header
    assert (out / "figure.png").read_bytes()[:4] == b"\x89PNG"
    assert "0 slip events" in capsys.readouterr().out


def test_compare_prints_ours_beside_the_papers(capsys):
    import json
    assert main(["compare", "paper-fig9", "paper-fig10"]) == 0
    captured = capsys.readouterr()
    table = captured.out
    assert "paper-fig9" in table and "paper-fig10" in table and "1.50" in table and "1.65" in table
    assert "[1/2] running paper-fig9" in captured.err  # progress
    assert main(["compare", "paper-fig10", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data[0]["scenario"] == "paper-fig10"
    assert data[0]["paper"]["max_dynamic_error_measured_m"] == pytest.approx(1.65e-3)


def test_compare_refuses_a_bad_scenario_before_running_any(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[controller]\nlaw = "fuzzy"\n[trajectory]\nstart = 0\nend = 1\n'
                   'max_speed = 1\n')
    assert main(["compare", "paper-fig9", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "controller.law = 'fuzzy': must be one of ('position', 'switching', 'robust', 'settle')" in err
    assert "running" not in err
    assert main(["run", "paper-fig11"]) == 2
    assert "no such file, nor a built-in scenario" in capsys.readouterr().err


def test_identify_from_the_bench_and_from_a_measured_map(tmp_path, capsys):
    import json

    import numpy as np

    from pneumadrive import FlowMap, default_bench
    from pneumadrive.plant.drive import characteristic
    assert main(["identify", "--out", str(tmp_path / "a")]) == 0
    a = json.loads((tmp_path / "a" / "control_model.json").read_text())
    assert all(v > 0.96 for v in a["r2"].values())
    assert (tmp_path / "a" / "identification.png").exists()
    q = characteristic(default_bench())
    u, p = np.linspace(-10, 10, 21), np.linspace(1e5, 7e5, 31)
    FlowMap(u, p, q(u[:, None], p[None, :])).to_csv(tmp_path / "map.csv")
    assert main(["identify", "--map", str(tmp_path / "map.csv"), "--out", str(tmp_path / "b")]) == 0
    b = json.loads((tmp_path / "b" / "control_model.json").read_text())
    assert b["r2"]["psi+"] > 0.96
    (tmp_path / "broken.csv").write_text("u_V,p_Pa,qm_kg_s\n1,2\n")
    assert main(["identify", "--map", str(tmp_path / "broken.csv"), "--out", str(tmp_path / "c")]) == 2
    assert "broken.csv:2: expected 3 columns" in capsys.readouterr().err


def test_compare_puts_ideal_and_bench_chain_side_by_side(capsys):
    assert main(["compare", "paper-fig10", "--sensors", "both"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert "paper-fig10 (ideal)" in header and "paper-fig10 (bench)" in header


def test_run_over_seeds_reports_the_spread(tmp_path, capsys):
    import json
    assert main(["run", "paper-fig10", "--seeds", "3", "--out", str(tmp_path)]) == 0
    spread = json.loads((tmp_path / "seeds.json").read_text())
    assert spread["seeds"] == [0, 1, 2]
    s = spread["spread"]["max_dynamic_error_m"]
    assert s["min"] <= s["mean"] <= s["max"] and s["std"] > 0  # the seeds really differ
    assert "over 3 seeds" in capsys.readouterr().out
    assert main(["run", "paper-fig10", "--sensors", "ideal", "--seeds", "2", "--out", str(tmp_path)]) == 2
    assert "no noise to seed" in capsys.readouterr().err


@pytest.mark.slow
def test_warmup_prepares_a_scenario(capsys):
    """It compiles (or finds cached) the scenario's closed loop, and with --faults also
    the loop with the faults' and the guard's hooks, which a run with neither skips."""
    from pneumadrive import plugins
    from pneumadrive.jit.codegen import is_cached
    from pneumadrive.engine.loop.build import loop_module
    from pneumadrive.plant.drive import plant_plugins

    assert main(["warmup", "paper-fig10", "--faults"]) == 0
    assert "warm: 1 combinations of plug-ins" in capsys.readouterr().out
    scn = pn.load_scenario("paper-fig10")
    info = pn.run_scenario(scn).result.info["plug-ins"]
    law, supervisor = (plugins.get(role, info[role]) for role in ("law", "supervisor"))
    for hooks in (False, True):
        loop = loop_module(*plant_plugins(scn.bench), law, supervisor, hooks=hooks)
        assert is_cached(loop, "run_closed_loop"), hooks


@pytest.mark.subprocess
@pytest.mark.slow
def test_after_warmup_a_run_compiles_nothing(tmp_path):
    """On an empty cache, `warmup paper-fig10` leaves nothing for `run paper-fig10` (its
    CSV, metrics and figure) to compile: numba reports no compile in the run's process."""
    import os
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")
    env["PNEUMADRIVE_FIGURES"] = "inline"   # everything in the one process watched
    subprocess.run([sys.executable, "-m", "pneumadrive", "warmup", "paper-fig10"],
                   env=env, check=True, capture_output=True, timeout=600)
    code = ("import sys\n"
            "from numba.core import event\n"
            "names = []\n"
            "class Seen(event.Listener):\n"
            "    def on_start(self, e): names.append(e.data['dispatcher'].py_func.__name__)\n"
            "    def on_end(self, e): pass\n"
            "event.register('numba:compile', Seen())\n"
            "from pneumadrive.cli.commands import main\n"
            f"main(['run', 'paper-fig10', '--out', {str(tmp_path / 'out')!r}])\n"
            "print(names)\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, check=True,
                         capture_output=True, text=True, timeout=600)
    assert out.stdout.strip().splitlines()[-1] == "[]"
    assert (tmp_path / "out" / "timeseries.csv").exists()


@pytest.mark.subprocess
def test_an_unwritable_cache_folder_falls_back_with_a_warning(tmp_path):
    import os
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = "/proc/no-such-folder"
    out = subprocess.run([sys.executable, "-c", "from pneumadrive.jit.cache import cache_dir; "
                          "print(cache_dir())"], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0
    assert "cannot be written: the compiled kernels are cached in" in out.stderr
    assert not out.stdout.startswith("/proc")


def test_the_cache_knows_a_compiled_loop():
    from pneumadrive.jit.codegen import is_cached
    from pneumadrive.engine.loop.build import loop_module
    from pneumadrive.plugins import get
    pn.run_scenario(pn.load_scenario("paper-fig10"))
    loop = loop_module(get("friction", "stick"), get("flow", "iso6358"),
                       get("chamber", "polytropic"), get("law", "linearising"),
                       get("supervisor", "paper"))
    assert is_cached(loop, "run_closed_loop")
    assert not is_cached(loop, "no_such_kernel")


def test_metrics_json_holds_what_runs_it_again(tmp_path):
    import json
    assert main(["run", "paper-fig10", "--set", "sensors.seed=5", "--out", str(tmp_path)]) == 0
    saved = json.loads((tmp_path / "metrics.json").read_text())
    assert saved["run"]["seed"] == 5 and saved["run"]["sample_time_s"] == 1e-3
    again = pn.run_scenario(pn.Scenario.from_dict(saved["run"]["scenario"])).metrics
    assert again["max_dynamic_error_m"] == saved["max_dynamic_error_m"]
    assert again["mean_static_error_m"] == saved["mean_static_error_m"]


def test_run_writes_the_time_series_in_every_format_asked_for(tmp_path):
    assert main(["run", "paper-fig10", "--sensors", "ideal", "--format", "npz,csv,parquet",
                 "--out", str(tmp_path)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "events.csv", "figure.png", "metrics.json", "timeseries.csv", "timeseries.npz",
        "timeseries.parquet"]
    npz = pn.Result.from_npz(tmp_path / "timeseries.npz")
    parquet = pn.Result.from_parquet(tmp_path / "timeseries.parquet")
    table = np.loadtxt(tmp_path / "timeseries.csv", delimiter=",", skiprows=1)
    for i, name in enumerate(npz.names, start=1):
        assert np.array_equal(npz[name], parquet[name])
        np.testing.assert_allclose(table[:, i], npz[name], rtol=1e-9, atol=1e-300)
    assert parquet.units == npz.units and parquet.events == npz.events


def test_an_unknown_format_is_refused_before_anything_runs(tmp_path, capsys):
    assert main(["run", "paper-fig10", "--format", "csv,xls", "--out",
                 str(tmp_path / "x")]) == 2
    assert "--format 'csv,xls': expected one or more of csv, npz, parquet" in \
        capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_warmup_show_names_each_generated_module_by_its_plugins(capsys):
    assert main(["warmup", "--show", "paper-fig10"]) == 0
    lines = [x.split(": ", 1) for x in capsys.readouterr().out.splitlines() if ": " in x]
    modules = {name.strip(): Path(path) for name, path in lines}
    loop = [m for m in modules if m.startswith(
        "pneumadrive_loop_stick_iso6358_polytropic_linearising_paper_")]
    assert len(loop) == 1 and modules[loop[0]].is_file()
    assert "def run_closed_loop" in modules[loop[0]].read_text()


def test_every_error_line_has_one_prefix(capsys):
    assert main(["run", "--seeds", "x", "paper-fig10"]) == 2
    assert main(["sweep"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 2
    for line in err:
        assert line.startswith("pneumadrive: error: ") and line.count("pneumadrive:") == 1
    assert "run: argument --seeds" in err[0] and "(see pneumadrive run --help)" in err[0]
    assert main(["sweep", "paper-fig10", "--sensors", "ideal"]) == 2
    err = capsys.readouterr().err
    assert err == ("pneumadrive: error: sweep: unrecognized arguments: --sensors ideal (see "
                   "pneumadrive sweep --help)\n")


def test_version(capsys):
    from pneumadrive._version import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"pneumadrive {__version__}"


def test_scenarios_lists_every_builtin_with_its_title(capsys):
    from pneumadrive.experiments.scenario import builtin_scenarios, load_scenario

    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == builtin_scenarios()
    for line in lines:
        name, title = line.split(maxsplit=1)
        assert title == load_scenario(name).title
        assert title.count("(") == title.count(")")  # no title cut short


def test_scenarios_show_is_a_template_that_runs(tmp_path, capsys, monkeypatch):
    """The issue's own words: scenarios show paper-fig10 > mine.toml && run mine.toml."""
    import json

    assert main(["scenarios", "show", "paper-fig10"]) == 0
    text = capsys.readouterr().out
    assert text.lstrip().startswith("#")  # commented, to start from
    monkeypatch.chdir(tmp_path)
    Path("mine.toml").write_text(text, encoding="utf-8")
    assert main(["run", "mine.toml", "--out", "out"]) == 0
    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert metrics["max_dynamic_error_measured_m"] > 0
    capsys.readouterr()
    for argv, fragment in ((["scenarios", "show"], "which scenario"),
                           (["scenarios", "show", "nope"], "not a built-in scenario"),
                           (["scenarios", "paper-fig10"], "choose from 'show'"),
                           (["scenarios", "list"], "invalid choice")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, (argv, err)


@pytest.mark.parametrize("command", sorted(
    __import__("pneumadrive.cli.commands", fromlist=["EXAMPLES"]).EXAMPLES))
def test_every_command_help_ends_with_examples_that_parse(command, capsys):
    """Each subcommand's --help shows examples, and each example parses as written."""
    import shlex

    from pneumadrive.cli.commands import EXAMPLES, build_parser

    with pytest.raises(SystemExit):
        main([command, "--help"])
    out = capsys.readouterr().out
    assert "examples:" in out
    parser = build_parser()
    for example in EXAMPLES[command]:
        assert example in out
        for part in example.split("&&"):
            argv = shlex.split(part.split(">")[0])
            assert argv[0] == "pneumadrive"
            parser.parse_args(argv[1:])  # raises on an option that does not exist


def test_identify_gives_what_model_takes():
    import pneumadrive as pn

    bench = pn.default_bench()
    identified = pn.identify(bench)
    law = pn.FeedbackLinearising(bench, identified)
    assert law.model is identified[0]
    with pytest.raises(TypeError, match="^model: expected a ControlModel"):
        pn.FeedbackLinearising(bench, "model.json")


def test_public_entry_points_name_a_wrong_argument():
    """A wrong type is one TypeError (also a ParameterError) that names the argument."""
    import pneumadrive as pn

    bench = pn.default_bench()
    scn = pn.load_scenario("paper-fig10")
    cases = [
        (lambda: pn.compute_metrics(scn.trajectory), "result: expected a Result, got Trajectory"),
        (lambda: pn.compute_metrics(None), "result: expected a Result, got NoneType"),
        (lambda: pn.run_scenario(bench), "scn: expected a Scenario"),
        (lambda: pn.sweep(bench, seeds=2), "scenario: expected a Scenario"),
        (lambda: pn.plot_drive(scn.trajectory, bench), "result: expected a Result"),
        (lambda: pn.plot_experiment(scn), "result: expected a Result, got Scenario"),
        (lambda: pn.identify("bench"), "bench: expected a Bench, got str"),
        (lambda: pn.rest_pressures("bench"), "bench: expected a Bench, got str"),
        (lambda: pn.FeedbackLinearising("bench", pn.identify(bench)), "bench: expected a Bench"),
    ]
    for call, message in cases:
        with pytest.raises(TypeError, match="^" + message.replace("(", r"\(")) as exc:
            call()
        assert isinstance(exc.value, pn.ParameterError) and "\n" not in str(exc.value)


def test_run_scenario_takes_a_name_and_calibrate_one_recording(tmp_path):
    import pneumadrive as pn

    exp = pn.run_scenario("paper-fig10")
    assert exp.scenario.name == "paper-fig10"
    with pytest.raises(pn.ParameterError, match="^nofile.csv: cannot read"):
        pn.calibrate("nofile.csv")  # one path, not its characters
