"""An interactive report of a run: one self-contained HTML file to explore in a browser.

The signals in linked panels (position and reference with the error, pressures with their
references, forces with the stiction band, commands, modes) on one shared time axis, zoom
and pan; the run's slips, runaways, supervisor switches, end-stop knocks and faults
listed, a click on one zooming to it; the metrics beside the paper's values; the scenario
and bench with their units; the software versions.

Built with plotly (the ``report`` extra): its JavaScript is one file embedded in the
report (nothing is fetched: the file opens offline), linked subplots share one x axis
natively, and its figures are plain JSON, so that a test can read what a panel drew.
(Bokeh would serve as well; plotly is the one python-control's and pandas' users meet
most.) The report draws with SVG, not WebGL: a headless or remote browser without a GPU
draws it too.

Full resolution wherever one zooms: the samples are embedded as base64 arrays (t in
float64, the signals in float32, far below any sensor's resolution) and the page's
script draws, for the visible time span, every sample when there are at most
:data:`POINTS` of them, else each bucket's lowest and highest (the line looks the same).
A run of more than :data:`FULL_SAMPLES` samples embeds the buckets' extremes of the whole
run (an envelope) and every sample within :data:`WINDOW` of each listed event, so that
a 4000 s run stays a file a browser opens in seconds and each event is exact.
"""

from __future__ import annotations

import base64
import html
import json
import platform
from pathlib import Path

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.results.result import Event, Result, extreme_indices

#: the most samples a report embeds whole; a longer run embeds an envelope and windows
FULL_SAMPLES = 250_000
#: points the page draws per trace for the visible span (each bucket's extremes)
POINTS = 3000
#: the envelope of a long run: buckets over the whole run
ENVELOPE_BUCKETS = 6000
#: every sample within this of a listed event is embedded in a long run's report [s]
WINDOW = 0.25
#: the most samples a long run's event windows embed (windows narrow to fit)
WINDOW_BUDGET = 500_000
#: the most events listed (and windowed); more are counted, not listed
MAX_EVENTS = 3000
#: the marker of a report this module wrote (the only HTML file it replaces)
GENERATOR = "pneumadrive report"

#: (panel title, axis label, [(signal or (a, "-", b), scale, legend, dash)])
PANELS = (
    ("position", "y [mm]", (("y_d", 1e3, "y_d (reference)", "dash"), ("y", 1e3, "y (true)", None),
                            ("y_meas", 1e3, "y_meas (measured)", "dot"))),
    ("error", "error [mm]", ((("y", "-", "y_d"), 1e3, "y - y_d (true)", None),
                             (("y_meas", "-", "y_d"), 1e3, "y_meas - y_d (measured)", "dot"))),
    ("pressures", "p [bar]", (("p_P", 1e-5, "p_P", None), ("p_N", 1e-5, "p_N", None),
                              ("p_P_d", 1e-5, "p_P_d (held)", "dash"),
                              ("p_N_d", 1e-5, "p_N_d (held)", "dash"),
                              ("p_P_meas", 1e-5, "p_P_meas", "dot"),
                              ("p_N_meas", 1e-5, "p_N_meas", "dot"))),
    ("forces", "F [N]", (("F_a", 1.0, "F_a (applied)", None), ("F_f", 1.0, "F_f (friction)", None))),
    ("commands", "u [V]", (("u_P", 1.0, "u_P", None), ("u_N", 1.0, "u_N", None))),
    ("modes", "mode", (("mode", 1.0, "friction mode (+1 slip+, 0 stick, -1 slip-)", None),
                       ("ctrl_mode", 1.0, "controller mode (0 position, 1 pressure, -1 guard)",
                        "dash"))),
)

#: the signals drawn only where the controller holds the pressures (ctrl_mode 1)
HELD = ("p_P_d", "p_N_d")

#: the metrics a report tables, with their scale and unit, and the paper's key
METRIC_ROWS = (
    ("max_dynamic_error_measured_m", 1e3, "mm", "max dynamic error, measured", "max_dynamic_error"),
    ("max_dynamic_error_m", 1e3, "mm", "max dynamic error, true", None),
    ("mean_static_error_measured_m", 1e3, "mm", "mean static error, measured", "mean_static_error"),
    ("mean_static_error_m", 1e3, "mm", "mean static error, true", None),
    ("slip_events", None, "", "slip events in static phases", "slip_events"),
    ("slip_events_after_switch", None, "", "slip events after the switch", None),
    ("runaways", None, "", "runaways while held", None),
    ("micro_slip_events", None, "", "micro-slips", None),
    ("pressure_drift_pa_per_s", 1e-3, "kPa/s", "pressure drift", None),
    ("min_stiction_margin_n", 1.0, "N", "smallest stiction margin", None),
    ("settling_time_s", 1.0, "s", "settling time", None),
)


def _plotly():
    try:
        import plotly
        from plotly.offline import get_plotlyjs
    except ImportError:
        raise ImportError("the interactive report needs plotly (pip install "
                          "'pneumadrive[report]')") from None
    return plotly, get_plotlyjs


# --- what the report lists --------------------------------------------------------------

def report_events(result: Result, metrics: dict | None) -> list[dict]:
    """The events a report lists, in time order: each ``{t, kind, text, span}`` (span:
    the half-width [s] a click zooms to)."""
    out = []
    m = metrics or {}
    for s in m.get("slip_events") or []:
        travel = s.get("travel_m")
        out.append({"t": float(s["t"]), "kind": "slip",
                    "text": f"slip {s.get('direction', '')}"
                            + (f", {travel * 1e3:.3f} mm" if travel is not None else "")
                            + (" (after the switch)" if s.get("after_switch") else ""),
                    "span": max(0.05, 2 * float(s.get("duration_s") or 0.0))})
    for s in m.get("runaways") or []:
        t = s.get("t") if isinstance(s, dict) else s
        if t is not None:
            out.append({"t": float(t), "kind": "runaway", "text": "runaway while held",
                        "span": 0.2})
    for e in result.events:
        if e.kind.startswith("impact"):
            out.append({"t": e.t, "kind": "knock", "text": f"end-stop knock ({e.kind})",
                        "span": 0.05})
    if "ctrl_mode" in result.signals:
        mode = np.asarray(result["ctrl_mode"])
        for i in np.flatnonzero(np.diff(mode) != 0)[:MAX_EVENTS]:
            a, b = mode[i], mode[i + 1]
            words = {0.0: "position", 1.0: "pressure", -1.0: "guard"}
            out.append({"t": float(result.t[i + 1]), "kind": "switch",
                        "text": f"switch {words.get(float(a), a)} -> {words.get(float(b), b)}",
                        "span": 0.1})
    for f in m.get("faults") or []:
        if f.get("start") is not None:
            out.append({"t": float(f["start"]), "kind": "fault",
                        "text": f"fault: {f.get('target')} {f.get('shape')}", "span": 0.5})
    trip = m.get("guard_trip")
    if isinstance(trip, dict) and trip.get("t") is not None:
        out.append({"t": float(trip["t"]), "kind": "guard",
                    "text": f"guard tripped: {trip.get('reason', '')}", "span": 0.2})
    out.sort(key=lambda e: e["t"])
    return out


# --- the samples embedded -------------------------------------------------------------

def _series(result: Result) -> list[tuple[int, str, np.ndarray, str | None]]:
    """(panel, legend, values scaled, dash) of every trace the run has."""
    out = []
    for p, (_, _, traces) in enumerate(PANELS):
        for key, scale, label, dash in traces:
            if isinstance(key, tuple):
                a, _, b = key
                if a not in result.signals or b not in result.signals:
                    continue
                values = np.asarray(result[a], float) - np.asarray(result[b], float)
            else:
                if key not in result.signals:
                    continue
                values = np.asarray(result[key], float)
            if key in HELD and "ctrl_mode" in result.signals:
                # a pressure reference means something while it is held only
                held = np.asarray(result["ctrl_mode"]) == 1.0
                if not held.any():
                    continue
                values = np.where(held, values, np.nan)
            out.append((p, label, values * scale, dash))
    return out


def _kept(t: np.ndarray, series, events: list[dict]) -> tuple[np.ndarray, bool, float]:
    """The sample indices the report embeds, whether that is every sample, and the
    half-width [s] of the windows embedded whole around the events (long runs)."""
    n = t.size
    if n <= FULL_SAMPLES:
        return np.arange(n), True, 0.0
    size = max(1, -(-n // ENVELOPE_BUCKETS))
    keep = [np.array([0, n - 1])]
    for _, _, values, _ in series:
        keep.append(extreme_indices(values, size))
    listed = events[:MAX_EVENTS]
    # the windows' samples within a budget: many events get narrower windows
    rate = (n - 1) / (t[-1] - t[0])
    half = min(WINDOW, WINDOW_BUDGET / (2.0 * rate * max(1, len(listed))))
    for e in listed:
        i0, i1 = np.searchsorted(t, [e["t"] - half, e["t"] + half])
        keep.append(np.arange(i0, i1))
    return np.unique(np.concatenate(keep)), False, half


def _b64(array: np.ndarray, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")


# --- the page ---------------------------------------------------------------------------

def _metric_rows(metrics: dict | None, paper: dict) -> str:
    if not metrics:
        return "<p>No metrics (a Result without its scenario).</p>"
    rows = []
    for key, scale, unit, label, paper_key in METRIC_ROWS:
        if key not in metrics:
            continue
        value = metrics[key]
        if isinstance(value, list):
            shown = str(len(value))
        elif value is None:
            shown = "n/a"
        else:
            shown = f"{value * (scale or 1.0):.4g}"
        ref = ""
        if paper_key and paper_key in paper:
            pv = paper[paper_key]
            ref = str(len(pv)) if isinstance(pv, list) else f"{pv * (scale or 1.0):.4g}"
        rows.append(f"<tr><td>{html.escape(label)}</td><td class=num>{shown}</td>"
                    f"<td>{html.escape(unit)}</td><td class=num>{ref}</td></tr>")
    missing = metrics.get("static_metrics_missing")
    note = f"<p class=note>{html.escape(str(missing))}</p>" if missing else ""
    return ("<table class=metrics><tr><th>metric</th><th>this run</th><th>unit</th>"
            "<th>the paper</th></tr>" + "".join(rows) + "</table>" + note)


def _versions() -> dict:
    import numba
    import scipy

    from pneumadrive._version import __version__

    plotly, _ = _plotly()
    return {"pneumadrive": __version__, "python": platform.python_version(),
            "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__,
            "plotly": plotly.__version__, "machine": platform.machine()}


def _paper_values(scenario: dict | None) -> dict:
    """The paper's values in SI numbers (the scenario's [paper] table)."""
    from pneumadrive.units import parse_quantity

    out = {}
    for key, value in ((scenario or {}).get("paper") or {}).items():
        if key == "slip_events" and isinstance(value, list):
            out[key] = value
        elif key in ("max_dynamic_error", "mean_static_error"):
            try:
                out[key] = parse_quantity(f"paper.{key}", value, "m")
            except ParameterError:
                pass
    return out


def _scenario_text(scenario: dict | None) -> str:
    if not scenario:
        return "(a Result without its scenario)"
    from pneumadrive.io.tomlwrite import toml_text

    try:
        return toml_text(scenario)
    except TypeError:  # not a scenario's data: as JSON
        return json.dumps(scenario, indent=1, default=str)


def build_html(result: Result, *, metrics: dict | None = None, scenario: dict | None = None,
               title: str | None = None, note: str | None = None) -> str:
    """The report's HTML text (see the module's docstring)."""
    _, get_plotlyjs = _plotly()
    t = np.asarray(result.t, float)
    if t.size < 2:
        raise ParameterError(f"report: the run has {t.size} sample; a report needs two or more")
    events = report_events(result, metrics)
    series = _series(result)
    if not series:
        raise ParameterError("report: the run has none of the signals a report draws "
                             f"({', '.join(sorted({k for _, _, tr in PANELS for k, *_ in tr if isinstance(k, str)}))})")
    for name in {k for _, _, tr in PANELS for k, *_ in tr if isinstance(k, str)}:
        if name in result.signals and not np.all(np.isfinite(result[name])):
            raise ParameterError(f"report: the signal {name} holds a value that is not "
                                 "finite")
    keep, whole, half = _kept(t, series, events)
    band = None
    bench = (scenario or {}).get("bench")
    if isinstance(bench, dict):
        fr = bench.get("friction", {})
        try:
            from pneumadrive.units import parse_quantity

            band = (-parse_quantity("friction.static_force_neg", fr["static_force_neg"], "N"),
                    parse_quantity("friction.static_force_pos", fr["static_force_pos"], "N"))
        except (KeyError, ParameterError):
            band = None
    if band is None and "stiction_band" in result.info:
        band = tuple(result.info["stiction_band"])
    data = {
        "t": _b64(t[keep], np.float64),
        "whole": whole, "samples": int(t.size), "embedded": int(keep.size),
        "traces": [{"panel": p, "name": label, "dash": dash, "y": _b64(v[keep], np.float32)}
                   for p, label, v, dash in series],
        "panels": [{"title": title_, "axis": axis} for title_, axis, _ in PANELS],
        "band": band, "events": events[:MAX_EVENTS], "points": POINTS,
        "t0": float(t[0]), "t1": float(t[-1]),
    }
    name = title or (scenario or {}).get("name") or "run"
    heading = html.escape(f"{name}: {(scenario or {}).get('title', '')}".rstrip(": "))
    more = len(events) - MAX_EVENTS
    listing = "".join(
        f"<li data-t='{e['t']!r}' data-span='{e['span']!r}' class='ev {e['kind']}'>"
        f"<span class=time>{e['t']:.4f} s</span> {html.escape(e['text'])}</li>"
        for e in events[:MAX_EVENTS])
    if more > 0:
        listing += f"<li class=more>and {more} more, not listed</li>"
    counts = {}
    for e in events:
        counts[e["kind"]] = counts.get(e["kind"], 0) + 1
    summary = ", ".join(f"{v} {k}{'es' if k.endswith('ch') and v != 1 else 's' if v != 1 else ''}"
                        for k, v in counts.items()) or "no events"
    resolution = ("every sample embedded" if whole else
                  f"{keep.size:,} of {t.size:,} samples embedded: the extremes of "
                  f"{ENVELOPE_BUCKETS} buckets over the run and every sample within "
                  f"{half:.3g} s of each listed event")
    data["window"] = None if whole else half
    versions = _versions()
    version_text = ", ".join(f"{k} {v}" for k, v in versions.items())
    return _PAGE.format(
        title=heading, plotly=get_plotlyjs(), data=json.dumps(data), series_js=SERIES_JS,
        generator=GENERATOR, events=listing, summary=html.escape(summary),
        metrics=_metric_rows(metrics, _paper_values(scenario)),
        scenario=html.escape(_scenario_text(scenario)),
        resolution=html.escape(f"{t.size:,} samples over {t[-1] - t[0]:g} s at "
                               f"{result.sample_time * 1e3:g} ms; {resolution}"
                               + (f". This is {note}" if note else "")),
        versions=html.escape(version_text))


def write_report(result: Result, path: str | Path, *, metrics: dict | None = None,
                 scenario: dict | None = None, title: str | None = None,
                 overwrite: bool = False, note: str | None = None) -> Path:
    """Write the interactive report of ``result`` to ``path`` (an ``.html`` file), whole
    or not at all. A file there is replaced only if it is a report this function wrote,
    and only with ``overwrite``."""
    from pneumadrive.io.outfolder import write_atomic

    path = Path(path)
    check_target(path, overwrite)
    text = build_html(result, metrics=metrics, scenario=scenario, title=title, note=note)
    write_atomic(path, lambda p: p.write_text(text, encoding="utf-8"))
    return path


def check_target(path: Path, overwrite: bool) -> None:
    """Refuse a report's target: not .html, a folder, no folder, another file, or an
    earlier report without ``overwrite``."""
    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        raise ParameterError(f"report: {str(path)!r}: a report's file name ends in .html")
    if path.is_dir():
        raise ParameterError(f"report: {str(path)!r} is a folder; give a file name ending "
                             "in .html")
    if not path.parent.is_dir():
        raise ParameterError(f"report: no folder {str(path.parent)!r}")
    if path.exists():
        if not _is_ours(path):
            raise ParameterError(f"report: {str(path)!r} exists and is not a pneumadrive "
                                 "report; it is never replaced (choose another --out)")
        if not overwrite:
            raise ParameterError(f"report: {str(path)!r} exists (give --overwrite to "
                                 "replace it)")


def _is_ours(path: Path) -> bool:
    try:
        with path.open("rb") as handle:
            head = handle.read(4096)
    except OSError:
        return False
    return f'<meta name="generator" content="{GENERATOR}">'.encode() in head


# --- a run's folder -----------------------------------------------------------------------

def load_run(folder: str | Path) -> tuple[Result, dict, dict | None]:
    """(the Result, metrics.json, the scenario's table) of the folder ``pneumadrive run``
    wrote; one-line errors for a folder that holds no run, a run without its series, a
    damaged file."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ParameterError(f"report: {str(folder)!r} is not a folder")
    metrics_path = folder / "metrics.json"
    if not metrics_path.is_file():
        raise ParameterError(f"report: {str(folder)!r} holds no run (no metrics.json; "
                             "`pneumadrive run ... --out DIR` writes one)")
    try:
        metrics = json.loads(metrics_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"report: {metrics_path}: damaged ({exc})") from None
    if not isinstance(metrics, dict):
        raise ParameterError(f"report: {metrics_path}: damaged (not a JSON object)")
    for name, reader in (("timeseries.npz", Result.from_npz),
                         ("timeseries.parquet", Result.from_parquet),
                         ("timeseries.csv", read_timeseries_csv)):
        path = folder / name
        if path.is_file():
            try:
                result = reader(path)
            except ParameterError:
                raise
            except Exception as exc:  # a damaged npz or parquet file
                raise ParameterError(f"report: {path}: damaged ({type(exc).__name__}: "
                                     f"{exc})") from None
            break
    else:
        raise ParameterError(f"report: {str(folder)!r} holds a run without its time series "
                             "(no timeseries.csv, .npz or .parquet)")
    events_path = folder / "events.csv"
    if not result.events and events_path.is_file():
        result = Result(t=result.t, signals=result.signals, units=result.units,
                        events=_read_events(events_path), sample_time=result.sample_time,
                        info=result.info)
    run = metrics.get("run") if isinstance(metrics.get("run"), dict) else {}
    scenario = run.get("scenario") if isinstance(run.get("scenario"), dict) else None
    return result, metrics, scenario


def read_timeseries_csv(path: str | Path) -> Result:
    """A Result from the ``timeseries.csv`` that ``pneumadrive run`` writes (header
    ``name [unit]``); one-line errors naming the line and column."""
    import csv
    import re

    path = Path(path)
    with path.open(encoding="utf-8", errors="replace", newline="") as handle:
        header = next(csv.reader(handle), None)
    if not header:
        raise ParameterError(f"report: {path}: empty")
    names, units = [], {}
    for cell in header:
        m = re.fullmatch(r"\s*(\S+) \[(.*)\]\s*", cell)
        if m is None:
            raise ParameterError(f"report: {path}: header cell {cell!r} is not 'name [unit]'")
        names.append(m.group(1))
        units[m.group(1)] = m.group(2)
    if names[0] != "t":
        raise ParameterError(f"report: {path}: the first column is {header[0]!r}, not 't [s]'")
    try:
        rows = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError:
        rows = None
    if rows is None or rows.shape[1] != len(names):
        _locate_bad_line(path, header)
        raise ParameterError(f"report: {path}: not a table of {len(names)} numbers a line")
    if rows.shape[0] < 2:
        raise ParameterError(f"report: {path}: {rows.shape[0]} sample; a report needs two "
                             "or more")
    t = rows[:, 0]
    if not np.all(np.diff(t) > 0):
        i = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise ParameterError(f"report: {path}: line {i + 3}: t does not increase")
    signals = {n: np.ascontiguousarray(rows[:, j]) for j, n in enumerate(names) if j}
    step = float(np.median(np.diff(t)))
    return Result(t=np.ascontiguousarray(t), signals=signals,
                  units={n: units[n] for n in signals}, sample_time=step, info={})


def _locate_bad_line(path: Path, header: list[str]) -> None:
    import csv

    with path.open(encoding="utf-8", errors="replace", newline="") as handle:
        for line, row in enumerate(csv.reader(handle), start=1):
            if line == 1:
                continue
            if len(row) != len(header):
                raise ParameterError(f"report: {path}: line {line} has {len(row)} fields, "
                                     f"the header {len(header)}")
            for cell, name in zip(row, header):
                try:
                    float(cell)
                except ValueError:
                    raise ParameterError(f"report: {path}: line {line}, column {name!r}: "
                                         f"{cell!r} is not a number") from None


def _read_events(path: Path) -> list[Event]:
    import csv

    out = []
    with path.open(encoding="utf-8", errors="replace", newline="") as handle:
        rows = csv.reader(handle)
        next(rows, None)
        for line, row in enumerate(rows, start=2):
            if not row:
                continue
            try:
                out.append(Event(float(row[0]), str(row[1])))
            except (ValueError, IndexError):
                raise ParameterError(f"report: {path}: line {line} is not 't [s],kind'") from None
    return out


def report_folder(folder: str | Path, *, out: str | Path | None = None,
                  overwrite: bool = False) -> Path:
    """Write ``folder/report.html`` (or ``out``) for the run ``folder`` holds."""
    result, metrics, scenario = load_run(folder)
    target = Path(out) if out is not None else Path(folder) / "report.html"
    return write_report(result, target, metrics=metrics, scenario=scenario,
                        overwrite=overwrite)


#: the pages' JavaScript for embedded series: base64 to a typed array, and the samples of
#: a trace to draw for a time span (all of them, or each bucket's lowest and highest)
SERIES_JS = """
function pdDecode(text, Type) {
  const raw = atob(text), bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  return new Type(bytes.buffer);
}
function pdLower(t, x) {
  let a = 0, b = t.length;
  while (a < b) { const m = (a + b) >> 1; if (t[m] < x) a = m + 1; else b = m; }
  return a;
}
function pdView(t, y, t0, t1, points) {
  const n = t.length;
  const i0 = Math.max(0, pdLower(t, t0) - 1), i1 = Math.min(n, pdLower(t, t1) + 1);
  const m = i1 - i0, xs = [], vs = [];
  if (m <= points) {
    for (let i = i0; i < i1; i++) { xs.push(t[i]); vs.push(y[i]); }
    return [xs, vs];
  }
  const size = Math.ceil(m / (points / 2));
  for (let a = i0; a < i1; a += size) {
    const b = Math.min(i1, a + size);
    let lo = a, hi = a;  // a NaN (a gap) counts as an extreme, so that the gap is drawn
    for (let i = a; i < b; i++) { if (!(y[i] >= y[lo])) lo = i; if (!(y[i] <= y[hi])) hi = i; }
    const p = Math.min(lo, hi), q = Math.max(lo, hi);
    xs.push(t[p]); vs.push(y[p]);
    if (q !== p) { xs.push(t[q]); vs.push(y[q]); }
  }
  return [xs, vs];
}
"""

#: the start of every report's page (a run's, a campaign's, a calibration's): the mark
#: write_report looks for, the title, the style they share; each page's own style follows
PAGE_HEAD = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="generator" content="{generator}">
<title>{title}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 0; color: #222; }}
header {{ padding: 8px 16px; background: #f4f4f6; border-bottom: 1px solid #ddd; }}
h1 {{ font-size: 18px; margin: 0 0 4px 0; }} h2 {{ font-size: 16px; }}
section {{ padding: 4px 16px; }}
.note {{ color: #555; font-size: 13px; }}
"""

_PAGE = PAGE_HEAD + """.main {{ display: flex; }}
#plot {{ flex: 1; min-width: 0; height: 1150px; }}
aside {{ width: 330px; border-left: 1px solid #ddd; padding: 8px; height: 1150px;
        overflow-y: auto; font-size: 13px; }}
aside li {{ cursor: pointer; padding: 2px 4px; list-style: none; }}
aside li:hover, aside li.active {{ background: #e4ecff; }}
aside ul {{ padding: 0; margin: 0; }}
.time {{ font-variant-numeric: tabular-nums; color: #555; }}
.slip {{ color: #b00; }} .runaway {{ color: #c50; }} .knock {{ color: #606; }}
.switch {{ color: #046; }} .fault, .guard {{ color: #a00; font-weight: bold; }}
table.metrics td, table.metrics th {{ padding: 2px 10px; border-bottom: 1px solid #eee; }}
td.num {{ text-align: right; font-variant-numeric: tabular-nums; }}
pre {{ background: #f8f8f8; padding: 8px; font-size: 12px; max-height: 400px; overflow: auto; }}
</style>
<script>{plotly}</script>
</head><body>
<header><h1>{title}</h1><div class=note>{resolution}. Drag to zoom, double-click to see
the whole run; click an event on the right to zoom to it.</div></header>
<div class=main><div id=plot></div>
<aside><b>events</b> <span class=note>({summary})</span><ul id=events>{events}</ul></aside></div>
<section><h2>metrics</h2>{metrics}</section>
<section><h2>scenario and bench</h2><pre id=scenario>{scenario}</pre></section>
<section class=note>made with {versions}</section>
<script id=report-data type="application/json">{data}</script>
<script>{series_js}</script>
<script>
(function () {{
  const D = JSON.parse(document.getElementById("report-data").textContent);
  const t = pdDecode(D.t, Float64Array);
  const ys = D.traces.map(tr => pdDecode(tr.y, Float32Array));
  const rows = D.panels.length;
  const view = (k, t0, t1) => pdView(t, ys[k], t0, t1, D.points);
  const palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];
  const used = new Array(rows).fill(0);
  const traces = D.traces.map((tr, k) => {{
    const [xs, vs] = view(k, D.t0, D.t1);
    const axis = tr.panel === 0 ? "" : String(tr.panel + 1);
    return {{ x: xs, y: vs, name: tr.name, type: "scatter", mode: "lines",
             xaxis: "x" + axis, yaxis: "y" + axis, legend: "legend" + axis,
             line: {{ width: 1, dash: tr.dash || "solid",
                     color: palette[(used[tr.panel]++) % palette.length] }} }};
  }});
  const layout = {{ height: 1130, margin: {{ l: 70, r: 20, t: 20, b: 40 }},
                   hovermode: "x", showlegend: true,
                   grid: {{ rows: rows, columns: 1, pattern: "independent" }}, shapes: [] }};
  const gap = 0.012, h = (1 - gap * (rows - 1)) / rows;
  for (let r = 0; r < rows; r++) {{
    const s = r === 0 ? "" : String(r + 1), top = 1 - r * (h + gap);
    layout["xaxis" + s] = {{ domain: [0, 1], anchor: "y" + s, showticklabels: r === rows - 1,
                            matches: r === 0 ? undefined : "x",
                            title: r === rows - 1 ? {{ text: "t [s]" }} : undefined }};
    layout["yaxis" + s] = {{ domain: [top - h, top], anchor: "x" + s,
                            title: {{ text: D.panels[r].axis }} }};
    layout["legend" + s] = {{ x: 0.005, y: top, xanchor: "left", yanchor: "top",
                             orientation: "h", bgcolor: "rgba(255,255,255,0.75)",
                             font: {{ size: 11 }} }};
  }}
  layout.xaxis.range = [D.t0, D.t1];
  if (D.band) {{
    layout.shapes.push({{ type: "rect", xref: "x4 domain", yref: "y4", x0: 0, x1: 1,
                         y0: D.band[0], y1: D.band[1], fillcolor: "rgba(44,160,44,0.12)",
                         line: {{ width: 0 }}, layer: "below" }});
  }}
  const gd = document.getElementById("plot");
  let busy = false;
  function redraw(t0, t1) {{
    const xs = [], vs = [];
    D.traces.forEach((tr, k) => {{ const [a, b] = view(k, t0, t1); xs.push(a); vs.push(b); }});
    busy = true;
    return Plotly.restyle(gd, {{ x: xs, y: vs }}).then(() => {{ busy = false; }});
  }}
  window.pneumadriveReport = {{ data: D, redraw: redraw, ready: false }};
  Plotly.newPlot(gd, traces, layout, {{ responsive: true, displaylogo: false }}).then(() => {{
    gd.on("plotly_relayout", ev => {{
      if (busy) return;
      let t0 = ev["xaxis.range[0]"], t1 = ev["xaxis.range[1]"];
      if (ev["xaxis.range"]) {{ [t0, t1] = ev["xaxis.range"]; }}
      if (ev["xaxis.autorange"] || t0 === undefined) {{
        for (const key in ev) {{ const m = key.match(/^xaxis(\\d*)\\.range\\[0\\]$/);
          if (m) {{ t0 = ev[key]; t1 = ev["xaxis" + m[1] + ".range[1]"]; }} }}
      }}
      if (ev["xaxis.autorange"]) {{ t0 = D.t0; t1 = D.t1; }}
      if (t0 !== undefined && t1 !== undefined) redraw(+t0, +t1);
    }});
    document.querySelectorAll("#events li.ev").forEach(li => li.addEventListener("click", () => {{
      document.querySelectorAll("#events li.active").forEach(x => x.classList.remove("active"));
      li.classList.add("active");
      const c = parseFloat(li.dataset.t), s = parseFloat(li.dataset.span);
      Plotly.relayout(gd, {{ "xaxis.range": [c - s, c + s] }}).then(() => redraw(c - s, c + s));
    }}));
    window.pneumadriveReport.ready = true;
  }});
}})();
</script>
</body></html>
"""

__all__ = ["build_html", "load_run", "read_timeseries_csv", "report_events", "report_folder",
           "write_report"]
