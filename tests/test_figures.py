"""The command line's figures: drawn by a second process or in this one, the same file;
a drawing process that dies costs nothing but time; a Result survives its .npz."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.cli.figures import Figures


@pytest.fixture(scope="module")
def experiment():
    return pn.run_scenario(pn.load_scenario("paper-fig10"))


def _pixels(path):
    from matplotlib.image import imread

    return imread(path)


@pytest.mark.slow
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
