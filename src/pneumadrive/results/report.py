"""Text reports of experiments: the side-by-side comparison with the paper, one row per
experiment, and the spread of metrics over noise seeds. Takes Experiments and metrics
dicts only; the CLI prints what these return."""

from __future__ import annotations

SPREAD_KEYS = (("max_dynamic_error_measured_m", 1e3, "max dynamic error, measured [mm]"),
               ("mean_static_error_measured_m", 1e3, "mean static error, measured [mm]"),
               ("max_dynamic_error_m", 1e3, "max dynamic error, true [mm]"),
               ("mean_static_error_m", 1e3, "mean static error, true [mm]"),
               ("slip_events", 1.0, "slip events, static"),
               ("slip_events_after_switch", 1.0, "slip events after switch"),
               ("runaways", 1.0, "runaways while held"),
               ("micro_slip_events", 1.0, "micro-slips"),
               ("slip_events_detected", 1.0, "slip events, detected"),
               ("pressure_drift_pa_per_s", 1e-3, "pressure drift [kPa/s]"),
               ("min_stiction_margin_n", 1.0, "min stiction margin [N]"))


def num(value, scale: float = 1.0, digits: int = 3) -> str:
    """A metric for a table: scaled, or "n/a" where it is null (see static_metrics_missing)."""
    return "n/a" if value is None else f"{scale * value:.{digits}f}"


def seed_spread(runs: list[dict]) -> dict:
    """Mean, standard deviation, min and max of each metric over runs (lists count)."""
    out = {}
    for key, _, _ in SPREAD_KEYS:
        values = [len(r[key]) if isinstance(r[key], list) else r[key] for r in runs
                  if key in r]
        arr = [float(v) for v in values if v is not None]
        if arr:
            mean = sum(arr) / len(arr)
            std = (sum((v - mean) ** 2 for v in arr) / max(len(arr) - 1, 1)) ** 0.5
            out[key] = {"mean": mean, "std": std, "min": min(arr), "max": max(arr)}
    return out


def spread_table(spread: dict, n: int) -> str:
    lines = [f"over {n} seeds: {'metric':<26} {'mean':>9} {'std':>9} {'min':>9} {'max':>9}"]
    for key, scale, label in SPREAD_KEYS:
        if key in spread:
            s = spread[key]
            lines.append(f"{'':14}{label:<26} " + " ".join(
                f"{scale * s[k]:>9.3f}" for k in ("mean", "std", "min", "max")))
    return "\n".join(lines)


def paper_values(scn) -> dict:
    """The values the paper reports for a scenario, in SI, keyed like the metrics: the
    paper's errors are what its sensors read, so they go with the measured ones."""
    p = scn.paper
    out = {}
    if p.max_dynamic_error is not None:
        out["max_dynamic_error_measured_m"] = p.max_dynamic_error
    if p.mean_static_error is not None:
        out["mean_static_error_measured_m"] = p.mean_static_error
    if p.slip_events is not None:
        out["slip_events_t"] = list(p.slip_events)
    return out


def comparison_table(experiments) -> str:
    """One side-by-side text table: for each scenario our value and the paper's."""
    def mm(key):
        return (lambda m: num(m[key], 1e3),
                lambda p: f"{1e3 * p[key]:.2f}" if key in p else "-")

    def count(key, paper=lambda p: "-"):
        return (lambda m: str(len(m[key])), paper)

    rows = [("max dynamic error, measured [mm]", *mm("max_dynamic_error_measured_m")),
            ("mean static error, measured [mm]", *mm("mean_static_error_measured_m")),
            ("max dynamic error, true [mm]", *mm("max_dynamic_error_m")),
            ("mean static error, true [mm]", *mm("mean_static_error_m")),
            ("slip events, static (plant)", *count("slip_events", lambda p: str(len(
                p["slip_events_t"])) if "slip_events_t" in p else "-")),
            ("  while held", *count("slip_events_after_switch")),
            ("runaways while held", *count("runaways")),
            ("micro-slips (< 10 um)", *count("micro_slip_events")),
            ("slip events, detected", *count("slip_events_detected")),
            ("last phase slips at [s]", lambda m: _last_phase_slips(m),
             lambda p: ", ".join(f"{x:g}" for x in p.get("slip_events_t", [])) or "none"),
            ("pressure drift [kPa/s]", lambda m: num(m["pressure_drift_pa_per_s"], 1e-3, 2),
             lambda p: "-"),
            ("min stiction margin [N]", lambda m: num(m["min_stiction_margin_n"], 1.0, 1),
             lambda p: "-")]
    header = ["metric"]
    for e in experiments:
        header += [f"{e.scenario.name} ({e.result.info.get('sensors', 'ideal').split(' ')[0]})",
                   "paper"]
    table = [header]
    for label, ours, theirs in rows:
        line = [label]
        for e in experiments:
            line += [ours(e.metrics), theirs(paper_values(e.scenario))]
        table.append(line)
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
             for r in table]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def rows_table(experiments) -> str:
    """One row per experiment: the metrics that compare laws, the errors as measured (the
    paper's value, where it reports one, in brackets)."""
    header = ["scenario", "sensors", "max dyn. error [mm]", "mean static error [mm]",
              "slips (static)", "while held", "runaways", "detected", "drift [kPa/s]"]
    table = [header]
    for e in experiments:
        m, p = e.metrics, paper_values(e.scenario)
        cells = []
        for key in ("max_dynamic_error_measured_m", "mean_static_error_measured_m"):
            cells.append(num(m[key], 1e3) + (f" ({1e3 * p[key]:.2f})" if key in p else ""))
        table.append([e.scenario.name, e.result.info.get("sensors", "ideal").split(" ")[0],
                      *cells, str(len(m["slip_events"])), str(len(m["slip_events_after_switch"])),
                      str(len(m["runaways"])), str(len(m["slip_events_detected"])),
                      num(m["pressure_drift_pa_per_s"], 1e-3, 2)])
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
             for r in table]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def _last_phase_slips(m) -> str:
    phases = m["static_phases"]
    if not phases:
        return "-"
    last = phases[-1]
    times = [s["t"] for s in m["slip_events"] if last["t_start"] <= s["t"] <= last["t_end"]]
    if not times:
        return "none"
    shown = ", ".join(f"{x:.1f}" for x in times[:3])
    return shown + (f" ... ({len(times)})" if len(times) > 3 else "")


