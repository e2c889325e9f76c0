"""The command line, end to end (in-process through main(argv), and as the installed script)."""

import csv
import shutil
import subprocess
import sys

import pytest

from pneumadrive.cli import main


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
    assert main(["bench", "--bench", str(path)]) == 0
    assert "[friction]" in capsys.readouterr().out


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
    text = (tmp_path / "b.toml").read_text().replace('mass = "17.0 kg"', 'mass = "-17 kg"')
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


def test_installed_console_script(tmp_path):
    exe = shutil.which("pneumadrive")
    cmd = [exe] if exe else [sys.executable, "-m", "pneumadrive.cli"]
    from pneumadrive import default_bench
    bad = tmp_path / "bad.toml"
    bad.write_text(default_bench().to_toml().replace("[load]\n", "[load]\nsize = 3\n"))
    proc = subprocess.run(cmd + ["simulate", "--bench", str(bad)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "load.size: unknown parameter" in proc.stderr
