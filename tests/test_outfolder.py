"""A command's output folder is whole or absent: written aside and renamed, an earlier
run replaced only on --overwrite, someone else's files never touched, an interruption
never leaving a folder that looks complete."""

import os
import signal
import subprocess
import sys
import time

import pytest

from pneumadrive.cli.commands import main


def _names(folder):
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.slow
def test_an_earlier_run_is_refused_then_replaced_whole_with_overwrite(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "paper-fig10", "--seeds", "2", "--out", str(out)]) == 0
    assert "seeds.json" in _names(out)
    before = (out / "metrics.json").read_bytes()
    assert main(["run", "paper-fig10", "--sensors", "ideal", "--out", str(out)]) == 2
    assert "holds an earlier run; give another folder, or --overwrite" in capsys.readouterr().err
    assert (out / "metrics.json").read_bytes() == before
    assert main(["run", "paper-fig10", "--sensors", "ideal", "--overwrite",
                 "--out", str(out)]) == 0
    # replaced whole: the earlier run's seeds.json does not linger beside the new metrics
    assert _names(out) == ["events.csv", "figure.png", "metrics.json", "timeseries.csv"]
    assert (out / "metrics.json").read_bytes() != before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_a_folder_with_other_files_is_never_replaced(tmp_path, capsys):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    assert main(["run", "paper-fig10", "--overwrite", "--out", str(out)]) == 2
    assert "holds files pneumadrive did not write (thesis.tex)" in capsys.readouterr().err
    assert _names(out) == ["thesis.tex"]


@pytest.mark.parametrize("where, message", [
    ("", "give a folder name"),
    (".", "names the current folder"),
    ("..", "one above it"),
])
def test_out_naming_the_current_folder_or_above_is_refused(tmp_path, monkeypatch, capsys,
                                                           where, message):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["run", "paper-fig10", "--out", where]) == 2
    assert message in capsys.readouterr().err
    assert _names(work) == []


def test_out_naming_a_file_is_refused_before_running(tmp_path, capsys):
    target = tmp_path / "a-file"
    target.write_text("x")
    assert main(["run", "paper-fig10", "--out", str(target)]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert _names(tmp_path) == ["a-file"]


def test_seeds_with_ideal_sensors_writes_nothing(tmp_path, capsys):
    out = tmp_path / "x"
    assert main(["run", "paper-fig10", "--sensors", "ideal", "--seeds", "3",
                 "--out", str(out)]) == 2
    assert "sensors are ideal" in capsys.readouterr().err
    assert not out.exists() and _names(tmp_path) == []


def _compare(out):
    env = {k: v for k, v in os.environ.items()}
    return subprocess.Popen([sys.executable, "-c", "import sys; from pneumadrive.cli.commands import "
                             "main; sys.exit(main())", "compare", "paper-fig9", "paper-fig10",
                             "--sensors", "both", "--out", str(out)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


@pytest.fixture(scope="module")
def whole_compare(tmp_path_factory):
    """A whole compare: how long it takes here with the kernels cached (to interrupt
    others at fractions of it) and the folder it writes. A first compare warms the cache:
    timed on an empty one, the interrupted runs after it would all end in time."""
    warm = tmp_path_factory.mktemp("warm") / "warm"
    assert _compare(warm).wait(timeout=600) == 0
    out = tmp_path_factory.mktemp("whole") / "whole"
    t0 = time.perf_counter()
    assert _compare(out).wait(timeout=300) == 0
    return time.perf_counter() - t0, out


@pytest.mark.subprocess
@pytest.mark.parametrize("how", ["SIGINT", "SIGTERM", "SIGKILL"])
@pytest.mark.slow
def test_an_interrupted_compare_leaves_no_folder_that_looks_complete(tmp_path, how,
                                                                     whole_compare):
    """Interrupted at several times: the folder is either absent or whole (all four
    runs' files), and only a kill -9 may leave a hidden folder named partial."""
    whole, reference = whole_compare
    expected = _names(reference)
    assert len(expected) == 4
    interrupted = 0
    for i, frac in enumerate((0.3, 0.6, 0.85)):
        out = tmp_path / f"cut-{i}"
        proc = _compare(out)
        time.sleep(frac * whole)
        proc.send_signal(getattr(signal, how))
        proc.wait(timeout=120)
        leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(f".cut-{i}")]
        if out.exists():  # finished before the signal: whole
            assert _names(out) == expected
            for sub in out.iterdir():
                assert _names(sub) == _names(reference / sub.name)
        else:
            interrupted += 1
        if how == "SIGKILL":
            assert all(".partial-" in name for name in leftovers)
        else:
            assert leftovers == []
    assert interrupted >= 2  # the checks above saw interrupted runs, not only whole ones
