"""The command line's figures: drawn by a second process or in this one, the same file;
a drawing process that dies costs nothing but time; a Result survives its .npz."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive._figures import Figures


@pytest.fixture(scope="module")
def experiment():
    return pn.run_scenario(pn.load_scenario("paper-fig10"))


def _pixels(path):
    from matplotlib.image import imread

    return imread(path)


def test_second_process_and_inline_draw_the_same_figure(experiment, tmp_path):
    exp = experiment
    with Figures(parallel=True) as fig:
        assert fig._proc is not None
        a = fig.experiment(exp.result, tmp_path / "a.png", title="t", metrics=exp.metrics)
        b = fig.experiment(exp.result, tmp_path / "b.png", title="t", metrics=exp.metrics)
        assert fig.finish() == [a, b]
    with Figures(parallel=False) as fig:
        c = fig.experiment(exp.result, tmp_path / "c.png", title="t", metrics=exp.metrics)
    assert np.array_equal(_pixels(a), _pixels(c)) and np.array_equal(_pixels(b), _pixels(c))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "b.png", "c.png"]


def test_a_dead_drawing_process_leaves_the_figure_to_this_one(experiment, tmp_path):
    exp = experiment
    fig = Figures(parallel=True)
    fig._proc.kill()
    fig._proc.wait()
    path = fig.experiment(exp.result, tmp_path / "fig.png", title="t", metrics=exp.metrics)
    assert fig.finish() == [path]
    assert _pixels(path).shape == (1300, 1000, 4)
    assert [p.name for p in tmp_path.iterdir()] == ["fig.png"]


def test_an_error_writes_no_figure(experiment, tmp_path):
    with pytest.raises(RuntimeError):
        with Figures(parallel=True) as fig:
            fig.experiment(experiment.result, tmp_path / "fig.png", title="t",
                           metrics=experiment.metrics)
            raise RuntimeError("the run failed")
    assert list(tmp_path.iterdir()) == []


def test_result_npz_round_trip(experiment, tmp_path):
    r = experiment.result
    q = pn.Result.from_npz(r.to_npz(tmp_path / "r.npz"))
    assert list(q.signals) == list(r.signals) and q.units == r.units
    for name in r.signals:
        assert q[name].dtype == r[name].dtype and np.array_equal(q[name], r[name])
    assert np.array_equal(q.t, r.t) and q.events == r.events
    assert q.sample_time == r.sample_time
    assert q.info["stiction_band"] == list(r.info["stiction_band"])


def test_a_thinned_result_keeps_every_extreme():
    t = np.arange(400_001) * 1e-3
    y = np.sin(t)
    y[123_457] = 9.0
    e = np.zeros_like(t)
    e[300_001] = -3.0  # an extreme of an array that is not a signal
    r = pn.Result(t=t, signals={"y": y, "z": np.cos(t)}, units={"y": "m", "z": "m"})
    th = r.thinned(1000, also=(e,))
    assert th.t.size <= 6 * 1000 + 500 and np.all(np.diff(th.t) > 0)
    assert th["y"].max() == 9.0 and t[300_001] in th.t
    size = -(-t.size // 1000)
    for k in (0, 99, 500, t.size // size - 1):
        for name in ("y", "z"):
            block = r[name][k * size:(k + 1) * size]
            assert block.min() in th[name] and block.max() in th[name]
    short = r.between(0, 1.0)
    assert short.thinned(1000) is short


def test_on_a_first_run_the_drawing_process_compiles_the_small_kernels(tmp_path):
    """With an empty cache folder, _compile_small_kernels writes the cache entries of the
    CSV writer and the metrics' kernels; with them there, it does not import numba."""
    import subprocess
    import sys

    env = {k: v for k, v in __import__("os").environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    code = ("import sys; from pneumadrive._figures import _compile_small_kernels as c; c(); "
            "print('numba' in sys.modules)")
    first = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300, check=True).stdout.split()
    again = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                           text=True, timeout=300, check=True).stdout.split()
    names = {p.name.split("-")[0] for p in tmp_path.glob("**/*.nbi")}
    assert {"_csvformat._format_rows", "metrics._statistics", "metrics._bursts"} <= names
    assert first == ["True"] and again == ["False"]


def test_a_first_run_compiles_the_integrator_in_the_drawing_process(tmp_path):
    """On an empty cache, `pneumadrive run` has its drawing process compile the
    integrator (Figures.compile_ahead) while it compiles the rest, and says so; the run
    is the run a warm cache gives, file for file but the figure's timing."""
    import json
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",
                                                             "PNEUMADRIVE_FIGURES")}
    env["XDG_CACHE_HOME"] = str(tmp_path / "cache")

    def run(out):
        return subprocess.run([sys.executable, "-m", "pneumadrive.cli", "run", "paper-fig10",
                               "--out", str(tmp_path / out)], env=env, capture_output=True,
                              text=True, timeout=600, check=True)

    first = run("first")
    assert "its integrator in a second process" in first.stderr
    assert any((tmp_path / "cache").glob("**/pneumadrive_plant_*.rk4_step__callee-*.nbi"))
    again = run("again")
    assert "compiling" not in again.stderr
    for name in ("metrics.json", "timeseries.csv", "events.csv"):
        a, b = (tmp_path / out / name for out in ("first", "again"))
        if name == "metrics.json":
            assert json.loads(a.read_text()) == json.loads(b.read_text())
        else:
            assert a.read_bytes() == b.read_bytes(), name
    assert (tmp_path / "first" / "figure.png").stat().st_size > 10_000
