"""The interactive report of a campaign: its runs table (sortable, filterable), each
metric's distribution, any metric against any swept parameter, and from any run its own
report (:mod:`pneumadrive.results.interactive`), one self-contained HTML file.

A run's own report is built by ``pneumadrive report CAMPAIGN --run ID`` into
``CAMPAIGN/reports/run-ID.html``: from the run's time series if the campaign kept them
(``sweep --keep-series``), else by running that one run again (a run is its design point
and its seed: the same numbers on the same machine and version; a difference from the
table's row is said in the report).
"""

from __future__ import annotations

import csv
import html
import json
import math
from pathlib import Path

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.results.interactive import PAGE_HEAD

#: the columns of the runs table that are not metrics
KEYS = ("run", "seed", "status")


def load_campaign(folder: str | Path) -> tuple[dict, list[dict]]:
    """(campaign.json, the runs: a dict a run, numbers as floats, empty cells None)."""
    folder = Path(folder)
    meta_path = folder / "campaign.json"
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ParameterError(f"report: {meta_path}: damaged ({exc})") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("scenario"), dict):
        raise ParameterError(f"report: {meta_path}: not a campaign's")
    table = folder / "runs.csv"
    if table.is_file():
        with table.open(encoding="utf-8", newline="") as handle:
            rows = [_typed(row, table, line) for line, row in
                    enumerate(csv.DictReader(handle), start=2)]
    else:  # a campaign cut short: what its store holds
        from pneumadrive.experiments.campaign.store import read_runs

        rows = [dict(r) for _, r in sorted(read_runs(folder).items())]
    if not rows:
        raise ParameterError(f"report: {folder}: a campaign without runs yet (no runs.csv, "
                             "an empty runs.jsonl)")
    return meta, rows


def _typed(row: dict, path: Path, line: int) -> dict:
    out = {}
    for key, cell in row.items():
        if key is None:
            raise ParameterError(f"report: {path}: line {line} has more fields than the header")
        if cell is None or cell == "":
            out[key] = None
            continue
        try:
            value = float(cell)
            out[key] = int(value) if key in ("run", "seed") else value
        except ValueError:
            out[key] = cell
    if not isinstance(out.get("run"), int):
        raise ParameterError(f"report: {path}: line {line}: no run id")
    return out


def _tasks(meta: dict):
    """The campaign planned again from its campaign.json: its scenario and tasks."""
    from pneumadrive.experiments.campaign.runner import plan
    from pneumadrive.experiments.scenario import Scenario

    data = dict(meta["scenario"])
    base = data.pop("_base", None)
    scn = Scenario.from_dict(data, base=Path(base) if base else None)
    seeds = meta.get("seeds") or [None]
    campaign = plan(scn, meta.get("params") or {},
                    seeds=None if seeds == [None] else seeds, design=meta.get("design", "grid"),
                    samples=meta.get("samples"), design_seed=meta.get("design_seed", 0))
    return scn, campaign.tasks


def run_of(folder: str | Path, run: int):
    """(the Result, its metrics, its scenario's table, how it was had) of run ``run`` of
    the campaign in ``folder``: its kept series, or the run again."""
    from pneumadrive.experiments.scenario import run_scenario

    folder = Path(folder)
    meta, _ = load_campaign(folder)
    scn, tasks = _tasks(meta)
    if isinstance(run, bool) or not isinstance(run, int) or not 0 <= run < len(tasks):
        raise ParameterError(f"--run = {run!r}: the campaign's runs are 0 to {len(tasks) - 1}")
    task = tasks[run]
    scn = scn.replace(**dict(task.changes)) if task.changes else scn
    if task.seed is not None:
        scn = scn.with_sensors(scn.sensors.with_seed(task.seed))
    series = folder / "series" / f"run-{run:06d}.npz"
    if series.is_file():
        from pneumadrive.engine.loop.signals import CONTROL_SIGNALS, SIGNALS
        from pneumadrive.results.metrics import compute_metrics
        from pneumadrive.results.result import Event, Result

        units = {**SIGNALS.units, **CONTROL_SIGNALS.units}
        with np.load(series, allow_pickle=False) as data:
            signals = {k: data[k] for k in data.files if k not in ("t", "events_t",
                                                                 "events_kind")}
            t = data["t"]
            events = ([Event(float(a), str(b)) for a, b in zip(data["events_t"],
                                                                data["events_kind"])]
                      if "events_t" in data.files else None)
        result = Result(t=t, signals=signals, units={k: units.get(k, "1") for k in signals},
                        events=events or [], sample_time=scn.sample_time,
                        info={"stiction_band": (-scn.bench.friction.static_force_neg,
                                                scn.bench.friction.static_force_pos)})
        return result, compute_metrics(result, scn.metrics), scn.to_dict(), \
            f"from its kept series ({series.name}" + (
                ")" if events is not None else "; kept without the plant's events)")
    exp = run_scenario(scn)
    return exp.result, exp.metrics, scn.to_dict(), "run again from its design point and seed"


def _differences(metrics: dict, row: dict | None) -> list[str]:
    """The table's metrics this run's differ from (a re-run elsewhere or by another
    version)."""
    from pneumadrive.experiments.campaign.runner import flat_metrics

    if row is None:
        return []
    out = []
    for key, value in flat_metrics(metrics).items():
        want = row.get(key)
        if isinstance(value, bool) or want is None or value is None:
            continue
        if isinstance(want, float) and isinstance(value, (int, float)) and not (
                math.isclose(float(value), want, rel_tol=1e-9, abs_tol=1e-15)):
            out.append(f"{key}: {value:.6g} here, {want:.6g} in the table")
    return out


def write_run_report(folder: str | Path, run: int, *, overwrite: bool = False) -> Path:
    """``folder/reports/run-ID.html``: run ``run``'s own report."""
    from pneumadrive.results.interactive import write_report

    folder = Path(folder)
    result, metrics, scenario, how = run_of(folder, run)
    _, rows = load_campaign(folder)
    row = next((r for r in rows if r.get("run") == run), None)
    diff = _differences(metrics, row)
    note = f"run {run} of the campaign in {folder.name}, {how}"
    if diff:
        note += "; it differs from the campaign's table (" + "; ".join(diff[:3]) + \
            "): the campaign ran on another machine or version"
    (folder / "reports").mkdir(exist_ok=True)
    return write_report(result, folder / "reports" / f"run-{run:06d}.html", metrics=metrics,
                        scenario=scenario, title=f"{scenario.get('name')} run {run}",
                        overwrite=overwrite, note=note)


def build_campaign_html(folder: str | Path) -> str:
    """The campaign report's HTML text."""
    from pneumadrive.results.interactive import GENERATOR, _plotly, _versions

    folder = Path(folder)
    meta, rows = load_campaign(folder)
    _, get_plotlyjs = _plotly()
    params = list(meta.get("params") or {})
    columns = list(rows[0])
    for r in rows[1:]:
        for k in r:
            if k not in columns:
                columns.append(k)
    metrics = [c for c in columns if c not in KEYS and c not in params
               and any(isinstance(r.get(c), (int, float)) and not isinstance(r.get(c), bool)
                       for r in rows)]
    built = sorted(int(p.stem.split("-")[1]) for p in (folder / "reports").glob("run-*.html")) \
        if (folder / "reports").is_dir() else []
    data = {"columns": columns, "params": params, "metrics": metrics,
            "rows": [[_cell(r.get(c)) for c in columns] for r in rows],
            "built": built, "folder": str(folder)}
    scn = meta["scenario"]
    ok = sum(r.get("status") == "ok" for r in rows)
    seeds = meta.get("seeds") or []
    spec = ", ".join(f"{k} = {v}" for k, v in (meta.get("params") or {}).items()) or "none"
    heading = html.escape(f"campaign of {scn.get('name')}: {scn.get('title', '')}")
    summary = html.escape(f"{len(rows)} runs ({ok} ok, {len(rows) - ok} failed) of "
                          f"{meta.get('runs', len(rows))} planned; design {meta.get('design')}"
                          f"; swept: {spec}; {len(seeds)} noise seed(s) a point")
    versions = ", ".join(f"{k} {v}" for k, v in _versions().items())
    return _PAGE.format(generator=GENERATOR, title=heading, summary=summary,
                        plotly=get_plotlyjs(), data=json.dumps(data),
                        command=html.escape(f"pneumadrive report {folder} --run ID"),
                        versions=html.escape(f"made with {versions}; the campaign with "
                                             f"pneumadrive {meta.get('pneumadrive')}"))


def _cell(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_campaign_report(folder: str | Path, *, runs=(), out: str | Path | None = None,
                          overwrite: bool = False) -> Path:
    """Build the reports of ``runs`` (run ids) in ``folder/reports``, then the campaign's
    report ``folder/report.html`` (or ``out``), whole or not at all; a file there is
    replaced only if it is a report pneumadrive wrote, and with ``overwrite``."""
    from pneumadrive.io.outfolder import write_atomic
    from pneumadrive.results.interactive import check_target

    folder = Path(folder)
    target = Path(out) if out is not None else folder / "report.html"
    meta, rows = load_campaign(folder)  # a damaged campaign: said before anything is built
    planned = meta.get("runs", len(rows))
    for run in runs:
        if isinstance(run, bool) or not isinstance(run, int) or not 0 <= run < planned:
            raise ParameterError(f"--run = {run!r}: the campaign's runs are 0 to "
                                 f"{planned - 1}")
    check_target(target, overwrite)
    for run in runs:
        write_run_report(folder, run, overwrite=overwrite)
    text = build_campaign_html(folder)
    write_atomic(target, lambda p: p.write_text(text, encoding="utf-8"))
    return target


_PAGE = PAGE_HEAD + """.row {{ display: flex; gap: 16px; }} .row > div {{ flex: 1; min-width: 0; }}
.plot {{ height: 380px; }}
table.runs {{ border-collapse: collapse; font-size: 12px; }}
table.runs th {{ cursor: pointer; background: #eef; position: sticky; top: 0; }}
table.runs td, table.runs th {{ padding: 2px 6px; border-bottom: 1px solid #eee;
  white-space: nowrap; }}
table.runs td.num {{ text-align: right; font-variant-numeric: tabular-nums; }}
table.runs tr.picked {{ background: #ffeeb0; }}
table.runs input {{ width: 70px; font-size: 11px; }}
.scroll {{ max-height: 520px; overflow: auto; border: 1px solid #ddd; }}
</style>
<script>{plotly}</script>
</head><body>
<header><h1>{title}</h1><div class=note>{summary}</div></header>
<section class=row>
 <div><h2>distribution of <select id=hist-metric></select></h2><div id=hist class=plot></div></div>
 <div><h2><select id=sc-y></select> against <select id=sc-x></select></h2>
  <div id=scatter class=plot></div>
  <div class=note>Click a point to find its run in the table.</div></div>
</section>
<section><h2>runs <span id=shown class=note></span></h2>
<div class=note>Click a column's name to sort; a filter cell takes a value, text, or a
comparison (&gt;0.001, &lt;=3, !=ok); the plots show the runs the filters let through,
the failed ones left out. A run's own report: <code>{command}</code> builds
reports/run-ID.html (from its kept series, or by running it again), linked here once
built.</div>
<div class=scroll><table class=runs id=runs><thead></thead><tbody></tbody></table></div>
</section>
<section class=note>{versions}</section>
<script id=report-data type="application/json">{data}</script>
<script>
(function () {{
  const D = JSON.parse(document.getElementById("report-data").textContent);
  const cols = D.columns, rows = D.rows, built = new Set(D.built);
  const col = name => cols.indexOf(name);
  let order = {{ key: col("run"), dir: 1 }}, filters = cols.map(() => "");
  function fmt(v) {{
    if (v === null || v === undefined) return "";
    if (typeof v === "number") return Number.isInteger(v) ? String(v) : v.toPrecision(4);
    return String(v);
  }}
  function test(v, f) {{
    f = f.trim(); if (!f) return true;
    const m = f.match(/^(<=|>=|!=|<|>|=)\\s*(.*)$/);
    if (m) {{
      const x = parseFloat(m[2]), num = typeof v === "number" && !isNaN(x);
      const a = num ? v : fmt(v), b = num ? x : m[2];
      return {{ "<": a < b, ">": a > b, "<=": a <= b, ">=": a >= b, "=": a == b,
               "!=": a != b }}[m[1]];
    }}
    return fmt(v).includes(f);
  }}
  function visible() {{
    const out = rows.filter(r => r.every((v, i) => test(v, filters[i])));
    const k = order.key;
    out.sort((a, b) => {{ const x = a[k], y = b[k];
      if (x === y) return 0; if (x === null) return 1; if (y === null) return -1;
      return (x < y ? -1 : 1) * order.dir; }});
    return out;
  }}
  const table = document.getElementById("runs");
  const head = table.tHead, body = table.tBodies[0];
  const names = head.insertRow(), inputs = head.insertRow();
  ["report"].concat(cols).forEach((c, j) => {{
    const i = j - 1;
    const th = document.createElement("th"); th.textContent = c; names.appendChild(th);
    const cell = document.createElement("th"); inputs.appendChild(cell);
    if (i >= 0) {{
      th.dataset.col = c;
      th.addEventListener("click", () => {{
        order = {{ key: i, dir: order.key === i ? -order.dir : 1 }}; draw(); }});
      const box = document.createElement("input"); box.dataset.col = c;
      box.addEventListener("input", () => {{ filters[i] = box.value; draw(); }});
      cell.appendChild(box);
    }}
  }});
  let picked = null;
  function draw() {{
    const shown = visible(), limit = 2000;
    body.innerHTML = "";
    shown.slice(0, limit).forEach(r => {{
      const tr = body.insertRow(); const id = r[col("run")];
      tr.dataset.run = id; if (id === picked) tr.className = "picked";
      const td = tr.insertCell();
      const name = "run-" + String(id).padStart(6, "0") + ".html";
      if (built.has(id)) {{ const a = document.createElement("a");
        a.href = "reports/" + name; a.textContent = "open"; td.appendChild(a); }}
      else td.textContent = "--run " + id;
      r.forEach(v => {{ const td = tr.insertCell(); td.textContent = fmt(v);
        if (typeof v === "number") td.className = "num"; }});
    }});
    document.getElementById("shown").textContent = "(" + shown.length + " of " + rows.length
      + " shown" + (shown.length > limit ? ", the first " + limit + " listed" : "") + ")";
    plots(shown);
  }}
  function fill(id, options, chosen) {{
    const s = document.getElementById(id);
    options.forEach(o => {{ const e = document.createElement("option"); e.value = o;
      e.textContent = o; s.appendChild(e); }});
    if (chosen) s.value = chosen;
    s.addEventListener("change", () => draw());
    return s;
  }}
  const first = D.metrics.includes("max_dynamic_error_measured_m")
    ? "max_dynamic_error_measured_m" : D.metrics[0];
  const hm = fill("hist-metric", D.metrics, first);
  const sy = fill("sc-y", D.metrics, first);
  const sx = fill("sc-x", D.params.concat(["seed", "run"], D.metrics),
                  D.params.length ? D.params[0] : "seed");
  const ok = r => r[col("status")] === "ok";
  function plots(shown) {{
    const use = shown.filter(ok);
    const h = use.map(r => r[col(hm.value)]).filter(v => v !== null);
    Plotly.react("hist", [{{ x: h, type: "histogram", marker: {{ color: "#1f77b4" }} }}],
      {{ margin: {{ l: 50, r: 10, t: 10, b: 40 }}, xaxis: {{ title: {{ text: hm.value }} }},
        yaxis: {{ title: {{ text: "runs" }} }}, bargap: 0.05 }}, {{ displaylogo: false }});
    const pts = use.filter(r => r[col(sx.value)] !== null && r[col(sy.value)] !== null);
    Plotly.react("scatter", [{{ x: pts.map(r => r[col(sx.value)]),
      y: pts.map(r => r[col(sy.value)]), customdata: pts.map(r => r[col("run")]),
      mode: "markers", type: "scatter", marker: {{ size: 6, opacity: 0.7 }},
      hovertemplate: "run %{{customdata}}<br>%{{x}}<br>%{{y}}<extra></extra>" }}],
      {{ margin: {{ l: 60, r: 10, t: 10, b: 40 }}, xaxis: {{ title: {{ text: sx.value }} }},
        yaxis: {{ title: {{ text: sy.value }} }} }}, {{ displaylogo: false }});
  }}
  window.pneumadriveReport = {{ data: D, ready: false, pick: null }};
  draw();
  const sc = document.getElementById("scatter");
  function pick(id) {{
    picked = id; window.pneumadriveReport.pick = id; draw();
    const tr = body.querySelector("tr[data-run='" + id + "']");
    if (tr) tr.scrollIntoView({{ block: "center" }});
  }}
  sc.on("plotly_click", ev => {{ if (ev.points.length) pick(ev.points[0].customdata); }});
  window.pneumadriveReport.pickRun = pick;
  window.pneumadriveReport.ready = true;
}})();
</script>
</body></html>
"""

__all__ = ["build_campaign_html", "load_campaign", "run_of", "write_campaign_report",
           "write_run_report"]
