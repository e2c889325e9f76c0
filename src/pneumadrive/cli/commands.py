"""The ``pneumadrive`` command line: a thin layer over the library.

Every error caused by input (a bad file, parameter or option) is printed as one line
``pneumadrive: error: ...`` with exit status 2; nothing is written in that case.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from pneumadrive.io.outfolder import write_atomic
from pneumadrive.errors import ParameterError, SimulationError
from pneumadrive.results.report import (comparison_table, num, paper_values, rows_table, seed_spread,
                     spread_table)


class _Parser(argparse.ArgumentParser):
    def parse_args(self, args=None, namespace=None):
        parsed, extra = self.parse_known_args(args, namespace)
        if extra:  # named with the subcommand they were given to, not the top level
            command = getattr(parsed, "command", None)
            where = f"{command}: " if command else ""
            see = f"pneumadrive {command}" if command else "pneumadrive"
            raise ParameterError(f"{where}unrecognized arguments: {' '.join(extra)} "
                                 f"(see {see} --help)")
        return parsed

    def error(self, message: str) -> None:  # one line, no usage block
        command = self.prog.removeprefix("pneumadrive").strip()
        where = f"{command}: " if command else ""
        raise ParameterError(f"{where}{message} (see {self.prog} --help)")


#: each subcommand's examples, printed at the end of its --help
EXAMPLES = {
    "simulate": ["pneumadrive simulate --duration 4 --amplitude 0.5 --out out/open-loop"],
    "run": ["pneumadrive run paper-fig10 --out out/fig10",
            "pneumadrive run paper-fig9 --sensors ideal --set load.mass=\"20 kg\" --out out/heavy",
            "pneumadrive scenarios show paper-fig10 > mine.toml && pneumadrive run mine.toml "
            "--out out/mine"],
    "compare": ["pneumadrive compare paper-fig9 paper-fig10 --sensors both",
                "pneumadrive compare pid sliding backstepping --rows --json"],
    "sweep": ["pneumadrive sweep paper-fig10 --seeds 200 --out out/fig10-seeds",
              "pneumadrive sweep paper-fig10 --set load.mass=10:20:5 --seeds 20 --out out/mass"],
    "identify": ["pneumadrive identify --out out/identify",
                 "pneumadrive identify --map my-flow-map.csv --out out/my-valve"],
    "calibrate": ["pneumadrive calibrate run1.csv run2.csv --validate run3.csv --out mydrive",
                  "pneumadrive sweep no-stick-slip --bench mydrive/bench.toml --seeds 200 "
                  "--out mycure"],
    "warmup": ["pneumadrive warmup", "pneumadrive warmup paper-fig10 --show"],
    "report": ["pneumadrive run paper-fig10 --out out/fig10 && pneumadrive report out/fig10",
               "pneumadrive run paper-fig10 --report --out out/fig10-report",
               "pneumadrive sweep paper-fig10 --seeds 200 --out out/fig10-seeds && "
               "pneumadrive report out/fig10-seeds --run 17"],
    "export-fmu": ["pneumadrive export-fmu drive paper-fig10 --out drive.fmu",
                   "pneumadrive export-fmu controller paper-fig10 --fmi 3 --out controller.fmu",
                   "pneumadrive export-fmu controller no-stick-slip --binary --out c.fmu",
                   "pneumadrive export-fmu closed-loop paper-fig10 --out loop.fmu"],
    "export-c": ["pneumadrive export-c no-stick-slip --out c-controller",
                 "pneumadrive export-c paper-fig10 --bench mydrive/bench.toml --out c-fig10"],
    "bench": ["pneumadrive bench > mybench.toml",
              "pneumadrive run paper-fig10 --bench mybench.toml --out out/mybench"],
    "scenarios": ["pneumadrive scenarios",
                  "pneumadrive scenarios show paper-fig10 > mine.toml"],
}


def _export_options(parser, sensors: str, example: str, replaced: str) -> None:
    """The options export-fmu and export-c share: the chain, --set, --overwrite and
    --allow-poor-fit."""
    parser.add_argument("--sensors", choices=("scenario", "ideal", "bench"),
                        default="scenario", help=sensors)
    parser.add_argument("--set", action="append", metavar="NAME=VALUE",
                        help=f"change a dotted parameter, e.g. {example}")
    parser.add_argument("--overwrite", action="store_true", help=f"replace {replaced}")
    parser.add_argument("--allow-poor-fit", action="store_true",
                        help="export on a control model whose fit has R^2 below 0.96")


def _epilog(command: str) -> str:
    return "examples:\n" + "\n".join(f"  {line}" for line in EXAMPLES[command])


def _bench(path: str | None):
    from pneumadrive.params import Bench, default_bench

    return default_bench() if path is None else Bench.from_toml(path)


def _cmd_simulate(args) -> int:
    import math

    import numpy as np

    from pneumadrive.results.plots import plot_drive
    from pneumadrive.engine.simulate import InitialState, simulate

    bench = _bench(args.bench)
    if not args.duration > 0:
        raise ParameterError(f"--duration = {args.duration:g} s: must be > 0")
    out = Path(args.out)
    if not math.isfinite(args.duration) or args.duration > 1e6:
        raise ParameterError(f"--duration = {args.duration:g} s: allowed range (0, 1e6] s")
    # open-loop demonstration: a slow push-pull sine from balanced pressures; the
    # carriage breaks away, slips and sticks at every half period
    c = bench.cylinder
    p_p = 4.5e5
    p_n = (p_p * c.area_p - bench.external_force) / c.area_n
    amplitude, freq = args.amplitude, 0.5

    def commands(t):
        u = amplitude * np.sin(2 * np.pi * freq * t)
        return u, -u

    from pneumadrive.io.outfolder import OutputFolder

    folder = OutputFolder(args.out, overwrite=args.overwrite)  # checked before running
    with folder as tmp:
        result = simulate(bench, commands, duration=args.duration,
                          sample_time=args.sample_time, substeps=args.substeps,
                          initial=InitialState(pressure_p=p_p, pressure_n=min(p_n, 7e5)))
        result.to_csv(tmp / "timeseries.csv")
        result.events_to_csv(tmp / "events.csv")
        fig = plot_drive(result, bench, title=f"Open loop: u_P = -u_N = {amplitude:g} V "
                         f"sin(2 pi {freq:g} Hz t)")
        fig.savefig(tmp / "simulation.png", dpi=110)
    kinds = [e.kind for e in result.events]
    summary = {k: kinds.count(k) for k in sorted(set(kinds))}
    print(f"simulated {args.duration:g} s at Ts = {args.sample_time * 1e3:g} ms: "
          f"events {json.dumps(summary)}; wrote {out / 'timeseries.csv'}, "
          f"{out / 'events.csv'}, {out / 'simulation.png'}")
    return 0


FORMATS = ("csv", "npz", "parquet")


def _formats(text: str) -> tuple[str, ...]:
    """--format csv,npz,parquet: the time series' files, checked before anything runs."""
    kinds = tuple(dict.fromkeys(k.strip() for k in text.split(",") if k.strip()))
    bad = [k for k in kinds if k not in FORMATS]
    if bad or not kinds:
        raise ParameterError(f"--format {text!r}: expected one or more of "
                             f"{', '.join(FORMATS)}, comma separated")
    if "parquet" in kinds:
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise ParameterError("--format parquet: needs pyarrow (pip install "
                                 "'pneumadrive[campaign]')") from None
    return kinds


def _stream_for(scn, record_every: int, formats, tmp: Path):
    """A Stream into ``tmp`` for a run longer than a chunk that keeps every sample
    (pneumadrive.engine.stream): its series goes to disk, in each format asked for, as it
    is computed."""
    import importlib

    from pneumadrive.engine.stream import Stream

    chunk = importlib.import_module("pneumadrive.engine.simulate")._CHUNK
    samples = int(round(scn.trajectory.end / scn.sample_time)) + 1
    if record_every != 1 or samples <= chunk:
        return None
    tmp.mkdir(parents=True, exist_ok=True)
    parts = {kind: tmp / f".timeseries.{kind}.part" for kind in formats}
    return Stream(samples, parts.get("csv"), npz=parts.get("npz"),
                  parquet=parts.get("parquet"))


def _write_experiment(exp, out: Path, figures, formats=("csv",), stream=None) -> list[Path]:
    """The run's files in ``out``; its figure is queued on ``figures`` (written by
    ``figures.finish()``). A streamed run's series is already on disk, and its figure's
    copy in the stream."""
    out.mkdir(parents=True, exist_ok=True)
    scn = exp.scenario
    # the figure first: a second process draws it while this one writes the rest
    if stream is None:
        figure = figures.experiment(exp.result, out / "figure.png",
                                    title=f"{scn.name}: {scn.title}", metrics=exp.metrics)
        writers = {"csv": exp.result.to_csv, "npz": exp.result.to_npz,
                   "parquet": exp.result.to_parquet}
        paths = [write_atomic(out / f"timeseries.{kind}", writers[kind]) for kind in formats]
    else:
        r = exp.result
        figure = figures.experiment(stream.thinned(r.events, r.sample_time, r.info),
                                    out / "figure.png", title=f"{scn.name}: {scn.title}",
                                    metrics=exp.metrics, thinned=True)
        stream.finish(r)
        paths = []
        for kind, part in (("csv", stream.csv), ("npz", stream.npz),
                           ("parquet", stream.parquet)):
            if kind in formats:
                paths.append(out / f"timeseries.{kind}")
                os.replace(part, paths[-1])
    paths.append(write_atomic(out / "events.csv", exp.result.events_to_csv))
    from pneumadrive._version import __version__

    from pneumadrive.control.model import MIN_R2

    metrics = {"scenario": scn.name, **exp.metrics,
               "control_model_r2": exp.model.r2,
               # run on a model below the least R^2, because the user allowed it
               "control_model_poor_fit": any(v < MIN_R2 for v in exp.model.r2.values()),
               "substeps": scn.substeps,
               # enough to run it again from this file alone (Scenario.from_dict)
               "run": {"pneumadrive": __version__, "sample_time_s": scn.sample_time,
                       "substeps": scn.substeps,
                       "record_every": exp.result.info.get("record_every", 1),
                       "seed": None if scn.sensors.ideal else scn.sensors.seed,
                       "scenario": scn.to_dict()}}
    text = json.dumps(metrics, indent=2) + "\n"
    paths.append(write_atomic(out / "metrics.json",
                         lambda p: p.write_text(text, encoding="utf-8")))
    paths.append(figure)
    return paths


def _settings(items: list[str] | None) -> dict[str, str]:
    """``NAME=VALUE`` options as a dict (a NAME once)."""
    out: dict[str, str] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE, e.g. "
                                 "friction.static_force_pos=\"140 N\"")
        if name in out:
            raise ParameterError(f"--set {name}: given twice")
        out[name] = value.strip()
    return out


def _load(name: str, settings: dict, allow_poor_fit: bool = False, bench: str | None = None):
    import dataclasses

    from pneumadrive.experiments.campaign.design import parse_spec
    from pneumadrive.experiments.scenario import load_scenario

    scn = load_scenario(name)
    if bench:   # a bench of one's own (a calibrated one) under the scenario
        scn = dataclasses.replace(scn, bench=_bench(bench))
    if allow_poor_fit:
        scn = scn.replace(**{"identification.allow_poor_fit": True})
    if not settings:
        return scn
    values = {}
    for key, text in settings.items():
        spec = parse_spec(key, text)
        if not hasattr(spec, "values") or len(spec.values) != 1:
            raise ParameterError(f"--set {key}={text}: one value here (a sweep takes lists, "
                                 "ranges and distributions)")
        values[key] = spec.values[0]
    return scn.replace(**values)


def _fault_text(m: dict) -> str:
    """What the faults and the guard did, for the summary line ('' without either)."""
    text = ""
    if m.get("faults"):
        if m.get("max_error_after_fault_m") is None:
            text += (f"{len(m['faults'])} fault(s), none acting: "
                     f"{m.get('faults_missing', 'every one starts after the run')}; ")
        else:
            text += (f"{len(m['faults'])} fault(s): max error after "
                     f"{m['max_error_after_fault_m'] * 1e3:.1f} mm, "
                     f"{m['end_stop_impacts_after_fault']} end-stop impacts; ")
    if "guard_trip" in m:
        trip = m["guard_trip"]
        text += ("guard not tripped; " if trip is None else
                 f"guard tripped at {trip['time_s']:.3f} s ({trip['reason']}"
                 + (f", clamped at {trip['clamp_s']:.3f} s" if "clamp_s" in trip else "")
                 + "); ")
    return text


def _cmd_run(args) -> int:
    from pneumadrive.engine.ahead import Ahead
    from pneumadrive.cli.figures import Figures

    # its process imports matplotlib while this one simulates; on a first run a forked
    # copy of this one compiles the integrator while this one compiles the rest (Ahead)
    with Figures() as figures, Ahead() as ahead:
        return _run(args, figures, ahead)


def _run(args, figures, ahead) -> int:
    from pneumadrive.io.outfolder import OutputFolder
    from pneumadrive.experiments.scenario import run_scenario

    scn = _with_sensors(_load(args.scenario, _settings(args.set), args.allow_poor_fit,
                              args.bench),
                        args.sensors)
    ahead.start(scn.bench)
    if args.seeds < 1:
        raise ParameterError(f"--seeds = {args.seeds}: must be >= 1")
    if args.seeds > 1 and scn.sensors.ideal:
        raise ParameterError("--seeds: the scenario's sensors are ideal (no noise to seed)")
    formats = _formats(args.format)
    from pneumadrive.experiments.scenario import check_record_every

    check_record_every(scn, args.record_every)
    if args.report:
        _need_report()
    folder = OutputFolder(args.out, overwrite=args.overwrite)  # checked before running
    with folder as tmp:
        print(f"running {scn.name} ({scn.trajectory.end:g} s simulated)...", file=sys.stderr)
        stream = _stream_for(scn, args.record_every, formats, tmp)
        try:
            exp = run_scenario(scn, record_every=args.record_every, stream=stream)
        finally:
            if stream is not None:
                stream.close()
        paths = _write_experiment(exp, tmp, figures, formats, stream=stream)
        figures.finish()
        m = exp.metrics
        if args.report:
            from pneumadrive.results.interactive import load_run, write_report

            result = exp.result if stream is None else load_run(tmp)[0]  # streamed: the file
            paths.append(write_report(result, tmp / "report.html", metrics=m,
                                      scenario=exp.scenario.to_dict()))
        spread = None
        if args.seeds > 1:
            runs = [m]
            for i in range(1, args.seeds):
                seed = scn.sensors.seed + i
                print(f"[{i + 1}/{args.seeds}] seed {seed}", file=sys.stderr)
                runs.append(run_scenario(scn.with_sensors(scn.sensors.with_seed(seed)),
                                         record_every=args.record_every).metrics)
            spread = seed_spread(runs)
            paths.append(write_atomic(tmp / "seeds.json", lambda p: p.write_text(json.dumps(
                {"seeds": [scn.sensors.seed + i for i in range(args.seeds)], "spread": spread},
                indent=2) + "\n", encoding="utf-8")))
    paths = [folder.final(p) for p in paths]
    print(f"{scn.name}: max dynamic error {num(m['max_dynamic_error_measured_m'], 1e3)} mm, "
          f"mean static error {num(m['mean_static_error_measured_m'], 1e3)} mm (measured; true "
          f"{num(m['max_dynamic_error_m'], 1e3)}, {num(m['mean_static_error_m'], 1e3)} mm"
          + (f"; {m['static_metrics_missing']}" if m.get("static_metrics_missing") else "")
          + "), "
          f"{len(m['slip_events'])} slip events in static phases "
          f"({len(m['slip_events_after_switch'])} while held), {len(m['runaways'])} runaways; "
          + _fault_text(m) + f"wrote {', '.join(str(p) for p in paths)}")
    if spread is not None:
        print(spread_table(spread, args.seeds))
    return 0


def _need_report() -> None:
    import importlib.util

    if importlib.util.find_spec("plotly") is None:
        raise ParameterError("--report: the interactive report needs plotly (pip install "
                             "'pneumadrive[report]')")


def _cmd_report(args) -> int:
    from pneumadrive.results.interactive import load_run, write_report

    _need_report()
    if (Path(args.folder) / "campaign.json").is_file():
        from pneumadrive.experiments.campaign.report import write_campaign_report

        path = write_campaign_report(args.folder, runs=args.run or (), out=args.out,
                                     overwrite=args.overwrite)
        built = [f"reports/run-{r:06d}.html" for r in args.run or ()]
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB"
              + (f"; and {', '.join(built)}" if built else "") + "; open it in a browser)")
        return 0
    if args.run:
        raise ParameterError(f"--run: {args.folder} holds a run, not a campaign (no "
                             "campaign.json)")
    result, metrics, scenario = load_run(args.folder)
    out = Path(args.out) if args.out else Path(args.folder) / "report.html"
    path = write_report(result, out, metrics=metrics, scenario=scenario,
                        overwrite=args.overwrite)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB, {result.t.size:,} samples over "
          f"{result.t[-1] - result.t[0]:g} s; open it in a browser)")
    return 0


def _with_sensors(scn, choice: str):
    from pneumadrive.sensing.sensors import SensorChain

    if choice == "scenario":
        return scn
    if choice == "ideal":
        return scn.with_sensors(SensorChain.ideal_sensors())
    return scn.with_sensors(scn.sensors if not scn.sensors.ideal else SensorChain())


def _cmd_compare(args) -> int:
    from pneumadrive.cli.figures import Figures

    with Figures(parallel=None if args.out else False) as figures:
        return _compare(args, figures)


def _compare(args, figures) -> int:
    from contextlib import nullcontext

    from pneumadrive.io.outfolder import OutputFolder
    from pneumadrive.experiments.scenario import run_scenario

    settings = _settings(args.set)
    formats = _formats(args.format)
    loaded = [_load(s, settings, args.allow_poor_fit, args.bench)
              for s in args.scenarios]  # all refused before any runs
    names = [s.name for s in loaded]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ParameterError(f"compare: scenario {twice[0]!r} given twice (each writes its "
                             "own folder)")
    choices = ("ideal", "bench") if args.sensors == "both" else (args.sensors,)
    scenarios = [_with_sensors(s, c) for s in loaded for c in choices]
    folder = OutputFolder(args.out, overwrite=args.overwrite) if args.out else None
    experiments = []
    with folder if folder is not None else nullcontext() as tmp:
        for i, scn in enumerate(scenarios, 1):
            print(f"[{i}/{len(scenarios)}] running {scn.name} ({scn.trajectory.end:g} s "
                  "simulated)", file=sys.stderr)
            exp = run_scenario(scn)
            experiments.append(exp)
            if tmp is not None:
                tag = "" if len(choices) == 1 else ("-ideal" if scn.sensors.ideal else "-bench")
                _write_experiment(exp, tmp / f"{scn.name}{tag}", figures, formats)
        figures.finish()
    if args.json:
        print(json.dumps([{"scenario": e.scenario.name, "metrics": e.metrics,
                           "paper": paper_values(e.scenario)} for e in experiments], indent=2))
    elif args.rows:
        print(rows_table(experiments))
    else:
        print(comparison_table(experiments))
        if args.out:
            files = ", ".join([f"timeseries.{k}" for k in formats]
                              + ["events.csv", "metrics.json", "figure.png"])
            print(f"wrote {args.out}/<scenario>/{{{files}}}")
    return 0


def _cmd_identify(args) -> int:
    import dataclasses

    from pneumadrive.control.model import identify
    from pneumadrive.results.plots import plot_identification

    bench = _bench(args.bench)
    if args.map:
        path = Path(args.map).resolve()
        bench = dataclasses.replace(bench, flow=dataclasses.replace(bench.flow, map_file=str(path)))
    from pneumadrive.io.outfolder import OutputFolder

    folder = OutputFolder(args.out, overwrite=args.overwrite)  # checked before running
    model, data = identify(bench, allow_poor_fit=args.allow_poor_fit)
    out = Path(args.out)
    result = {"degree": len(model.phi) - 1, "pressure_domain_pa": [model.p_low, model.p_high],
              "variable": "s = (p - p_low) / (p_high - p_low)", "r2": model.r2,
              "phi_kg_s": model.phi.tolist(), "psi_pos_kg_s_v": model.psi_pos.tolist(),
              "psi_neg_kg_s_v": model.psi_neg.tolist()}
    with folder as tmp:
        (tmp / "control_model.json").write_text(json.dumps(result, indent=2) + "\n",
                                                encoding="utf-8")
        plot_identification(model, data).savefig(tmp / "identification.png", dpi=100)
    r2 = ", ".join(f"{k} {v:.4f}" for k, v in model.r2.items())
    print(f"control model identified: R^2 {r2}; wrote {out / 'control_model.json'}, "
          f"{out / 'identification.png'}")
    return 0


def _cmd_bench(args) -> int:
    bench = _bench(args.bench)  # validated, the packaged one too
    if args.bench is None:
        # the packaged file as it is: its units (bore = "80 mm") and, for every value,
        # whether it is the paper's, physics or a reconstruction
        from importlib import resources

        text = (resources.files("pneumadrive") / "data" / "bench.toml").read_text("utf-8")
    else:
        text = bench.to_toml()
    if args.out:
        out = Path(args.out)
        if out.is_dir():
            raise ParameterError(f"--out {args.out}: is a folder; give a file name")
        if out.exists() and not args.overwrite:
            raise ParameterError(f"--out {args.out}: exists; give another name, or "
                                 "--overwrite to replace it")
        write_atomic(out, lambda p: p.write_text(text, encoding="utf-8"))
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def _cmd_scenarios(args) -> int:
    from importlib import resources

    from pneumadrive.experiments.scenario import builtin_scenarios, load_scenario

    names = builtin_scenarios()
    if args.action is None:
        width = max(map(len, names))
        for name in names:
            print(f"{name:<{width}}  {load_scenario(name).title}")
        return 0
    if args.name is None:
        raise ParameterError("scenarios show: which scenario? (one of "
                             f"{', '.join(names)})")
    if args.name not in names:
        raise ParameterError(f"scenarios show {args.name}: not a built-in scenario (one of "
                             f"{', '.join(names)})")
    ref = resources.files("pneumadrive") / "data" / "scenarios" / f"{args.name}.toml"
    sys.stdout.write(ref.read_text(encoding="utf-8"))
    return 0


def _cmd_export_fmu(args) -> int:
    from pneumadrive.fmi import export_fmu

    library = {"2": "pythonfmu", "3": "pythonfmu3"}[args.fmi]
    if not args.binary:
        try:
            __import__(library)
        except ImportError:
            raise ParameterError(f"export-fmu --fmi {args.fmi}: needs {library} (pip "
                                 "install 'pneumadrive[fmi]')") from None
    scn = _with_sensors(_load(args.scenario, _settings(args.set), args.allow_poor_fit,
                              args.bench),
                        args.sensors)
    path = export_fmu(args.kind, scn, args.out, fmi=args.fmi, overwrite=args.overwrite,
                      binary=args.binary)
    if args.binary:
        print(f"wrote {path} (FMI {args.fmi}.0 co-simulation, Ts = {scn.sample_time:g} s; "
              "compiled C, no Python inside; its sources/ build it for another platform)")
    else:
        print(f"wrote {path} (FMI {args.fmi}.0 co-simulation, Ts = {scn.sample_time:g} s; it "
              f"runs this machine's Python, which needs pneumadrive installed)")
    return 0


def _cmd_export_c(args) -> int:
    from pneumadrive.cexport import HEADER, SOURCE, export_c

    scn = _with_sensors(_load(args.scenario, _settings(args.set), args.allow_poor_fit,
                              args.bench),
                        args.sensors)
    path = export_c(scn, args.out, overwrite=args.overwrite)
    print(f"wrote {path}/{HEADER}, {SOURCE} and README.md (the controller of "
          f"{scn.name}, C99, Ts = {scn.sample_time:g} s)")
    return 0


def _cmd_sweep(args) -> int:
    from pneumadrive.experiments.campaign import sweep

    params = _settings(args.set)
    scenario = args.scenario
    if args.allow_poor_fit or args.bench:
        scenario = _load(scenario, {}, args.allow_poor_fit, args.bench)
    table = sweep(scenario, params, seeds=args.seeds, design=args.design,
                  samples=args.samples, design_seed=args.design_seed, workers=args.workers,
                  scheduler=args.scheduler, out=args.out, resume=args.resume,
                  keep_series=args.keep_series, quiet=False)
    ok = int((table["status"] == "ok").sum())
    print(f"{len(table)} runs ({ok} ok, {len(table) - ok} failed); wrote {args.out}/runs.csv, "
          "runs.parquet, summary.csv, campaign.json")
    return 0 if ok == len(table) else 1


def _cmd_calibrate(args) -> int:
    from pneumadrive.calibration.calibrate import calibrate
    from pneumadrive.io.outfolder import OutputFolder

    OutputFolder(args.out, overwrite=args.overwrite)  # the folder checked before fitting
    if args.report:
        _need_report()
    cal = calibrate(args.recordings, bench=_bench(args.bench) if args.bench else None,
                    free=args.free, sensors=args.sensors, validate=args.validate or (),
                    report=args.report)
    cal.write(args.out, overwrite=args.overwrite)
    print(f"{cal.summary()}; wrote {Path(args.out) / 'bench.toml'}, "
          f"{Path(args.out) / 'calibration.json'}"
          + (f", {Path(args.out) / 'report.html'}" if args.report else ""))
    return 0 if cal.converged else 1


def _cmd_warmup(args) -> int:
    """Compile (or load) the kernels of every shipped scenario's combination of plug-ins,
    with both sensor sets, and the open loop: for images and cluster workers."""
    import time

    import numpy as np

    from pneumadrive.experiments.scenario import builtin_scenarios, load_scenario, run_scenario
    from pneumadrive.sensing.sensors import SensorChain
    from pneumadrive.engine.simulate import simulate

    from pneumadrive.jit.codegen import LOADED, USED

    names = builtin_scenarios() if not args.scenarios else args.scenarios
    t0 = time.perf_counter()
    seen = set()
    for name in names:
        scn = load_scenario(name)
        key = (scn.bench.friction.model, scn.controller.position_law, scn.controller.law)
        if key in seen and not args.show:
            continue
        seen.add(key)
        del USED[:]
        # the trajectory up to its last move and a second of the static phase after it
        last = scn.trajectory.moves[-1] if scn.trajectory.moves else None
        short = scn.replace(**{"trajectory.end": min(scn.trajectory.end,
                                                     last.start + last.duration + 1.0)}) \
            if last else scn
        for chain in (SensorChain.ideal_sensors(), SensorChain()):
            run_scenario(short.with_sensors(chain))
            run_scenario(short.with_sensors(chain), compiled=False) if args.generic else None
            if args.faults:   # the loop's other specialisation: with the fault hooks
                run_scenario(short.with_sensors(chain).replace(**{"guard.enabled": "true"}))
        print(f"ready: {name}", file=sys.stderr)
        if args.show:  # the generated modules this scenario runs, to open or break in
            for module in sorted(set(USED)):
                print(f"  {module}: {LOADED[module]}")
    simulate(load_scenario(names[0]).bench, np.zeros((10, 2)))
    from pneumadrive.engine.ahead import compile_small_kernels

    compile_small_kernels()  # the CSV writer's (a run writes one)
    print(f"warm: {len(seen)} combinations of plug-ins and the open loop, "
          f"{time.perf_counter() - t0:.1f} s")
    return 0


_BENCH = ("a bench file (TOML; a calibrated bench.toml, say) to run the scenario on, "
          "instead of its own bench")
_OVERWRITE = ("replace the --out folder whole if it holds an earlier run (refused without "
              "it; never if it holds other files)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pneumadrive", description="Electropneumatic servo drive with true "
                     "stick-slip: simulation, control and the paper's experiments.")
    from pneumadrive._version import __version__

    parser.add_argument("--version", action="version", version=f"pneumadrive {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser,
                                metavar="COMMAND")
    parser.epilog = ("examples:\n  pneumadrive scenarios\n  pneumadrive run paper-fig10 "
                     "--out out/fig10\n  pneumadrive COMMAND --help  (each command's options "
                     "and examples)")
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    scn = sub.add_parser("scenarios", help="list the built-in scenarios, or print one as a "
                         "commented TOML file to start from")
    scn.add_argument("action", nargs="?", choices=("show",), help="show: print one scenario")
    scn.add_argument("name", nargs="?", help="the scenario to show")
    scn.set_defaults(func=_cmd_scenarios)
    sim = sub.add_parser("simulate", help="open-loop simulation of the bench: CSV and figure")
    sim.add_argument("--bench", help="bench parameter file (TOML); default: the built-in bench")
    sim.add_argument("--out", default="out/simulate", help="output folder (default out/simulate)")
    sim.add_argument("--duration", type=float, default=10.0, help="[s] (default 10)")
    sim.add_argument("--amplitude", type=float, default=1.0, help="command amplitude [V] (default 1)")
    sim.add_argument("--sample-time", type=float, default=1e-3, help="Ts [s] (default 0.001)")
    sim.add_argument("--substeps", type=int, default=2, help="integration steps per sample (default 2)")
    sim.add_argument("--overwrite", action="store_true", help=_OVERWRITE)
    sim.set_defaults(func=_cmd_simulate)
    run = sub.add_parser("run", help="run a scenario: time series, metrics.json, figure")
    run.add_argument("--bench", help=_BENCH)
    run.add_argument("scenario", help="a scenario file, or a built-in name (pneumadrive "
                     "scenarios lists them)")
    run.add_argument("--out", default="out/run", help="output folder (default out/run)")
    run.add_argument("--sensors", choices=("scenario", "ideal", "bench"), default="scenario",
                     help="measurement chain: the scenario's (default), ideal, or the bench's")
    run.add_argument("--seeds", type=int, default=1,
                     help="run N noise seeds and report the metrics' spread (seeds.json)")
    run.add_argument("--set", action="append", metavar="NAME=VALUE",
                     help="change a dotted parameter, e.g. friction.static_force_pos=\"140 N\"")
    run.add_argument("--format", default="csv", help="the time series' files: csv, npz, "
                     "parquet, or several comma separated (default csv)")
    run.add_argument("--record-every", type=int, default=1, metavar="N",
                     help="keep every Nth sample only (long runs: memory stays flat; the "
                     "metrics are taken on the kept samples)")
    run.add_argument("--overwrite", action="store_true", help=_OVERWRITE)
    run.add_argument("--report", action="store_true",
                     help="also write report.html, the run to explore in a browser (the "
                     "report extra: plotly)")
    run.add_argument("--allow-poor-fit", action="store_true",
                     help="run on a control model whose fit has R^2 below 0.96")
    run.set_defaults(func=_cmd_run)
    rep = sub.add_parser("report", help="an interactive HTML report of a run's folder, to "
                         "explore in a browser")
    rep.add_argument("folder", help="the folder `pneumadrive run ... --out` or `sweep ... "
                     "--out` wrote")
    rep.add_argument("--out", help="the report's file (default FOLDER/report.html)")
    rep.add_argument("--run", type=int, action="append", metavar="ID",
                     help="a campaign's run to build the report of too (its kept series, or "
                     "the run again), linked from the campaign's; repeatable")
    rep.add_argument("--overwrite", action="store_true",
                     help="replace a report written before (never another file)")
    rep.set_defaults(func=_cmd_report)
    cmp_ = sub.add_parser("compare", help="run scenarios and print one table with the paper's values")
    cmp_.add_argument("--bench", help=_BENCH)
    cmp_.add_argument("scenarios", nargs="+", help="scenario files or built-in names")
    cmp_.add_argument("--json", action="store_true", help="print JSON instead of the table")
    cmp_.add_argument("--rows", action="store_true",
                      help="one row per scenario (for many scenarios, e.g. all the laws)")
    cmp_.add_argument("--out", help="also write each run to OUT/<scenario>/")
    cmp_.add_argument("--sensors", choices=("scenario", "ideal", "bench", "both"),
                      default="scenario", help="measurement chain; 'both' puts ideal and "
                      "bench results side by side")
    cmp_.add_argument("--set", action="append", metavar="NAME=VALUE",
                      help="change a dotted parameter in every scenario")
    cmp_.add_argument("--format", default="csv", help="with --out, the time series' files: "
                      "csv, npz, parquet, or several comma separated (default csv)")
    cmp_.add_argument("--overwrite", action="store_true", help=_OVERWRITE)
    cmp_.add_argument("--allow-poor-fit", action="store_true",
                     help="run on a control model whose fit has R^2 below 0.96")
    cmp_.set_defaults(func=_cmd_compare)
    sw = sub.add_parser("sweep", help="a campaign over parameters and noise seeds: runs.csv, "
                        "runs.parquet, summary.csv")
    sw.add_argument("--bench", help=_BENCH)
    sw.add_argument("scenario", help="a scenario file, or a built-in name")
    sw.add_argument("--set", action="append", metavar="NAME=SPEC",
                    help="a dotted parameter and its values: a value, a list a,b,c, a range "
                    "start:stop:count, or uniform(a,b), normal(m,s), lognormal(m,s) "
                    "(bounds: normal(m,s,lo,hi)) for --design random or lhs")
    sw.add_argument("--seeds", type=int, help="N noise seeds for each point")
    sw.add_argument("--design", choices=("grid", "random", "lhs"), default="grid")
    sw.add_argument("--samples", type=int, help="points of a random or lhs design")
    sw.add_argument("--design-seed", type=int, default=0, help="seed of the design's draws")
    sw.add_argument("--workers", type=int, help="local processes (default: every core)")
    sw.add_argument("--scheduler", help="a Dask scheduler's address, or local:N")
    sw.add_argument("--out", default="out/sweep", help="the campaign's folder (default out/sweep)")
    sw.add_argument("--resume", action="store_true", help="finish the campaign in --out")
    sw.add_argument("--keep-series", action="store_true",
                    help="also keep each run's time series (OUT/series/run-<id>.npz)")
    sw.add_argument("--allow-poor-fit", action="store_true",
                     help="run on a control model whose fit has R^2 below 0.96")
    sw.set_defaults(func=_cmd_sweep)
    ident = sub.add_parser("identify", help="identify the control model (Fig. 5)")
    ident.add_argument("--bench", help="bench parameter file (TOML); default: the built-in bench")
    ident.add_argument("--map", help="measured flow map CSV (u_V,p_Pa,qm_kg_s)")
    ident.add_argument("--out", default="out/identify", help="output folder (default out/identify)")
    ident.add_argument("--overwrite", action="store_true", help=_OVERWRITE)
    ident.add_argument("--allow-poor-fit", action="store_true",
                     help="run on a control model whose fit has R^2 below 0.96")
    ident.set_defaults(func=_cmd_identify)
    cal = sub.add_parser(
        "calibrate", help="fit the bench to recordings of your own drive: bench.toml, "
        "calibration.json, figures",
        description="Fit the bench to recordings (CSV or .csv.gz with the header of "
        "timeseries.csv): drive recordings (t, u_P, u_N, y_meas, p_P_meas, p_N_meas) or "
        "friction tests (t, y_meas, F_ext_meas, p_P_meas, p_N_meas).",
)
    cal.add_argument("recordings", nargs="+", help="the recordings to fit")
    cal.add_argument("--out", required=True, help="output folder")
    cal.add_argument("--bench", help="the starting point and everything not fitted (TOML); "
                     "default: the built-in bench")
    cal.add_argument("--free", action="append", metavar="NAME[=LO:HI]",
                     help="a parameter to fit, with optional bounds, units allowed, e.g. "
                     "\"friction.static_force_pos=50 N:300 N\" (repeat; default: mass, "
                     "viscous term, static and Coulomb forces, Stribeck constant, dead volumes)")
    cal.add_argument("--sensors", choices=("bench", "ideal"), default="bench",
                     help="the chain the recordings went through (default bench)")
    cal.add_argument("--validate", nargs="+", metavar="RECORDING",
                     help="held-out recordings: scored with the fitted bench, never fitted")
    cal.add_argument("--overwrite", action="store_true", help=_OVERWRITE)
    cal.add_argument("--report", action="store_true",
                     help="also write report.html: each recording against the model, the "
                     "intervals, the correlations (the report extra: plotly)")
    cal.set_defaults(func=_cmd_calibrate)
    w = sub.add_parser("warmup", help="compile the kernels of the shipped scenarios ahead of "
                       "time (for images and clusters)")
    w.add_argument("scenarios", nargs="*", help="only these scenarios (default: all shipped)")
    w.add_argument("--generic", action="store_true",
                   help="also the generic path's per-sample kernels")
    w.add_argument("--faults", action="store_true",
                   help="also the closed loop with the faults' and the guard's hooks (compiled "
                   "apart: a run without either does without them)")
    w.add_argument("--show", action="store_true",
                   help="print the generated modules each scenario runs, with their files "
                   "(to read a traceback or set a breakpoint under NUMBA_DISABLE_JIT=1)")
    w.set_defaults(func=_cmd_warmup)
    fmu = sub.add_parser("export-fmu", help="a scenario's drive or controller as an FMI 2.0 "
                         "or 3.0 co-simulation FMU (needs the fmi extra)")
    fmu.add_argument("--bench", help=_BENCH)
    fmu.add_argument("kind", choices=("drive", "controller", "closed-loop"))
    fmu.add_argument("scenario", help="a scenario file, or a built-in name")
    fmu.add_argument("--out", required=True, help="the FMU file (NAME.fmu)")
    _export_options(fmu, "the drive's measurement chain: the scenario's (default), ideal, "
                    "or the bench's", "supply.supply_pressure=\"6 bar\"", "an existing FMU file")
    fmu.add_argument("--fmi", choices=("2", "3"), default="2",
                     help="FMI version: 2 (pythonfmu, default) or 3 (pythonfmu3)")
    fmu.add_argument("--binary", action="store_true",
                     help="the controller compiled from C with the system compiler, no "
                     "Python inside")
    fmu.set_defaults(func=_cmd_export_fmu)
    xc = sub.add_parser("export-c", help="a scenario's controller as portable C99 (a .c and "
                        "a .h, with a README)")
    xc.add_argument("--bench", help=_BENCH)
    xc.add_argument("scenario", help="a scenario file, or a built-in name")
    xc.add_argument("--out", required=True, help="the folder to write")
    _export_options(xc, "the chain the controller is fed by: the scenario's (default), "
                    "ideal (it then reads the acceleration) or the bench's (it estimates it)",
                    "controller.k_p=200", "an existing folder")
    xc.set_defaults(func=_cmd_export_c)
    b = sub.add_parser("bench", help="print (or write) a bench parameter file, validated")
    b.add_argument("--bench", help="bench file to validate and normalise; default: built-in")
    b.add_argument("--out", help="write to this file instead of printing")
    b.add_argument("--overwrite", action="store_true", help="replace the --out file")
    b.set_defaults(func=_cmd_bench)
    for name, command in sub.choices.items():
        command.formatter_class = argparse.RawDescriptionHelpFormatter
        command.epilog = _epilog(name)
    return parser


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the program is, so that it unwinds as Ctrl-C does."""


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    import logging

    log = logging.getLogger("pneumadrive")
    if not log.handlers:  # the library's notes (a first compilation) go to stderr
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("pneumadrive: %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)
    if argv is None:  # the program itself: SIGTERM unwinds like Ctrl-C (nothing half written)
        import signal

        def _terminated(signum, frame):
            raise _Terminated

        try:
            signal.signal(signal.SIGTERM, _terminated)
        except (ValueError, OSError):  # not the main thread, or no such signal here
            pass
    try:
        args = build_parser().parse_args(argv)
        status = args.func(args)
        if argv is None:  # the program itself, about to exit (not a call from Python)
            # the interpreter's last garbage collection walks numba's whole object graph
            # (0.15 s at exit); every file is closed by now, so leave those objects be
            import gc

            gc.freeze()
        return status
    except (ParameterError, SimulationError) as exc:
        print(f"pneumadrive: error: {exc}", file=sys.stderr)
        return 2
    except _Terminated:
        # cleaned up; now end as a process killed by SIGTERM ends (status -15 / 143)
        import os
        import signal

        print("pneumadrive: terminated", file=sys.stderr, flush=True)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        os.kill(os.getpid(), signal.SIGTERM)
        return 143
    except KeyboardInterrupt:
        print("pneumadrive: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (| head): not an error of ours
        import os

        try:
            sys.stdout = open(os.devnull, "w")  # the interpreter's last flush must not fail
        except OSError:
            pass
        return 0
    except OSError as exc:  # the disk, a permission, a file that vanished: one line
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        print(f"pneumadrive: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        if "pip install" not in str(exc):
            return _internal_error()
        print(f"pneumadrive: error: {exc}", file=sys.stderr)  # an optional extra missing
        return 2
    except Exception as exc:
        if _interrupted(exc):  # raised while unwinding from Ctrl-C: the interrupt it is
            print("pneumadrive: interrupted", file=sys.stderr)
            return 130
        return _internal_error()


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` came while an interrupt (Ctrl-C, SIGTERM) was being handled."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__context__ or exc.__cause__
    return False


def _internal_error() -> int:
    """A bug: one line asking for a report, then the traceback."""
    import traceback

    from pneumadrive._version import __version__

    print(f"pneumadrive: internal error (a bug in pneumadrive {__version__}): please report "
          "it with the traceback below", file=sys.stderr)
    traceback.print_exc()
    return 1


if __name__ == "__main__":
    sys.exit(main())
