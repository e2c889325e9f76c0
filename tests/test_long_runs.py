"""Long runs (issue 13): noise that depends only on the seed and the sample, runs cut into
chunks that are the same run, every Nth sample kept with memory flat, and a run too big
refused before anything is allocated."""

import importlib
import json
import subprocess
import sys

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.experiments.scenario import build_controller
from pneumadrive.sensing.sensors import NOISE_BLOCK, noise_table

simulate_module = importlib.import_module("pneumadrive.engine.simulate")  # the function is pn's


@pytest.fixture(scope="module")
def fig10():
    scn = pn.load_scenario("paper-fig10")
    return scn, pn.identify(scn.bench)[0]


def _run(scn, model, **kw):
    return pn.simulate(scn.bench, build_controller(scn, model), trajectory=scn.trajectory,
                       sample_time=scn.sample_time, substeps=scn.substeps, sensors=scn.sensors,
                       **kw)


@pytest.mark.parametrize("start, samples", [(0, 1), (0, NOISE_BLOCK + 3), (5, 17),
                                            (NOISE_BLOCK - 2, 4), (3 * NOISE_BLOCK + 1, 9000)])
def test_the_noise_of_a_sample_depends_only_on_the_seed_and_its_index(start, samples):
    chain = pn.SensorChain(seed=11)
    whole = noise_table(chain, start + samples)
    np.testing.assert_array_equal(noise_table(chain, samples, start), whole[:, start:])
    assert not np.array_equal(noise_table(pn.SensorChain(seed=12), samples, start),
                              whole[:, start:])


@pytest.mark.parametrize("start, samples", [(0, 10 * NOISE_BLOCK + 1), (7, 3 * NOISE_BLOCK)])
def test_the_noise_drawn_by_threads_is_the_noise_drawn_in_order(monkeypatch, start, samples):
    """The blocks are drawn by a pool of threads and this one (sensors._noise_pool); the
    table is the one drawn block after block, in one thread."""
    from concurrent.futures import ThreadPoolExecutor

    import pneumadrive.sensing.sensors as sensors

    chain = pn.SensorChain(seed=5)
    with ThreadPoolExecutor(max_workers=3) as pool:
        monkeypatch.setattr(sensors, "_POOL", [pool])
        threaded = noise_table(chain, samples, start)
    monkeypatch.setattr(sensors, "_POOL", [None])
    np.testing.assert_array_equal(threaded, noise_table(chain, samples, start))


def test_a_short_run_is_the_start_of_a_longer_one(fig10):
    """With the bench chain and the same seed, a 20 s run and the first 20 s of a 40 s
    run are the same to the bit (they used to differ: the noise was drawn row by row)."""
    scn, model = fig10
    short, long = _run(scn, model, duration=20.0), _run(scn, model, duration=40.0)
    n = short.t.size
    for name in ("y", "p_P", "u_P", "y_meas", "a_meas"):
        np.testing.assert_array_equal(short[name][:-1], long[name][:n - 1], err_msg=name)


def test_keeping_every_nth_sample_is_the_same_run(fig10, monkeypatch):
    """Cut into chunks (small here, so that there are seven, one of them shorter), the
    run keeps the full run's every 10th sample and its events, to the bit."""
    scn, model = fig10
    full = _run(scn, model)
    monkeypatch.setattr(simulate_module, "_CHUNK", 6_007)
    kept = _run(scn, model, record_every=10)
    assert kept.sample_time == pytest.approx(10 * scn.sample_time)
    assert kept.info["record_every"] == 10 and kept.t.size == 4001
    for name, values in kept.signals.items():
        np.testing.assert_array_equal(values, full[name][::10], err_msg=name)
    assert [(e.t, e.kind) for e in kept.events] == [(e.t, e.kind) for e in full.events]
    m = pn.compute_metrics(kept, scn.metrics)
    assert len(m["slip_events"]) == len(pn.compute_metrics(full, scn.metrics)["slip_events"])


def test_a_long_run_goes_in_chunks_and_is_the_same_run(fig10, monkeypatch):
    """A run longer than a chunk (small here: seven of them) is computed chunk by chunk,
    its reference and noise one chunk at a time, and is the one-call run to the bit."""
    scn, model = fig10
    whole = _run(scn, model)
    monkeypatch.setattr(simulate_module, "_CHUNK", 6_007)
    chunked = _run(scn, model)
    assert "record_every" not in chunked.info and chunked.t.size == whole.t.size
    for name, values in chunked.signals.items():
        np.testing.assert_array_equal(values, whole[name], err_msg=name)
    assert [(e.t, e.kind) for e in chunked.events] == [(e.t, e.kind) for e in whole.events]


def test_keeping_every_nth_sample_is_refused_where_it_cannot_hold(fig10):
    scn, model = fig10
    with pytest.raises(pn.ParameterError, match="record_every = 7: the run's 40000 samples"):
        _run(scn, model, record_every=7)
    with pytest.raises(pn.ParameterError, match="record_every = 0"):
        _run(scn, model, record_every=0)
    with pytest.raises(pn.ParameterError, match="record_every: needs a built-in controller"):
        _run(scn, model, record_every=10, compiled=False)
    with pytest.raises(pn.ParameterError, match="record_every: only in closed loop"):
        pn.simulate(scn.bench, np.zeros((100, 2)), record_every=10)


# the peak resident memory of the run's own process: VmHWM, which starts afresh at exec
# (getrusage's ru_maxrss would carry the forking pytest process's size over the exec)
PEAK = """
import sys
from pneumadrive.cli.commands import main
status = main(sys.argv[1:])
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(status, hwm.split()[1])
"""


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_1e4_s_run_keeping_every_10th_sample_stays_under_1_gb(tmp_path):
    out = tmp_path / "long"
    done = subprocess.run([sys.executable, "-c", PEAK, "run", "paper-fig10", "--set",
                           "trajectory.end=10000", "--record-every", "10", "--sensors", "ideal",
                           "--out", str(out)], capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    status, peak_kb = done.stdout.split()[-2:]
    assert status == "0"
    assert int(peak_kb) * 1024 < 1e9  # the peak resident memory of the whole process
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["run"]["record_every"] == 10
    with (out / "timeseries.csv").open() as f:
        rows = sum(1 for _ in f)
    assert rows == 1_000_001 + 1  # every 10th of 1e7 samples, and the header


def test_a_1e6_s_run_keeping_every_sample_is_refused_before_allocating(tmp_path, capsys):
    from pneumadrive.cli.commands import main

    out = tmp_path / "huge"
    assert main(["run", "paper-fig10", "--set", "trajectory.end=1e6", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "1,000,000,001 samples" in err and "GiB, above the limit" in err
    assert "--record-every" in err and not out.exists()


@pytest.mark.subprocess
@pytest.mark.slow
def test_a_4000_s_run_at_full_rate_is_streamed_under_a_gigabyte(tmp_path):
    """4 million samples: in memory the run's table (t and 26 signal rows) alone would take
    0.86 GB (1.25 GB peak before streaming); streamed, the CSV goes to disk chunk by chunk
    and t and 10 signals stay."""
    out = tmp_path / "long"
    done = subprocess.run([sys.executable, "-c", PEAK, "run", "paper-fig10", "--set",
                           "trajectory.end=4000", "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-2000:]
    status, peak_kb = done.stdout.split()[-2:]
    assert status == "0"
    assert int(peak_kb) * 1024 < 0.8e9
    with (out / "timeseries.csv").open() as f:
        header = f.readline()
        rows = 1 + sum(1 for _ in f)
    assert rows == 4_000_001 + 1 and header.count(",") == 25  # t and 25 signals
    assert json.loads((out / "metrics.json").read_text())["run"]["record_every"] == 1
    assert (out / "figure.png").stat().st_size > 20_000


@pytest.mark.slow
def test_a_streamed_run_writes_the_same_files_as_one_in_memory(tmp_path, monkeypatch):
    """Cut into chunks of 6007 samples (the figure's buckets of 21 samples rounding them
    down to 6006), a streamed run's CSV, metrics, events and figure are byte for byte
    the in-memory run's."""
    from pneumadrive.cli.commands import main

    assert main(["run", "paper-fig10", "--out", str(tmp_path / "memory")]) == 0
    monkeypatch.setattr(simulate_module, "_CHUNK", 6_007)
    assert main(["run", "paper-fig10", "--out", str(tmp_path / "stream")]) == 0
    for name in ("timeseries.csv", "metrics.json", "events.csv", "figure.png"):
        assert ((tmp_path / "memory" / name).read_bytes()
                == (tmp_path / "stream" / name).read_bytes()), name
    assert sorted(p.name for p in (tmp_path / "stream").iterdir()) == sorted(
        p.name for p in (tmp_path / "memory").iterdir())


@pytest.mark.slow
@pytest.mark.extras
def test_npz_and_parquet_are_streamed_to_the_same_results(tmp_path, monkeypatch):
    """--format npz and parquet held the whole run in memory; streamed (each signal
    appended to its own .npy, a Parquet row group a chunk), they read back as the
    in-memory run's files do, bit for bit, and the CSV beside them is byte for byte."""
    from pneumadrive.cli.commands import main
    from pneumadrive.results.result import Result

    formats = ["--format", "csv,npz,parquet"]
    assert main(["run", "paper-fig10", *formats, "--out", str(tmp_path / "memory")]) == 0
    monkeypatch.setattr(simulate_module, "_CHUNK", 6_007)
    assert main(["run", "paper-fig10", *formats, "--out", str(tmp_path / "stream")]) == 0
    names = sorted(p.name for p in (tmp_path / "memory").iterdir())
    assert sorted(p.name for p in (tmp_path / "stream").iterdir()) == names
    assert ((tmp_path / "memory" / "timeseries.csv").read_bytes()
            == (tmp_path / "stream" / "timeseries.csv").read_bytes())
    for reader, name in ((Result.from_npz, "timeseries.npz"),
                         (Result.from_parquet, "timeseries.parquet")):
        a, b = reader(tmp_path / "memory" / name), reader(tmp_path / "stream" / name)
        assert np.array_equal(a.t, b.t) and list(a.signals) == list(b.signals), name
        for signal in a.signals:
            assert np.array_equal(a[signal], b[signal]), (name, signal)
        assert a.units == b.units and a.events == b.events, name
        assert a.sample_time == b.sample_time and a.info == b.info, name


def test_a_stream_needs_the_compiled_path(fig10):
    from pneumadrive.engine.stream import Stream

    scn, model = fig10
    with pytest.raises(pn.ParameterError, match="stream: needs a built-in controller"):
        _run(scn, model, compiled=False, stream=Stream(40_001))


def _put_noise_sum(queue, seed):
    queue.put(float(noise_table(pn.SensorChain(seed=seed), 5 * NOISE_BLOCK).sum()))


@pytest.mark.skipif(sys.platform == "win32", reason="fork")
def test_a_process_forked_after_the_noise_threads_draws_its_own_noise():
    """A forked process (a campaign's worker) has none of the parent's noise threads: it
    makes its own pool instead of waiting forever on the parent's (it used to hang)."""
    import multiprocessing

    import pneumadrive.sensing.sensors as sensors

    expected = float(noise_table(pn.SensorChain(seed=3), 5 * NOISE_BLOCK).sum())
    assert sensors._POOL and sensors._POOL[0] is not None   # the pool exists here
    context = multiprocessing.get_context("fork")
    queue = context.Queue()
    child = context.Process(target=_put_noise_sum, args=(queue, 3))
    child.start()
    child.join(60)
    if child.is_alive():
        child.kill()
        pytest.fail("the forked process waited on its parent's noise threads")
    assert queue.get(timeout=10) == expected
