"""Campaigns (pneumadrive.experiments.campaign): specs, designs, rows equal to single runs to the
bit, the same table whatever runs them, failed runs recorded, nothing lost on SIGINT."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import pneumadrive as pn
from pneumadrive.experiments.campaign import parse_spec, sweep
from pneumadrive.experiments.campaign.design import Distribution, Values, design_points
from pneumadrive.experiments.campaign.runner import flat_metrics
from pneumadrive.experiments.campaign.store import Store, read_runs
from pneumadrive.cli.commands import main

pytestmark = pytest.mark.extras

STRIBECK = "friction.stribeck_constant"


def test_specs_values_lists_ranges_and_units():
    assert parse_spec("x", "0.3 mm") == Values("x", ("0.0003 m",))
    assert parse_spec("x", "126 N,140 N") == Values("x", ("126.0 N", "140.0 N"))
    assert parse_spec("x", "80:200:4").values == (80, 120, 160, 200)
    assert parse_spec("x", "1 mm:2 mm:3").values == ("0.001 m", "0.0015 m", "0.002 m")
    assert parse_spec("x", "lugre").values == ("lugre",)
    assert parse_spec("x", "1,2,4").values == (1, 2, 4)
    d = parse_spec("x", "normal(126 N, 10 N, 100 N, 150 N)")
    assert d == Distribution("x", "normal", 126.0, 10.0, "N", 100.0, 150.0)
    for bad, match in (("normal(1)", "normal\\(a,b\\)"), ("uniform(2,1)", "a < b"),
                       ("gamma(1,2)", "unknown distribution"),
                       ("1 psi:2 psi:3", "one unit of the built-in table"),
                       ("normal(126 N,1 N,1000 N,2000 N)", "the bounds hold a probability of 0"),
                       ("1:2:0", "start:stop:count"), ("lognormal(-1,1)", "median > 0")):
        with pytest.raises(pn.ParameterError, match=match):
            parse_spec("x", bad)
    # a unit the built-in table lacks goes to the scenario as written, as a bench file's
    assert parse_spec("x", "6 barg,101.5 psi").values == ("6 barg", "101.5 psi")
    from pneumadrive.experiments.campaign.runner import plan

    points = plan("paper-fig10", {"supply.supply_pressure": "6 barg,101.5 psi"}).tasks
    assert len(points) == 2
    with pytest.raises(pn.ParameterError, match="cannot read 'parsec' as a unit of N"):
        plan("paper-fig10", {"friction.static_force_pos": "1 parsec"})


def test_random_and_lhs_designs_are_reproducible_and_stratified():
    specs = [parse_spec("a", "uniform(0,1)"), parse_spec("b", "normal(5,1,4,6)")]
    one = design_points(specs, design="lhs", samples=20, design_seed=3)
    assert one == design_points(specs, design="lhs", samples=20, design_seed=3)
    assert one != design_points(specs, design="lhs", samples=20, design_seed=4)
    a = np.array([p.as_dict()["a"] for p in one])
    # a Latin hypercube puts one point in each of the 20 strata of every dimension
    assert sorted(np.floor(a * 20).astype(int)) == list(range(20))
    b = np.array([p.as_dict()["b"] for p in one])
    assert np.all((b >= 4) & (b <= 6))
    rnd = design_points(specs, design="random", samples=500, design_seed=0)
    b = np.array([p.as_dict()["b"] for p in rnd])
    assert np.all((b >= 4) & (b <= 6)) and abs(b.mean() - 5.0) < 0.05
    grid = design_points([parse_spec("a", "1,2,3"), parse_spec("b", "x,y")])
    assert len(grid) == 6
    with pytest.raises(pn.ParameterError, match="a distribution needs --design random"):
        design_points(specs)


@pytest.fixture(scope="module")
def small():
    """2 values x 2 seeds of paper-fig10, stored."""
    return {"params": {STRIBECK: "90,150"}, "seeds": 2}


@pytest.mark.slow
def test_a_row_is_the_single_run_to_the_bit(small, tmp_path):
    table = sweep("paper-fig10", small["params"], seeds=small["seeds"], workers=1,
                  out=tmp_path / "c")
    assert list(table["run"]) == [0, 1, 2, 3] and set(table["status"]) == {"ok"}
    for _, row in table.iterrows():
        scn = pn.load_scenario("paper-fig10").replace(**{
            STRIBECK: row[STRIBECK], "sensors.seed": int(row["seed"])})
        expected = flat_metrics(pn.run_scenario(scn).metrics)
        for key, value in expected.items():
            got = row[key]
            assert (got == value) or (value is None and (got is None or math.isnan(got))), key
    stored = pd.read_parquet(tmp_path / "c" / "runs.parquet")
    pd.testing.assert_frame_equal(stored, table, check_exact=True)
    summary = pd.read_csv(tmp_path / "c" / "summary.csv")
    assert list(summary["value"]) == [90, 150] and list(summary["runs"]) == [2, 2]
    described = json.loads((tmp_path / "c" / "campaign.json").read_text())
    assert described["runs"] == 4 and described["params"] == small["params"]


def test_the_table_does_not_depend_on_who_runs_it(small):
    one = sweep("paper-fig10", small["params"], seeds=small["seeds"], workers=1)
    two = sweep("paper-fig10", small["params"], seeds=small["seeds"], workers=2)
    pd.testing.assert_frame_equal(one, two, check_exact=True)


@pytest.mark.slow
def test_a_dask_local_cluster_gives_the_same_table(small):
    pytest.importorskip("distributed")
    one = sweep("paper-fig10", small["params"], seeds=small["seeds"], workers=1)
    dask = sweep("paper-fig10", small["params"], seeds=small["seeds"], scheduler="local:2")
    pd.testing.assert_frame_equal(one, dask, check_exact=True)


def test_a_failed_run_is_recorded_and_the_campaign_goes_on():
    """A run that fails as it runs (here LuGre's stiff bristle at one Runge-Kutta step a
    sample) is a row with its one-line error; a bad value is refused before any run."""
    table = sweep("paper-fig10", {"friction.model": "stick,lugre"}, workers=1)
    assert table["status"][0] == "ok"
    assert "at t = " in table["status"][1] and "\n" not in table["status"][1]
    assert math.isnan(table["max_dynamic_error_m"][1])
    with pytest.raises(pn.ParameterError, match="load.mass = -1 kg: outside the allowed"):
        sweep("paper-fig10", {"load.mass": "17,-1"}, workers=1)


def test_the_store_drops_a_line_cut_by_a_kill(tmp_path):
    store = Store(tmp_path)
    store.append([{"run": 0, "x": 1.0}, {"run": 1, "x": 2.0}])
    store.close()
    with (tmp_path / "runs.jsonl").open("a") as handle:
        handle.write('{"run": 2, "x"')  # a kill -9 in the middle of a line
    assert set(read_runs(tmp_path)) == {0, 1}
    store = Store(tmp_path)  # reopening trims the cut line before appending
    store.append([{"run": 2, "x": 3.0}])
    store.close()
    assert set(read_runs(tmp_path)) == {0, 1, 2}


@pytest.mark.subprocess
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, -signal.SIGTERM)])
@pytest.mark.slow
def test_interrupted_then_resumed_every_run_exactly_once(tmp_path, sig, code):
    out = tmp_path / "c"
    args = [sys.executable, "-m", "pneumadrive", "sweep", "paper-fig10",
            "--set", f"{STRIBECK}=80:200:30", "--seeds", "2", "--workers", "1",
            "--out", str(out)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and len(read_runs(out)) < 1:
        time.sleep(0.1)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err.decode()[-3000:]
    partial = read_runs(out)
    assert 0 < len(partial) < 60, len(partial)
    assert not (out / "runs.csv").exists()  # the table is written only at the end
    done = subprocess.run(args + ["--resume"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    table = pd.read_parquet(out / "runs.parquet")
    assert sorted(table["run"]) == list(range(60))
    lines = (out / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 60 == len({json.loads(x)["run"] for x in lines})
    # and it is the table an uninterrupted campaign gives
    whole = sweep("paper-fig10", {STRIBECK: "80:200:30"}, seeds=2, workers=2)
    pd.testing.assert_frame_equal(table, whole, check_exact=True)


@pytest.mark.slow
def test_cli_set_on_run_equals_the_campaigns_row(tmp_path, capsys):
    assert main(["sweep", "paper-fig10", "--set", f"{STRIBECK}=120", "--seeds", "2",
                 "--workers", "1", "--out", str(tmp_path / "s")]) == 0
    row = pd.read_csv(tmp_path / "s" / "runs.csv").iloc[1]
    assert main(["run", "paper-fig10", "--set", f"{STRIBECK}=120", "--set", "sensors.seed=1",
                 "--out", str(tmp_path / "r")]) == 0
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert row["max_dynamic_error_m"] == m["max_dynamic_error_m"]
    assert row["mean_static_error_m"] == m["mean_static_error_m"]
    capsys.readouterr()
    assert main(["run", "paper-fig10", "--set", "friction.bogus=1"]) == 2
    assert "friction.bogus: unknown parameter" in capsys.readouterr().err
    assert main(["sweep", "paper-fig10", "--set", f"{STRIBECK}=1,2", "--out",
                 str(tmp_path / "s")]) == 2  # a folder with another campaign is refused


@pytest.mark.slow
def test_kept_series_are_the_runs_results(tmp_path):
    table = sweep("paper-fig10", {STRIBECK: "120"}, seeds=2, workers=2, out=tmp_path / "k",
                  keep_series=True)
    assert list(table["status"]) == ["ok", "ok"]
    scn = pn.load_scenario("paper-fig10").replace(**{STRIBECK: 120, "sensors.seed": 1})
    result = pn.run_scenario(scn).result
    with np.load(tmp_path / "k" / "series" / "run-000001.npz") as kept:
        np.testing.assert_array_equal(kept["y"], result["y"])
        np.testing.assert_array_equal(kept["t"], result.t)
        assert [(float(a), str(b)) for a, b in zip(kept["events_t"], kept["events_kind"])] \
            == [(e.t, e.kind) for e in result.events]
    with pytest.raises(pn.ParameterError, match="--keep-series: needs --out"):
        sweep("paper-fig10", {STRIBECK: "120"}, keep_series=True)
