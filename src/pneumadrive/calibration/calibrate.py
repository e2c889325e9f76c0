"""``pneumadrive.calibrate``: the model of one's own drive, fitted to recordings of it.

Drive recordings (commands and readings) are fitted in two stages, each to what it pins
best (:mod:`~pneumadrive.calibration.drive`): first the mechanics from the drive's own
force balance, without a replay (:func:`~pneumadrive.calibration.drive.
friction_from_force_balance`: the static forces from the applied force at the
breakaways, the mass, the viscous term, the Coulomb forces and the Stribeck constant from
the momentum balance of the sliding spans); then the rest (the dead volumes by default)
by multiple shooting over short windows (0.1 s, where a replay drifts least), the
mechanics held. Friction
tests are fitted with seal friction (:mod:`~pneumadrive.calibration.friction_tests`).
Held-out recordings (``validate``) are scored with the fitted bench, never fitted.

:meth:`Calibration.write` writes a folder whole or not at all: ``bench.toml`` (the fitted
bench, loadable wherever a bench file is), ``calibration.json`` (estimates, units,
standard errors, 95 % intervals, correlations, what the data cannot pin and why, the
cost, and each recording's residuals), ``validation/NAME.csv`` (the model's prediction at
each held-out recording's instants) and figures.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pneumadrive.calibration import drive as _drive
from pneumadrive.calibration import friction_tests as _friction
from pneumadrive.calibration.recording import COLUMNS, Recording, read_recording
from pneumadrive.errors import ParameterError



@dataclass
class Calibration:
    """What :func:`calibrate` found (see the module's docstring)."""

    kind: str
    start: object                 # the bench it started from
    bench: object                 # the fitted bench
    estimates: dict               # name -> {estimate, unit, stderr, interval_95, pinned, ...}
    correlation: dict             # {"parameters": [...], "matrix": [[...]]}
    cost: float
    converged: bool
    message: str
    recordings: dict              # name -> {"role": fitted|validated, signal: {rms, largest}}
    predictions: dict = field(repr=False)   # validated name -> (t, {signal: array})
    figures: list = field(default_factory=list, repr=False)
    #: friction tests: the stick, seal and LuGre models compared (compare_friction_models)
    models: dict | None = None
    #: each recording against the model, for the interactive report (report=True)
    series: list | None = field(default=None, repr=False)

    def unpinned(self) -> dict[str, str]:
        """The parameters the data cannot pin, with why."""
        return {k: e["why_not_pinned"] for k, e in self.estimates.items() if not e["pinned"]}

    def summary(self) -> str:
        """One line: what was fitted, how well, and what is not pinned."""
        state = "converged" if self.converged else "NOT converged (what it found is written)"
        loose = self.unpinned()
        return (f"calibrated {len(self.estimates)} parameters of the bench on "
                f"{sum(1 for r in self.recordings.values() if r['role'] == 'fitted')} "
                f"{self.kind} recording(s): {state}, cost {self.cost:.4g}"
                + (f"; not pinned: {', '.join(loose)}" if loose else "; every parameter pinned"))

    def to_json(self) -> dict:
        return {"kind": self.kind, "converged": self.converged, "message": self.message,
                "cost": self.cost, "parameters": self.estimates,
                "correlation": self.correlation, "not_pinned": self.unpinned(),
                "recordings": self.recordings,
                **({"friction_models": self.models} if self.models is not None else {})}

    def write(self, out, *, overwrite: bool = False) -> Path:
        """Write the folder ``out`` whole (see the module's docstring)."""
        from pneumadrive.io.outfolder import OutputFolder

        folder = OutputFolder(out, overwrite=overwrite)
        with folder as tmp:
            (tmp / "bench.toml").write_text(self.bench.to_toml(), encoding="utf-8")
            (tmp / "calibration.json").write_text(json.dumps(self.to_json(), indent=2) + "\n",
                                                  encoding="utf-8")
            if self.predictions:
                (tmp / "validation").mkdir()
                for name, (t, signals) in self.predictions.items():
                    _write_csv(tmp / "validation" / f"{name}.csv", t, signals)
            for name, figure in self.figures:
                figure.savefig(tmp / name, dpi=100)
            if self.series is not None:
                from pneumadrive.calibration.report import build_calibration_html

                (tmp / "report.html").write_text(build_calibration_html(self, self.series),
                                                 encoding="utf-8")
        return Path(out)


def _write_csv(path: Path, t, signals: dict) -> None:
    names = list(signals)
    units = {**COLUMNS, "F_f": "N"}
    header = ",".join(["t [s]"] + [f"{n} [{units[n]}]" for n in names])
    table = np.column_stack([t] + [signals[n] for n in names])
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")


def _progress(enabled: bool):
    """A progress display: tqdm's bar when the campaign extra is installed, else a line
    every 20 evaluations on stderr."""
    if not enabled:
        return None, lambda: None
    try:
        from tqdm import tqdm

        bar = tqdm(desc="calibrating", unit=" replays", file=sys.stderr, leave=False,
                   mininterval=0.5)

        def tick(k, cost):
            bar.update(1)
            bar.set_postfix_str(f"cost {cost:.4g}", refresh=False)
        return tick, bar.close
    except ImportError:
        def tick(k, cost):
            if k % 20 == 0:
                print(f"calibrating: {k} replays, cost {cost:.4g}", file=sys.stderr)
        return tick, lambda: None


def _load(recordings) -> list[Recording]:
    return [r if isinstance(r, Recording) else read_recording(r) for r in recordings]


def calibrate(recordings, *, bench=None, free=None, sensors="bench", validate=(),
              progress: bool = True, figures: bool = True,
              report: bool = False) -> Calibration:
    """Fit the bench to ``recordings`` (paths or :class:`Recording`), all drive
    recordings or all friction tests.

    ``bench``: the starting point and everything not fitted (default the built-in
    bench); ``free``: dotted parameters, ``NAME`` or ``NAME=LO:HI`` (units allowed; drive
    recordings default to :data:`pneumadrive.calibration.drive.DEFAULT_FREE`; friction
    tests fit the seal model's own set); ``sensors``: ``"bench"`` (the bench's chain,
    what a real recording went through) or ``"ideal"``, or a SensorChain; ``validate``:
    held-out recordings, scored with the fitted bench; ``report``: also keep each
    recording against the fitted model, so that :meth:`Calibration.write` writes the
    interactive ``report.html`` (the ``report`` extra: plotly).
    """
    from pneumadrive.params import Bench, default_bench
    from pneumadrive.sensing.sensors import SensorChain

    if isinstance(recordings, (str, Path)) or hasattr(recordings, "kind"):
        recordings = [recordings]  # one recording, not its characters
    if isinstance(validate, (str, Path)) or hasattr(validate, "kind"):
        validate = [validate]
    bench = default_bench() if bench is None else bench
    from pneumadrive.errors import expect

    expect(bench, Bench, "bench")
    if isinstance(sensors, str):
        if sensors not in ("bench", "ideal"):
            raise ParameterError(f"sensors = {sensors!r}: expected 'bench' or 'ideal'")
        chain = SensorChain() if sensors == "bench" else SensorChain.ideal_sensors()
    elif isinstance(sensors, SensorChain):
        chain = sensors
    else:
        raise ParameterError(f"sensors: expected 'bench', 'ideal' or a SensorChain, got "
                             f"{type(sensors).__name__}")
    fitted_recs, held_out = _load(recordings), _load(validate)
    if not fitted_recs:
        raise ParameterError("calibrate: no recording given")
    kinds = {r.kind for r in fitted_recs + held_out}
    if len(kinds) > 1:
        raise ParameterError("calibrate: the recordings mix drive recordings and friction "
                             "tests; calibrate each kind on its own")
    kind = kinds.pop()
    if kind == "friction":
        if free is not None:
            raise ParameterError("--free: a friction test fits the seal model's parameters "
                                 "(its static and Coulomb forces, their pressure gains, the "
                                 "Stribeck constant and a viscous term); nothing to choose")
        return _calibrate_friction(fitted_recs, held_out, bench, figures, report)
    return _calibrate_drive(fitted_recs, held_out, bench, free, chain, progress, figures,
                            report)


def _calibrate_drive(recs, held_out, bench, free, chain, progress, figures,
                     report=False) -> Calibration:
    specs = list(_drive.DEFAULT_FREE if free is None else free)
    params = [s if isinstance(s, _drive.Free) else _drive.free_parameter(bench, s)
              for s in specs]
    balance = [p for p in params if p.name in _drive.BALANCE]
    shooting = [p for p in params if p.name not in _drive.BALANCE]
    quiet = _drive._quiet(chain)
    for rec in recs + held_out:       # every recording checked before the first fit
        _drive.prepare(rec, bench, quiet, window=_drive.WINDOW)
    estimates, converged, messages = {}, True, []
    names = [p.name for p in params]
    matrix = np.eye(len(names))
    current = bench
    if balance:
        found, (dynamic, corr) = _drive.friction_from_force_balance(
            recs, bench, quiet, {p.name for p in balance})
        idx = [names.index(n) for n in dynamic]
        matrix[np.ix_(idx, idx)] = corr
        changes = {}
        for p in balance:
            raw, se, why = found[p.name]
            value = min(max(raw, p.low), p.high)
            lo, hi = value - 1.96 * se, value + 1.96 * se
            reasons = [why] if why else []
            if value != raw:
                reasons.append(f"the force balance gives {raw:.4g} {p.unit}, held at the "
                               f"bound {value:.4g} {p.unit}")
            if not reasons and (lo <= p.low and hi >= p.high):
                reasons.append(f"its 95 % interval [{lo:.4g}, {hi:.4g}] {p.unit} is wider "
                               f"than the bounds [{p.low:.4g}, {p.high:.4g}]")
            estimates[p.name] = {"estimate": value, "unit": p.unit, "stderr": se,
                                 "interval_95": [lo, hi], "bounds": [p.low, p.high],
                                 "pinned": not reasons, "why_not_pinned": "; ".join(reasons),
                                 "method": "force balance (breakaways; momentum over "
                                           "sliding spans of 0.1 s)"}
            changes[p.name] = value
        current = _drive.bench_with(current, balance, [changes[p.name] for p in balance])
        messages.append("force balance: least squares")
    if shooting:
        tick, close = _progress(progress)
        try:
            fit = _drive.fit_drive(recs, current, free=shooting, sensors=chain,
                                   window=_drive.WINDOW, progress=tick)
        finally:
            close()
        current = fit.bench
        for name, e in fit.estimates.items():
            estimates[name] = {**e, "method": f"multiple shooting over windows of "
                                              f"{_drive.WINDOW:g} s"}
        converged = fit.converged
        messages.append(f"multiple shooting: {fit.message}")
        idx = [names.index(p.name) for p in shooting]
        matrix[np.ix_(idx, idx)] = fit.correlation
    estimates = {name: estimates[name] for name in names}
    # the residuals and the cost at the final bench (the last mass included)
    replays = [_drive.prepare(x, current, quiet, window=_drive.WINDOW) for x in recs]
    r, raw = _drive._residuals(replays, current, quiet, 2)
    cost = 0.5 * _drive._robust_cost(r)
    records = {name: {"role": "fitted", **_stats(s)}
               for name, s in _drive._summary(replays, raw).items()}
    predictions = {}
    for rec in held_out:
        rp = _drive.prepare(rec, current, quiet, window=_drive.WINDOW)
        out = _drive.predict(rp, current, quiet)
        predictions[rec.name] = (rec.t, out)
        records[rec.name] = {"role": "validated", **_stats(
            {k: (float(np.sqrt(np.mean((out[k] - rec[k]) ** 2))),
                 float(np.max(np.abs(out[k] - rec[k])))) for k in out})}
    cal = Calibration(kind="drive", start=bench, bench=current, estimates=estimates,
                      correlation={"parameters": names, "matrix": matrix.round(6).tolist(),
                                   "note": "within each stage (force balance, multiple "
                                           "shooting); 0 between the stages"},
                      cost=cost, converged=converged, message="; ".join(messages),
                      recordings=records, predictions=predictions)
    if figures or report:  # each recording's prediction, made once for both
        from pneumadrive.calibration.report import drive_series

        series = drive_series(recs, held_out, current, chain)
        if figures:
            cal.figures = _drive_figures(series)
        if report:
            cal.series = series
    return cal


def _stats(stats: dict) -> dict:
    units = {**COLUMNS, "F_f": "N"}
    return {name: {"rms": rms, "largest": big, "unit": units.get(name, "")}
            for name, (rms, big) in stats.items()}


def _calibrate_friction(recs, held_out, bench, figures, report=False) -> Calibration:
    fit = _friction.fit_friction_tests(recs, bench)
    estimates = {}
    for name, e in fit.estimates.items():
        lo, hi = e.interval
        estimates[f"friction.{name}" if name != "viscous_friction" else "load.viscous_friction"] = {
            "estimate": e.value, "unit": e.unit, "stderr": e.stderr,
            "interval_95": [lo, hi], "pinned": e.pinned, "why_not_pinned": e.why}
    names = list(estimates)
    records = {}
    for t in fit.tests:
        records[t.name] = {"role": "fitted", **_friction_stats(t, fit.model)}
    predictions = {}
    for r in held_out:
        samples = _friction.friction_samples(r, bench)
        records[samples.name] = {"role": "validated", **_friction_stats(samples, fit.model)}
        predictions[samples.name] = (samples.t, {"F_f": _friction.predicted_friction(
            samples, fit.model)})
    cal = Calibration(kind="friction", start=bench, bench=fit.bench(bench),
                      estimates=estimates,
                      correlation={"parameters": names, "matrix": fit.correlation.round(6).tolist(),
                                   "note": "the static forces (breakaway peaks) and the "
                                           "sliding parameters are fitted apart"},
                      cost=0.5 * fit.rms_sliding ** 2 * sum(t.v.size for t in fit.tests),
                      converged=True, message="friction tests: two linear and nonlinear "
                      "least-squares stages", recordings=records, predictions=predictions)
    cal.models = _friction.compare_friction_models(recs, bench)
    if figures:
        cal.figures = [("friction-curve.png", _friction_figure(fit, held_out, bench))]
    if report:
        from pneumadrive.calibration.report import friction_series

        cal.series = friction_series(fit, held_out, bench)
    return cal


def _friction_stats(samples, model) -> dict:
    predicted = _friction.predicted_friction(samples, model)
    r = predicted - samples.friction
    return {"F_f": {"rms": float(np.sqrt(np.mean(r ** 2))), "largest": float(np.max(np.abs(r))),
                    "unit": "N"}}


# --- figures ---------------------------------------------------------------------------------

def _drive_figures(series):
    """A figure a recording of ``series`` (:func:`pneumadrive.calibration.report.
    drive_series`: recorded and model readings, scaled): the position and both
    pressures, with their residuals."""
    from matplotlib.figure import Figure

    out = []
    for entry in series:
        t = entry["t"]
        shown = {name: (unit, rec, model) for name, unit, rec, model in entry["signals"]}
        fig = Figure(figsize=(11, 7.5))
        axes = fig.subplots(3, 2, sharex=True)
        for row, name in enumerate(("y_meas", "p_P_meas", "p_N_meas")):
            unit, rec, model = shown[name]
            ax, res = axes[row]
            ax.plot(t, rec, lw=0.8, label="recorded")
            ax.plot(t, model, lw=0.8, ls="--", label="model")
            ax.set_ylabel(f"{name} [{unit}]")
            res.plot(t, model - rec, lw=0.6, color="C3")
            res.set_ylabel(f"residual [{unit}]")
        axes[0, 0].legend(loc="best", fontsize=8)
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        fig.suptitle(f"{entry['name']}: recorded and simulated readings (windows of "
                     f"{_drive.WINDOW:g} s from the measured state)")
        fig.subplots_adjust(left=0.08, right=0.98, top=0.93, bottom=0.07, hspace=0.15,
                            wspace=0.25)
        out.append((f"fit-{entry['name']}.png", fig))
    return out


def _friction_figure(fit, held_out, bench):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 5.5))
    ax = fig.subplots()
    tests = list(fit.tests) + [_friction.friction_samples(r, bench) for r in held_out]
    for i, t in enumerate(tests):
        color = f"C{i % 10}"
        moving = np.abs(t.v) > _friction.SLIDING
        ax.plot(t.v[moving] * 1e3, t.friction[moving], ".", ms=1.5, color=color, alpha=0.4)
        p = t.pressure()
        speeds = np.abs(t.v[moving])
        lo, hi = (np.percentile(speeds, [1, 99]) if speeds.size else (0.002, 0.04))
        v = np.concatenate([-np.linspace(hi, lo, 100), np.linspace(lo, hi, 100)])
        curve = fit.model.sliding(v, p, float(np.median(t.gauge_n)))
        held = i >= len(fit.tests)
        ax.plot(v[v < 0] * 1e3, curve[v < 0], color=color, lw=1.5, ls="--" if held else "-")
        ax.plot(v[v > 0] * 1e3, curve[v > 0], color=color, lw=1.5, ls="--" if held else "-",
                label=f"{t.name} ({p / 1e5:.1f} bar{', held out' if held else ''})")
    ax.set_xlabel("v [mm/s]")
    ax.set_ylabel("friction force [N]")
    ax.set_title("Seal friction: measured (dots) and fitted at each test's pressure, "
                 "over the speeds tested")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    return fig
