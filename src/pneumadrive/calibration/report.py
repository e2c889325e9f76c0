"""The interactive report of a calibration: each recording against the fitted model (its
signals and residuals, zoomable at full resolution), every parameter's estimate with its
95 % interval, the correlation matrix as a heat map, the residuals' table and, for
friction tests, the friction models compared; one self-contained HTML file
(``calibrate --report``; the ``report`` extra: plotly).
"""

from __future__ import annotations

import html
import json

import numpy as np

from pneumadrive.results.interactive import PAGE_HEAD

#: (signal, scale, unit shown) of a drive recording's panels
DRIVE_SIGNALS = (("y_meas", 1e3, "mm"), ("v_meas", 1.0, "m/s"), ("p_P_meas", 1e-5, "bar"),
                 ("p_N_meas", 1e-5, "bar"))


def drive_series(recs, held_out, bench, chain) -> list[dict]:
    """Each drive recording (fitted, then held out) with the model's readings at its
    instants (windows simulated from the measured state, as fitted)."""
    from pneumadrive.calibration import drive as _drive

    out = []
    quiet = _drive._quiet(chain)
    for role, group in (("fitted", recs), ("validated", held_out)):
        for rec in group:
            rp = _drive.prepare(rec, bench, quiet, window=_drive.WINDOW)
            pred = _drive.predict(rp, bench, quiet)
            signals = [(name, unit, rec[name] * scale, pred[name] * scale)
                       for name, scale, unit in DRIVE_SIGNALS if name in pred]
            out.append({"name": rec.name, "role": role, "t": rec.t, "signals": signals})
    return out


def friction_series(fit, held_out, bench) -> list[dict]:
    """Each friction test with the fitted friction at its samples, and its velocity (the
    force against the velocity: the fitted curve)."""
    from pneumadrive.calibration import friction_tests as _friction

    out = []
    tests = [("fitted", t) for t in fit.tests] + [
        ("validated", _friction.friction_samples(r, bench)) for r in held_out]
    for role, s in tests:
        pred = _friction.predicted_friction(s, fit.model)
        out.append({"name": s.name, "role": role, "t": s.t, "v": s.v,
                    "signals": [("F_f", "N", s.friction, pred)]})
    return out


def build_calibration_html(cal, series: list[dict]) -> str:
    """The report's HTML text for the Calibration ``cal`` and its ``series``."""
    from pneumadrive.results.interactive import (GENERATOR, POINTS, SERIES_JS, _b64, _plotly,
                                                 _versions)

    _, get_plotlyjs = _plotly()
    recs = []
    for s in series:
        entry = {"name": s["name"], "role": s["role"], "t": _b64(s["t"], np.float64),
                 "signals": [{"name": n, "unit": u, "recorded": _b64(r, np.float32),
                              "model": _b64(m, np.float32)} for n, u, r, m in s["signals"]]}
        if "v" in s:
            entry["v"] = _b64(s["v"], np.float32)
        recs.append(entry)
    start = cal.start
    params = []
    for name, e in cal.estimates.items():
        try:
            from pneumadrive.calibration.drive import _value_and_unit

            was = float(_value_and_unit(start, name)[0])
        except Exception:  # a parameter the start bench does not hold (seal gains)
            was = None
        params.append({"name": name, "estimate": e["estimate"], "unit": e["unit"],
                       "stderr": e.get("stderr"), "interval": e.get("interval_95"),
                       "bounds": e.get("bounds"), "start": was, "pinned": e["pinned"],
                       "why": e.get("why_not_pinned", ""), "method": e.get("method", "")})
    data = {"recordings": recs, "params": params, "correlation": cal.correlation,
            "residuals": cal.recordings, "points": POINTS, "kind": cal.kind,
            "models": cal.models}
    state = "converged" if cal.converged else "NOT converged (what it found is written)"
    summary = html.escape(f"{cal.kind} recordings: {state}; cost {cal.cost:.4g}; "
                          f"{cal.message}")
    rows = "".join(
        f"<tr class='{'' if p['pinned'] else 'loose'}'><td>{html.escape(p['name'])}</td>"
        f"<td class=num>{p['estimate']:.5g}</td><td>{html.escape(p['unit'])}</td>"
        f"<td class=num>{_num(p['stderr'])}</td>"
        f"<td class=num>{_interval(p['interval'])}</td>"
        f"<td class=num>{_num(p['start'])}</td>"
        f"<td>{'yes' if p['pinned'] else 'no: ' + html.escape(p['why'])}</td>"
        f"<td class=note>{html.escape(p['method'])}</td></tr>" for p in params)
    residuals = "".join(
        f"<tr><td>{html.escape(name)}</td><td>{r['role']}</td>"
        + "".join(f"<td>{html.escape(k)}: rms {v['rms']:.4g}, largest {v['largest']:.4g} "
                  f"{html.escape(v['unit'])}</td>" for k, v in r.items() if k != "role")
        + "</tr>" for name, r in cal.recordings.items())
    models = ""
    if cal.models:
        models = "<h2>friction models compared</h2><pre>" + html.escape(
            json.dumps(_finite(cal.models), indent=1)) + "</pre>"
    return _PAGE.format(
        generator=GENERATOR, title=html.escape(f"calibration: {len(series)} recording(s)"),
        summary=summary, plotly=get_plotlyjs(), series_js=SERIES_JS, data=json.dumps(_finite(data)),
        params=rows, residuals=residuals, models=models,
        options="".join(f"<option value={i}>{html.escape(s['name'])} ({s['role']})</option>"
                        for i, s in enumerate(series)),
        versions=html.escape(", ".join(f"{k} {v}" for k, v in _versions().items())))


def _finite(obj):
    """``obj`` with every float that is not finite as None (JSON has no Infinity)."""
    if isinstance(obj, float):
        return obj if np.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def _num(value) -> str:
    return "" if value is None or not np.isfinite(value) else f"{value:.4g}"


def _interval(pair) -> str:
    return "" if not pair else f"[{pair[0]:.4g}, {pair[1]:.4g}]"


_PAGE = PAGE_HEAD + """.row {{ display: flex; gap: 16px; }} .row > div {{ flex: 1; min-width: 0; }}
table td, table th {{ padding: 2px 8px; border-bottom: 1px solid #eee; font-size: 13px; }}
td.num {{ text-align: right; font-variant-numeric: tabular-nums; }}
tr.loose td {{ color: #a40; }}
.note {{ color: #555; font-size: 12px; }}
pre {{ background: #f8f8f8; padding: 8px; font-size: 12px; max-height: 300px; overflow: auto; }}
</style>
<script>{plotly}</script>
</head><body>
<header><h1>{title}</h1><div class=note>{summary}</div></header>
<section><h2>recorded against the model: <select id=which>{options}</select></h2>
<div id=signals style="height: 760px"></div></section>
<section class=row>
 <div><h2>estimates and 95 % intervals (relative to the estimate)</h2><div id=estimates
   style="height: 420px"></div></div>
 <div><h2>correlation of the estimates</h2><div id=correlation style="height: 420px"></div></div>
</section>
<section><h2>parameters</h2><table><tr><th>parameter</th><th>estimate</th><th>unit</th>
<th>standard error</th><th>95 % interval</th><th>start</th><th>pinned</th><th>how</th></tr>
{params}</table></section>
<section><h2>residuals</h2><table>{residuals}</table></section>
<section>{models}</section>
<section class=note>made with {versions}</section>
<script id=report-data type="application/json">{data}</script>
<script>{series_js}</script>
<script>
(function () {{
  const D = JSON.parse(document.getElementById("report-data").textContent);
  const recs = D.recordings.map(r => ({{ name: r.name, role: r.role,
    t: pdDecode(r.t, Float64Array), v: r.v ? pdDecode(r.v, Float32Array) : null,
    signals: r.signals.map(s => ({{ name: s.name, unit: s.unit,
      recorded: pdDecode(s.recorded, Float32Array), model: pdDecode(s.model, Float32Array) }})) }}));
  const gd = document.getElementById("signals");
  let current = 0;
  function residual(s) {{ return s.model.map((m, i) => m - s.recorded[i]); }}
  function traces(rec, t0, t1) {{
    const out = [];
    rec.signals.forEach((s, k) => {{
      const a = "" + (2 * k + 1 === 1 ? "" : 2 * k + 1), b = "" + (2 * k + 2);
      const [x1, y1] = pdView(rec.t, s.recorded, t0, t1, D.points);
      const [x2, y2] = pdView(rec.t, s.model, t0, t1, D.points);
      const [x3, y3] = pdView(rec.t, s.res || (s.res = Float32Array.from(residual(s))), t0,
                              t1, D.points);
      out.push({{ x: x1, y: y1, name: s.name + " recorded", xaxis: "x" + a, yaxis: "y" + a,
                 type: "scatter", mode: "lines", line: {{ width: 1, color: "#1f77b4" }} }});
      out.push({{ x: x2, y: y2, name: s.name + " model", xaxis: "x" + a, yaxis: "y" + a,
                 type: "scatter", mode: "lines", line: {{ width: 1, color: "#d62728", dash: "dash" }} }});
      out.push({{ x: x3, y: y3, name: s.name + " residual", xaxis: "x" + b, yaxis: "y" + b,
                 type: "scatter", mode: "lines", line: {{ width: 1, color: "#2ca02c" }} }});
    }});
    return out;
  }}
  function layout(rec) {{
    const rows = 2 * rec.signals.length, gap = 0.02, h = (1 - gap * (rows - 1)) / rows;
    const L = {{ margin: {{ l: 70, r: 20, t: 10, b: 40 }}, showlegend: true,
                legend: {{ orientation: "h", y: 1.04 }}, hovermode: "x" }};
    for (let r = 0; r < rows; r++) {{
      const s = r === 0 ? "" : String(r + 1), top = 1 - r * (h + gap), sig = rec.signals[r >> 1];
      L["xaxis" + s] = {{ domain: [0, 1], anchor: "y" + s, matches: r ? "x" : undefined,
                         showticklabels: r === rows - 1 }};
      L["yaxis" + s] = {{ domain: [top - h, top], anchor: "x" + s, title: {{ text:
        (r % 2 ? "residual" : sig.name) + " [" + sig.unit + "]" }} }};
    }}
    L["xaxis" + (rows === 1 ? "" : rows)].title = {{ text: "t [s]" }};
    return L;
  }}
  let busy = false;
  function show(i) {{
    current = i; const rec = recs[i];
    return Plotly.react(gd, traces(rec, rec.t[0], rec.t[rec.t.length - 1]), layout(rec),
                        {{ displaylogo: false }});
  }}
  window.pneumadriveReport = {{ data: D, ready: false, show: show }};
  show(0).then(() => {{
    gd.on("plotly_relayout", ev => {{
      if (busy) return;
      const rec = recs[current];
      let t0 = ev["xaxis.range[0]"], t1 = ev["xaxis.range[1]"];
      if (ev["xaxis.autorange"]) {{ t0 = rec.t[0]; t1 = rec.t[rec.t.length - 1]; }}
      if (t0 === undefined) return;
      busy = true;
      const tr = traces(rec, +t0, +t1);
      Plotly.restyle(gd, {{ x: tr.map(d => d.x), y: tr.map(d => d.y) }}).then(() => {{ busy = false; }});
    }});
    document.getElementById("which").addEventListener("change", e => show(+e.target.value));
    // the intervals relative to the estimate (or the start, for an estimate near 0), in %
    const P = D.params;
    const scale = p => Math.max(Math.abs(p.estimate), Math.abs(p.start || 0)) || 1;
    Plotly.newPlot("estimates", [{{ type: "scatter", mode: "markers", orientation: "h",
      y: P.map(p => p.name), x: P.map(() => 0),
      error_x: {{ type: "data", symmetric: false,
        array: P.map(p => p.interval && p.interval[1] !== null ? 100 * (p.interval[1] - p.estimate) / scale(p) : 0),
        arrayminus: P.map(p => p.interval && p.interval[0] !== null ? 100 * (p.estimate - p.interval[0]) / scale(p) : 0) }},
      marker: {{ color: P.map(p => p.pinned ? "#1f77b4" : "#d62728"), size: 8 }},
      text: P.map(p => p.estimate.toPrecision(5) + " " + p.unit),
      hovertemplate: "%{{y}}: %{{text}}<extra></extra>" }}],
      {{ margin: {{ l: 230, r: 20, t: 10, b: 40 }}, xaxis: {{ title: {{ text:
        "95 % interval, % of the estimate (red: not pinned)" }}, zeroline: true,
        range: [-100, 100] }} }},
      {{ displaylogo: false }});
    const C = D.correlation;
    Plotly.newPlot("correlation", [{{ type: "heatmap", z: C.matrix, x: C.parameters,
      y: C.parameters, zmin: -1, zmax: 1, colorscale: "RdBu", reversescale: true,
      text: C.matrix.map(r => r.map(v => v.toFixed(2))), texttemplate: "%{{text}}",
      hovertemplate: "%{{y}} / %{{x}}: %{{z:.3f}}<extra></extra>" }}],
      {{ margin: {{ l: 230, r: 20, t: 10, b: 160 }}, yaxis: {{ autorange: "reversed" }} }},
      {{ displaylogo: false }});
    window.pneumadriveReport.ready = true;
  }});
}})();
</script>
</body></html>
"""

__all__ = ["build_calibration_html", "drive_series", "friction_series"]
