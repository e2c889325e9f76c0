"""The interactive report of a run (pneumadrive.results.interactive): what it lists and
embeds, its refusals, and the page itself in a real browser (Debian's Chromium, driven by
Playwright): no JavaScript error, every panel drawn, a click on an event zooms to it at
full resolution, a screenshot that is not blank."""

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.cli.commands import main
from pneumadrive.results import interactive
from pneumadrive.results.result import Event, Result

pytest.importorskip("plotly")
pytestmark = pytest.mark.extras

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
#: the flags a closed network and a root user need (no sandbox, no background requests)
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def fig10_run(tmp_path_factory):
    """paper-fig10 on the bench chain, as `pneumadrive run` writes it."""
    folder = tmp_path_factory.mktemp("fig10") / "run"
    assert main(["run", "paper-fig10", "--out", str(folder)]) == 0
    return folder


# --- what a report lists and embeds --------------------------------------------------------

def _result(n=1001, ts=1e-3, **signals):
    t = np.arange(n) * ts
    base = {"y": np.zeros(n), "y_d": np.zeros(n), "ctrl_mode": np.zeros(n)}
    base.update(signals)
    return Result(t=t, signals=base, units={k: "1" for k in base}, sample_time=ts,
                  events=[Event(0.3, "impact+"), Event(0.2, "stick")])


def test_the_events_listed_are_the_metrics_and_the_signals():
    mode = np.zeros(1001)
    mode[400:700] = 1.0
    res = _result(ctrl_mode=mode)
    metrics = {"slip_events": [{"t": 0.5, "direction": "+", "travel_m": 2e-4,
                                "duration_s": 0.01, "after_switch": True}],
               "runaways": [{"t": 0.6}], "faults": [{"target": "position", "shape": "stuck",
                                                      "start": 0.1}],
               "guard_trip": {"t": 0.15, "reason": "position frozen"}}
    events = interactive.report_events(res, metrics)
    assert [(round(e["t"], 9), e["kind"]) for e in events] == [
        (0.1, "fault"), (0.15, "guard"), (0.3, "knock"), (0.4, "switch"), (0.5, "slip"),
        (0.6, "runaway"), (0.7, "switch")]
    assert events[4]["text"] == "slip +, 0.200 mm (after the switch)"
    assert events[3]["text"] == "switch position -> pressure"


def test_a_long_run_embeds_its_envelope_and_every_sample_near_each_event(monkeypatch):
    """Above FULL_SAMPLES: each bucket's extremes of every trace, and every sample within
    the window of each event; below it every sample."""
    monkeypatch.setattr(interactive, "FULL_SAMPLES", 5000)
    n = 20001
    rng = np.random.default_rng(1)
    y = np.cumsum(rng.standard_normal(n)) * 1e-6
    res = _result(n=n, y=y)
    series = interactive._series(res)
    events = [{"t": 7.0, "kind": "slip", "text": "", "span": 0.05}]
    keep, whole, _ = interactive._kept(res.t, series, events)
    assert not whole and keep.size < n
    near = np.flatnonzero(np.abs(res.t - 7.0) <= interactive.WINDOW - 1e-9)
    assert np.isin(near, keep).all()
    for _, _, values, _ in series:  # the envelope: each trace's extremes are kept
        assert values.argmax() in keep and values.argmin() in keep
    keep, whole, _ = interactive._kept(res.t[:4000], [(0, "y", y[:4000], None)], events)
    assert whole and keep.size == 4000


def test_a_report_replaces_only_its_own_file_and_only_when_told(fig10_run, tmp_path):
    res, metrics, scenario = interactive.load_run(fig10_run)
    mine = tmp_path / "mine.html"
    mine.write_text("<html>someone's page</html>", encoding="utf-8")
    with pytest.raises(pn.ParameterError, match="is not a pneumadrive report; it is never "
                                                 "replaced"):
        res.report(mine)
    assert mine.read_text(encoding="utf-8") == "<html>someone's page</html>"
    out = res.report(tmp_path / "r.html", metrics=metrics, scenario=scenario)
    with pytest.raises(pn.ParameterError, match="exists \\(give --overwrite"):
        res.report(out)
    res.report(out, overwrite=True)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial file
    with pytest.raises(pn.ParameterError, match="ends in .html"):
        res.report(tmp_path / "r.png")


def test_bad_folders_and_files_are_one_line_errors(fig10_run, tmp_path, capsys):
    def refused(folder, match):
        assert main(["report", str(folder)]) == 2
        err = capsys.readouterr().err
        assert match in err and err.count("\n") == 1, err

    refused(tmp_path, "holds no run (no metrics.json")
    refused(tmp_path / "nothing", "is not a folder")
    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(fig10_run / "metrics.json", bare)
    refused(bare, "holds a run without its time series")
    broken = tmp_path / "broken"
    shutil.copytree(fig10_run, broken)
    lines = (broken / "timeseries.csv").read_text(encoding="utf-8").splitlines()
    cells = lines[5].split(",")
    cells[3] = "abc"
    lines[5] = ",".join(cells)
    (broken / "timeseries.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    refused(broken, "line 6, column 'a [m/s^2]': 'abc' is not a number")
    (broken / "metrics.json").write_text("{not json", encoding="utf-8")
    refused(broken, "metrics.json: damaged")
    assert not (broken / "report.html").exists()


# --- the page in a real browser ------------------------------------------------------------

@pytest.fixture(scope="module")
def browser():
    sync_api = pytest.importorskip("playwright.sync_api")
    if not Path(CHROMIUM).exists():
        if os.environ.get("PNEUMADRIVE_REQUIRE_BROWSER") == "1":
            pytest.fail(f"no Chromium at {CHROMIUM} (.ci/run installs Debian's chromium)")
        pytest.skip("no Chromium on this machine (Debian's package chromium)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


def _open(browser, path):
    """The page, its console errors, and the seconds until the plot was drawn."""
    import time

    page = browser.new_page(viewport={"width": 1400, "height": 1500})
    errors = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    start = time.perf_counter()
    page.goto(Path(path).resolve().as_uri())
    page.wait_for_function("window.pneumadriveReport && window.pneumadriveReport.ready",
                           timeout=120_000)
    return page, errors, time.perf_counter() - start


def _not_blank(png: Path) -> None:
    import matplotlib.image

    pixels = matplotlib.image.imread(str(png))[..., :3]
    assert pixels.std() > 0.05, "a blank page"
    assert (pixels.mean(axis=2) < 0.5).mean() > 0.005, "no lines drawn"


def _screenshot_path(tmp_path, name):
    folder = os.environ.get("PNEUMADRIVE_SCREENSHOTS")
    return Path(folder) / name if folder else tmp_path / name


def _check_page(page, errors, n_traces_min=12):
    assert errors == []
    drawn = page.evaluate("""() => document.getElementById('plot').data.map(
        d => [d.xaxis, d.x.length])""")
    axes = {axis for axis, n in drawn if n > 1}
    assert axes == {"x", "x2", "x3", "x4", "x5", "x6"}, drawn  # every panel drew its traces
    assert len(drawn) >= n_traces_min
    svg = page.evaluate("() => document.querySelectorAll('.scatterlayer .trace path.js-line')"
                        ".length")
    assert svg >= len(drawn) - 2  # the traces are drawn, not only held


def _click_event(page, index):
    """Click the index-th listed event; returns its time, its span and the x range."""
    item = page.locator("#events li.ev").nth(index)
    t, span = float(item.get_attribute("data-t")), float(item.get_attribute("data-span"))
    item.click()
    page.wait_for_function(f"""() => {{ const r = document.getElementById('plot').layout
        .xaxis.range; return Math.abs(r[0] - {t - span}) < 1e-6
        && Math.abs(r[1] - {t + span}) < 1e-6; }}""", timeout=30_000)
    page.wait_for_timeout(300)
    return t, span


@pytest.mark.slow
def test_a_runs_report_in_a_real_browser(fig10_run, browser, tmp_path):
    """paper-fig10 on the bench chain: no JavaScript error, six panels drawn, the event
    list holds the run's slips and switches, a click on the runaway zooms the shared time
    axis to it and every sample there is drawn (40 s at 1 kHz: every sample embedded)."""
    assert main(["report", str(fig10_run)]) == 0
    report = fig10_run / "report.html"
    page, errors, seconds = _open(browser, report)
    _check_page(page, errors)
    kinds = page.evaluate("() => [...document.querySelectorAll('#events li.ev')].map("
                          "li => li.className)")
    metrics = json.loads((fig10_run / "metrics.json").read_text())
    assert sum("slip" in k for k in kinds) == len(metrics["slip_events"])
    assert sum("runaway" in k for k in kinds) == len(metrics["runaways"]) >= 1
    index = next(i for i, k in enumerate(kinds) if "runaway" in k)
    t, span = _click_event(page, index)
    xs = page.evaluate("() => document.getElementById('plot').data[1].x")
    assert min(xs) <= t - span + 1e-3 and max(xs) >= t + span - 1e-3
    assert np.allclose(np.diff(xs), 1e-3)  # every sample of the window, none skipped
    shot = _screenshot_path(tmp_path, "report-paper-fig10.png")
    page.screenshot(path=str(shot))
    _not_blank(shot)
    page.close()
    print(f"paper-fig10 report: {report.stat().st_size / 1e6:.1f} MB, drawn in {seconds:.1f} s")


@pytest.mark.slow
def test_a_long_runs_report_is_exact_around_its_events(fig10_run, browser, tmp_path,
                                                       monkeypatch):
    """The long-run form (an envelope and windows) in the browser: at full resolution in
    the window of each event, and the whole run's extremes in the overview (here a 40 s
    run embedded as a long one: FULL_SAMPLES lowered)."""
    monkeypatch.setattr(interactive, "FULL_SAMPLES", 10_000)
    res, metrics, scenario = interactive.load_run(fig10_run)
    report = res.report(tmp_path / "long.html", metrics=metrics, scenario=scenario)
    page, errors, _ = _open(browser, report)
    _check_page(page, errors)
    data = page.evaluate("() => [window.pneumadriveReport.data.embedded, "
                         "window.pneumadriveReport.data.samples]")
    assert data[0] < data[1] == res.t.size
    overview = page.evaluate("() => document.getElementById('plot').data[1].y")
    y = res["y"] * 1e3
    assert max(overview) == pytest.approx(y.max(), rel=1e-6)  # the envelope's extremes
    assert min(overview) == pytest.approx(y.min(), rel=1e-6)
    t, span = _click_event(page, 0)
    xs = np.array(page.evaluate("() => document.getElementById('plot').data[1].x"))
    inside = xs[np.abs(xs - t) < interactive.WINDOW - 2e-3]
    assert inside.size > 10 and np.allclose(np.diff(inside), 1e-3)
    page.close()


@pytest.mark.slow
def test_run_writes_its_report_beside_its_outputs(tmp_path, browser):
    """`run --report` (paper-fig9, ideal sensors) writes report.html with the run's files;
    its metrics table and scenario listing are there."""
    out = tmp_path / "fig9"
    assert main(["run", "paper-fig9", "--sensors", "ideal", "--report", "--out",
                 str(out)]) == 0
    page, errors, _ = _open(browser, out / "report.html")
    _check_page(page, errors, n_traces_min=10)
    text = page.inner_text("body")
    assert "max dynamic error, measured" in text and "[trajectory]" in text
    assert "numba" in text and "plotly" in text  # the versions
    page.close()


# --- a campaign's report -------------------------------------------------------------------

@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    """paper-fig10 over two masses and four seeds (8 runs), its series kept."""
    folder = tmp_path_factory.mktemp("campaign") / "sweep"
    assert main(["sweep", "paper-fig10", "--set", "load.mass=15 kg,19 kg", "--seeds", "4",
                 "--keep-series", "--workers", "1", "--out", str(folder)]) == 0
    return folder


@pytest.mark.slow
@pytest.mark.subprocess
def test_a_campaigns_report_and_its_runs_reports(campaign, tmp_path, capsys):
    """`report CAMPAIGN --run ID`: the run's report from its kept series, and from a run
    again when no series is kept; either way its metrics are the table's row (same
    machine, same version: to the last digit written)."""
    from pneumadrive.experiments.campaign import report as creport

    assert main(["report", str(campaign), "--run", "1", "--run", "6"]) == 0
    assert (campaign / "report.html").is_file()
    for run in (1, 6):
        assert (campaign / "reports" / f"run-{run:06d}.html").is_file()
    _, rows = creport.load_campaign(campaign)
    for run in (1, 6):
        result, metrics, _, how = creport.run_of(campaign, run)
        assert "kept series" in how
        assert creport._differences(metrics, rows[run]) == []
    again = tmp_path / "again"
    shutil.copytree(campaign, again, ignore=shutil.ignore_patterns("series", "report*"))
    result, metrics, scenario, how = creport.run_of(again, 5)
    assert "run again" in how and creport._differences(metrics, rows[5]) == []
    assert scenario["bench"]["load"]["mass"] == "19.0 kg"  # run 5: the second mass
    # refusals: one line each, nothing written
    capsys.readouterr()
    assert main(["report", str(campaign), "--run", "99"]) == 2
    assert "the campaign's runs are 0 to 7" in capsys.readouterr().err
    assert main(["report", str(campaign)]) == 2
    assert "exists (give --overwrite" in capsys.readouterr().err
    broken = tmp_path / "broken"
    shutil.copytree(campaign, broken, ignore=shutil.ignore_patterns("series", "report*"))
    (broken / "campaign.json").write_text("{", encoding="utf-8")
    assert main(["report", str(broken)]) == 2
    assert "campaign.json: damaged" in capsys.readouterr().err
    assert not (broken / "report.html").exists()
    # the campaign's folder with its reports is still a campaign's: --resume accepts it
    assert main(["sweep", "paper-fig10", "--set", "load.mass=15 kg,19 kg", "--seeds", "4",
                 "--keep-series", "--workers", "1", "--out", str(campaign), "--resume"]) == 0


@pytest.mark.slow
def test_a_campaigns_report_in_a_real_browser(campaign, browser, tmp_path):
    """The runs table sorts and filters (the plots follow it), the histogram and the
    scatter hold every run, a click on a point picks its run in the table, and a built
    run's report is linked and opens."""
    from pneumadrive.experiments.campaign import report as creport

    creport.write_campaign_report(campaign, runs=[2], out=tmp_path / "c.html")
    shutil.copytree(campaign / "reports", tmp_path / "reports")
    page, errors, _ = _open(browser, tmp_path / "c.html")
    assert errors == []
    _, rows = creport.load_campaign(campaign)
    counts = page.evaluate("() => [document.getElementById('hist').data[0].x.length, "
                           "document.getElementById('scatter').data[0].x.length]")
    assert counts == [len(rows), len(rows)]
    header = page.locator("th[data-col='max_dynamic_error_m']")
    header.click()
    header.click()  # descending
    first = int(page.locator("#runs tbody tr").first.get_attribute("data-run"))
    assert first == max(rows, key=lambda r: r["max_dynamic_error_m"])["run"]
    page.fill("input[data-col='slip_events']", ">=1")
    want = sum(r["slip_events"] >= 1 for r in rows)
    assert page.locator("#runs tbody tr").count() == want
    assert page.evaluate("() => document.getElementById('hist').data[0].x.length") == want
    page.fill("input[data-col='slip_events']", "")
    point = page.locator("#scatter .scatterlayer .points path").nth(0)
    box = point.bounding_box()
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.wait_for_function("() => window.pneumadriveReport.pick !== null", timeout=10_000)
    picked = page.evaluate("() => window.pneumadriveReport.pick")
    assert page.locator(f"#runs tbody tr.picked[data-run='{picked}']").count() == 1
    mass = page.evaluate("() => document.getElementById('scatter').data[0].x[0]")
    assert rows[picked]["load.mass"] == mass  # a point of the clicked one's column
    shot = _screenshot_path(tmp_path, "report-campaign.png")
    page.screenshot(path=str(shot))
    _not_blank(shot)
    link = page.locator("#runs tbody tr[data-run='2'] a")
    assert link.get_attribute("href") == "reports/run-000002.html"
    link.click()
    page.wait_for_function("window.pneumadriveReport && window.pneumadriveReport.ready",
                           timeout=60_000)
    _check_page(page, errors)
    page.close()


# --- a calibration's report ----------------------------------------------------------------

@pytest.fixture(scope="module")
def calibration_folder(tmp_path_factory):
    """A drive recording of paper-fig9's first 15 s (a 10 % larger dead volume P, through
    the bench chain) calibrated for that volume, and a held-out one: `report=True`."""
    import dataclasses

    from pneumadrive.calibration.recording import Recording

    true = pn.default_bench().replace(**{"cylinder.dead_volume_p": 1.1e-4})

    def recording(name, seed):
        from pneumadrive.experiments.scenario import Scenario

        data = pn.load_scenario("paper-fig9").replace(**{"sensors.seed": seed}).to_dict()
        data["trajectory"]["moves"] = data["trajectory"]["moves"][:2]
        data["trajectory"]["end"] = "15 s"
        scn = dataclasses.replace(Scenario.from_dict(data), bench=true)
        r = pn.run_scenario(scn).result
        return Recording(path=Path(f"{name}.csv"), kind="drive", t=np.asarray(r.t),
                         signals={k: np.asarray(r[k]) for k in
                                  ("u_P", "u_N", "y_meas", "p_P_meas", "p_N_meas")})

    cal = pn.calibrate([recording("fitted", 1)], validate=[recording("held-out", 2)],
                       free=["cylinder.dead_volume_p"], progress=False, figures=False,
                       report=True)
    folder = tmp_path_factory.mktemp("cal") / "cal"
    cal.write(folder)
    return folder, cal


@pytest.mark.slow
def test_a_calibrations_report_in_a_real_browser(calibration_folder, browser, tmp_path):
    """Each recording against the model with its residuals (the held-out one too), the
    intervals and the correlation heat map: drawn, no JavaScript error; the residual
    drawn is the model's reading minus the recorded one."""
    folder, cal = calibration_folder
    page, errors, _ = _open(browser, folder / "report.html")
    assert errors == []
    names = page.evaluate("() => document.getElementById('signals').data.map(d => d.name)")
    assert names == [f"{s} {w}" for s in ("y_meas", "p_P_meas", "p_N_meas")
                     for w in ("recorded", "model", "residual")]
    drawn = page.evaluate("() => document.getElementById('signals').data.map(d => d.x.length)")
    assert min(drawn) > 100
    page.select_option("#which", "1")
    page.wait_for_timeout(300)
    series = cal.series[1]
    assert series["role"] == "validated"
    y = page.evaluate("() => document.getElementById('signals').data.map(d => d.y)")
    name, unit, recorded, model = series["signals"][0]
    assert max(y[0]) == pytest.approx(recorded.max(), rel=1e-6)  # the envelope keeps it
    assert max(y[2]) == pytest.approx((model - recorded).max(), rel=1e-4, abs=1e-6)
    heat = page.evaluate("() => document.getElementById('correlation').data[0].z")
    assert heat == cal.correlation["matrix"]
    bars = page.evaluate("() => document.getElementById('estimates').data[0].y")
    assert bars == list(cal.estimates)
    text = page.inner_text("body")
    assert "cylinder.dead_volume_p" in text and "held-out" in text
    shot = _screenshot_path(tmp_path, "report-calibration.png")
    page.screenshot(path=str(shot), full_page=True)
    _not_blank(shot)
    page.close()
