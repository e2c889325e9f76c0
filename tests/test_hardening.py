"""Campaigns and output folders as careful as ``run``: nothing lost in a race, nothing
left on a refusal, every option checked before anything is written, every worker gone
with its parent."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from pneumadrive.cli.commands import main


def _cli() -> list[str]:
    exe = shutil.which("pneumadrive", path=str(Path(sys.executable).parent))
    return [exe] if exe else [sys.executable, "-m", "pneumadrive"]


def _refused(capsys, argv, fragment):
    assert main(argv) == 2, argv
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pneumadrive: error: "), err
    assert fragment in err, err


@pytest.mark.parametrize("argv, fragment", [
    (["--seeds", "10000000"], "10000000 runs, more than the limit of 100000"),
    (["--set", "friction.stribeck_constant=80:200:10000000"], "more than the limit"),
    (["--set", "friction.stribeck_constant=uniform(80,200)", "--design", "random",
      "--samples", "2", "--design-seed", "-1"], "--design-seed = -1: must be an integer >= 0"),
    (["--seeds", "2", "--scheduler", "bogus!!::address"], "not a scheduler's address"),
    (["--seeds", "2", "--scheduler", "local:0"], "local:N with N >= 1"),
    (["--seeds", "2", "--scheduler", "local:-3"], "local:N with N >= 1"),
    (["--seeds", "2", "--set", "load.mass=17 kg,-5 kg"], "load.mass = -5 kg"),
])
def test_a_bad_campaign_is_refused_before_anything_is_written(argv, fragment, tmp_path,
                                                               capsys):
    _refused(capsys, ["sweep", "paper-fig10", *argv, "--out", str(tmp_path / "c")], fragment)
    assert list(tmp_path.iterdir()) == []


def test_the_run_limit_is_the_environments(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PNEUMADRIVE_MAX_RUNS", "3")
    _refused(capsys, ["sweep", "paper-fig10", "--seeds", "4", "--out", str(tmp_path / "c")],
             "4 runs, more than the limit of 3 (set PNEUMADRIVE_MAX_RUNS")
    monkeypatch.setenv("PNEUMADRIVE_MAX_RUNS", "abc")
    _refused(capsys, ["sweep", "paper-fig10", "--seeds", "4", "--out", str(tmp_path / "c")],
             "PNEUMADRIVE_MAX_RUNS = 'abc'")
    monkeypatch.delenv("PNEUMADRIVE_MAX_RUNS")
    monkeypatch.setenv("PNEUMADRIVE_MEMORY_LIMIT", "abc")
    _refused(capsys, ["sweep", "paper-fig10", "--seeds", "2", "--out", str(tmp_path / "c")],
             "PNEUMADRIVE_MEMORY_LIMIT = 'abc'")
    assert list(tmp_path.iterdir()) == []


def test_a_campaign_never_writes_over_someone_elses_files(tmp_path, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "runs.csv").write_text("my own table\n")
    (mine / "summary.csv").write_text("my own summary\n")
    _refused(capsys, ["sweep", "paper-fig10", "--seeds", "2", "--out", str(mine)],
             "holds files and no campaign.json (runs.csv, summary.csv)")
    assert (mine / "runs.csv").read_text() == "my own table\n"
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    _refused(capsys, ["sweep", "paper-fig10", "--out", str(a_file)], "is a file, not a folder")
    _refused(capsys, ["sweep", "paper-fig10", "--resume", "--out", str(tmp_path / "none")],
             "holds no campaign to resume")
    assert not (tmp_path / "none").exists()


def test_resume_over_a_damaged_store_is_one_line(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["sweep", "paper-fig10", "--seeds", "2", "--out", str(out)]) == 0
    capsys.readouterr()
    store = out / "runs.jsonl"
    store.write_text('{"seed": 3}\n', encoding="utf-8")
    _refused(capsys, ["sweep", "paper-fig10", "--seeds", "2", "--resume", "--out", str(out)],
             "line 1 is not a stored run")
    (out / "campaign.json").write_text('{"scenario": ', encoding="utf-8")
    _refused(capsys, ["sweep", "paper-fig10", "--seeds", "2", "--resume", "--out", str(out)],
             "its campaign.json is damaged")


def test_a_refused_command_leaves_nothing_and_stale_partials_go(tmp_path, capsys):
    from pneumadrive.io.outfolder import OutputFolder

    bad = tmp_path / "bad.csv"
    bad.write_text("u_V,p_Pa,qm_kg_s\n0,1e5,0\n")
    assert main(["identify", "--map", str(bad), "--out", str(tmp_path / "deep" / "id")]) == 2
    capsys.readouterr()
    assert [p.name for p in tmp_path.iterdir()] == ["bad.csv"]  # no folder, no partial
    # a partial of a dead process (kill -9) is removed by the next command there
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    stale = tmp_path / f".out.partial-{dead}"
    stale.mkdir()
    (stale / "timeseries.csv").write_text("half\n")
    with OutputFolder(tmp_path / "out") as tmp:
        (tmp / "metrics.json").write_text("{}")
    assert not stale.exists() and (tmp_path / "out" / "metrics.json").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "out"]


@pytest.mark.subprocess
def test_two_runs_into_one_folder_exactly_one_wins(tmp_path):
    """Started together: one succeeds, the other exits 2 and replaces nothing."""
    out = tmp_path / "same"
    procs = [subprocess.Popen([*_cli(), "run", "paper-fig10", "--out", str(out),
                               "--sensors", sensors], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, cwd=tmp_path)
             for sensors in ("ideal", "bench")]
    results = [(p.wait(timeout=600), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert "was filled by another command while this one ran" in loser
    winner = ("ideal", "bench")[[code for code, _ in results].index(0)]
    metrics = json.loads((out / "metrics.json").read_text())
    assert (metrics["max_dynamic_error_m"] == metrics["max_dynamic_error_measured_m"]) \
        == (winner == "ideal")  # the winner's own run, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["same"]


@pytest.mark.subprocess
def test_kill_9_of_a_sweep_takes_its_workers_and_resume_finishes_it(tmp_path):
    out = tmp_path / "killed"
    cmd = [*_cli(), "sweep", "paper-fig10", "--seeds", "300", "--workers", "2"]
    proc = subprocess.Popen([*cmd, "--out", str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    children: list[int] = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(children) < 2:
        time.sleep(0.2)
        found = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                               text=True).stdout.split()
        children = [int(c) for c in found]
    assert len(children) >= 2, "the pool never started"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    time.sleep(5)
    alive = [c for c in children if _alive(c)]
    assert not alive, f"workers left alive after their parent's kill -9: {alive}"
    assert subprocess.run([*cmd, "--resume", "--out", str(out)], capture_output=True
                          ).returncode == 0
    whole = tmp_path / "whole"
    assert subprocess.run([*cmd, "--out", str(whole)], capture_output=True).returncode == 0
    assert (out / "runs.csv").read_bytes() == (whole / "runs.csv").read_bytes()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie is dead
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


def test_what_the_kept_samples_cannot_measure_is_refused(tmp_path, capsys):
    """--record-every 40000 gave 0 slips and a false reason; now refused, with the most
    this scenario's metrics allow (at least 5 kept samples in the settling time)."""
    _refused(capsys, ["run", "paper-fig10", "--record-every", "40000", "--out",
                      str(tmp_path / "r")], "at most 100 here")
    import pneumadrive as pn

    with pytest.raises(pn.ParameterError, match="record_every = 101: keeps one sample every"):
        pn.run_scenario("paper-fig10", record_every=101)
    assert list(tmp_path.iterdir()) == []


def test_a_fault_after_the_run_and_numpy_scalars(tmp_path, capsys):
    import numpy as np

    import pneumadrive as pn

    # a fault after the run's end (a sweep over trajectory.end may make one) acts on
    # nothing: the metrics say so, and the summary line too (it failed on None)
    assert main(["run", "paper-fig10", "--set", "faults.case=position stuck",
                 "--set", "faults.start=50 s", "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert "1 fault(s), none acting: the first fault starts at 50 s, after the run's end" in out
    metrics = json.loads((tmp_path / "f" / "metrics.json").read_text())
    assert metrics["max_error_after_fault_m"] is None and "after the run's end" in \
        metrics["faults_missing"]
    scn = pn.load_scenario("paper-fig10").replace(
        **{"simulation.sample_time": np.float32(0.002)})
    assert scn.sample_time == float(np.float32(0.002))
    r = pn.simulate(pn.default_bench(), np.zeros((50, 2)), sample_time=np.float64(1e-3),
                    substeps=np.int64(2))
    assert type(r.sample_time) is float and r.t.size == 51  # 50 commands, 51 samples


def test_lugre_too_stiff_for_the_step_names_the_bristle_and_the_substeps():
    """All 20 LuGre runs of a sweep failed with a message naming neither the bristle nor
    the substeps that resolve it; substeps = 3 (what the message asks) runs."""
    import pneumadrive as pn

    table = pn.sweep("paper-fig10", {"friction.model": "lugre"}, workers=1)
    status = table["status"][0]
    assert "LuGre's bristle" in status and "friction.bristle_stiffness" in status
    need = int(status.split("give substeps >= ")[1].split()[0])
    ok = pn.sweep("paper-fig10", {"friction.model": "lugre", "simulation.substeps": need},
                  workers=1)
    assert list(ok["status"]) == ["ok"]


def test_the_python_api_names_what_is_wrong():
    """Each case raises one of the package's errors, in one line naming the argument."""
    import numpy as np

    import pneumadrive as pn

    bench = pn.default_bench()
    drive = pn.Drive(bench, samples=20)
    drive.reset()
    other = pn.Drive(bench, samples=20)
    other.reset()
    r = pn.simulate(bench, np.zeros((10, 2)))
    damaged = drive.get_state()
    import dataclasses

    cases = [
        (lambda: drive.step("abc", 0.0), "step: u_P = 'abc': expected a number"),
        (lambda: drive.step(0.0, None), "step: u_N = None: expected a number"),
        (lambda: drive.set_state(other.get_state()), "a snapshot of another Drive"),
        (lambda: drive.set_state(dataclasses.replace(damaged, x=damaged.x * np.nan)),
         "a damaged snapshot"),
        (lambda: r["a":"b"], "t0 = 'a': a time slice takes times in s"),
        (lambda: r[float("nan"):1.0], "t0 = nan"),
        (lambda: pn.sweep("paper-fig10", ["x=1"]), "params: expected a dict"),
        (lambda: pn.simulate(bench, "abc"), "commands: expected an array of shape"),
        (lambda: pn.simulate(bench, object()), "commands: expected an array of shape"),
        (lambda: pn.simulate(bench, lambda t: "u", duration=0.01), "the function gave 'u'"),
        (lambda: pn.InitialState(pressure_p="abc"), "initial.pressure_p = 'abc'"),
        (lambda: bench.replace(**{"supply.atmospheric_pressure": "100 bar"}),
         "supply.atmospheric_pressure = 1e+07 Pa: must be below supply.supply_pressure"),
        (lambda: bench.replace(**{"load.mass": "nan kg"}), "load.mass = 'nan kg': must be finite"),
        (lambda: pn.load_scenario("pid").replace(**{"controller.k_pid_p": -1.0}),
         "controller.k_pid_p = -1 V/m: outside"),
    ]
    for call, fragment in cases:
        with pytest.raises(pn.ParameterError) as exc:
            call()
        assert fragment in str(exc.value) and "\n" not in str(exc.value), str(exc.value)
    # an initial pressure with its unit is read as a bench file's
    run = pn.simulate(bench, np.zeros((5, 2)),
                      initial=pn.InitialState(pressure_p="4 bar", pressure_n="4.2 bar"))
    assert run["p_P"][0] == 4e5 and run["p_N"][0] == 4.2e5


def test_the_rig_passes_the_mode_only_to_a_force_that_requires_it():
    """F(t, x, v, k=2.0) binds k by a default: it must keep k, not get the mode."""
    import pneumadrive as pn

    friction = pn.default_bench().friction
    seen = []

    def pull(t, x, v, k=2.0):
        seen.append(k)
        return 50.0 * k * t

    pn.friction_rig(friction, 1.0, pull, duration=0.2, step=1e-3)
    assert set(seen) == {2.0}
    modes = set()
    pn.friction_rig(friction, 1.0, lambda t, x, v, mode: modes.add(mode) or 200.0 * t,
                    duration=1.0, step=1e-3)
    assert modes >= {0, 1}


@pytest.mark.extras
def test_an_unreachable_scheduler_is_refused_before_anything_is_written(tmp_path,
                                                                       monkeypatch):
    """It wrote campaign.json first, so the same command again was refused as 'holds a
    campaign already'."""
    import functools

    import pneumadrive as pn
    from pneumadrive.experiments.campaign import runner

    monkeypatch.setattr(runner, "_Dask", functools.partial(runner._Dask, timeout=1.0))
    with pytest.raises(pn.ParameterError, match="no Dask scheduler answered within 1 s"):
        pn.sweep("paper-fig10", seeds=2, scheduler="tcp://127.0.0.1:9", out=tmp_path / "c")
    assert list(tmp_path.iterdir()) == []
