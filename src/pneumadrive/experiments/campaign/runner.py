"""Running a campaign: the runs of a design, on local cores or a Dask cluster, stored as
they finish, summarised at the end.

A run is the scenario with one design point's changes and one noise seed; it gives one
row: ``run`` (its id), ``seed``, the swept parameters (SI values), ``status`` (``ok`` or
the run's one-line error: a failed run is recorded, it never stops the campaign) and
every metric of ``metrics.json`` under its name (a list, such as ``slip_events``, as its
length). Rows depend only on the scenario, the design and the seeds, never on how many
workers ran them.

Workers run chunks of runs and send back only rows. Each keeps its compiled kernels and,
per bench, the identified control model and the rest pressures (both pure functions of
the bench), so a run costs little more than its kernel.
"""

from __future__ import annotations

import json
import math
import re
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from pneumadrive.errors import ArgumentTypeError, ParameterError, SimulationError
from pneumadrive.experiments.campaign.design import (Distribution, Values, design_points, parse_spec,
                                                    si_value, too_many)
from pneumadrive.experiments.campaign.store import Store, read_runs, write_atomic


@dataclass(frozen=True)
class Task:
    run: int
    seed: int | None
    changes: tuple[tuple[str, object], ...]


# --- in a worker ----------------------------------------------------------------------

_SCENARIOS: dict[str, object] = {}


def _scenario(data_json: str):
    scn = _SCENARIOS.get(data_json)
    if scn is None:
        from pneumadrive.experiments.scenario import Scenario

        data = json.loads(data_json)
        base = data.pop("_base", None)
        scn = Scenario.from_dict(data, base=Path(base) if base else None)
        _SCENARIOS.clear()
        _SCENARIOS[data_json] = scn
    return scn


@lru_cache(maxsize=32)
def _identified(bench, u_step: float, pressures: int, allow_poor_fit: bool):
    from pneumadrive.control.model import identify

    return identify(bench, u_step=u_step, n_p=pressures, allow_poor_fit=allow_poor_fit)[0]


@lru_cache(maxsize=32)
def _rest(bench):
    from pneumadrive.plant.equilibrium import rest_pressures

    return rest_pressures(bench)[:2]


def _run(scn, series: Path | None = None):
    """:func:`pneumadrive.experiments.scenario.run_scenario`, with the model and the rest pressures
    of the bench cached (the same numbers, to the bit); the time series saved to
    ``series`` (a .npz file) if given."""
    import dataclasses

    from pneumadrive.results.metrics import compute_metrics
    from pneumadrive.engine.simulate import simulate

    model = _identified(scn.bench, scn.identification.u_step, scn.identification.pressures,
                        scn.identification.allow_poor_fit)
    initial = scn.initial
    if initial.pressure_p is None or initial.pressure_n is None:
        p_p, p_n = _rest(scn.bench)
        initial = dataclasses.replace(
            initial, pressure_p=p_p if initial.pressure_p is None else initial.pressure_p,
            pressure_n=p_n if initial.pressure_n is None else initial.pressure_n)
    controller = scn.controller.build(scn.bench, model, scn.sample_time)
    result = simulate(scn.bench, controller, trajectory=scn.trajectory,
                      sample_time=scn.sample_time, substeps=scn.substeps, initial=initial,
                      sensors=scn.sensors, faults=scn.faults, guard=scn.guard)
    if series is not None:
        import numpy as np

        def save(path: Path) -> None:
            with path.open("wb") as handle:  # a handle: numpy would add .npz to the name
                np.savez_compressed(
                    handle, t=result.t, **result.signals,
                    events_t=np.array([e.t for e in result.events], dtype=float),
                    events_kind=np.array([e.kind for e in result.events], dtype=str))

        write_atomic(series, save)
    return compute_metrics(result, scn.metrics)


def flat_metrics(metrics: dict) -> dict:
    """The scalar metrics of a run (a list as its length; nested tables left out)."""
    out = {}
    for key, value in metrics.items():
        if key == "guard_trip":  # the guard's trip: a column each, its reason as text
            out["guard_tripped"] = value is not None
            for name, item in (value or {}).items():
                out[f"guard_{name}"] = item
        elif isinstance(value, list):
            if key != "static_phases":
                out[key] = len(value)
        elif isinstance(value, (int, float)) or value is None:
            out[key] = value
    return out


def _die_with_parent(parent: int) -> None:
    """A local worker's initializer: the kernel kills it when its parent dies, even by
    kill -9 (Linux's PR_SET_PDEATHSIG; elsewhere the pool's own shutdown only)."""
    import os
    import signal

    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)


def _run_chunk_in_worker(data_json: str, tasks: list[Task],
                         series_dir: str | None = None) -> list[dict]:
    """run_chunk in a worker process: one of as many as there are cores, so that its runs
    draw their noise in one thread (sensors.noise_table would use a thread a core)."""
    from pneumadrive.sensing.sensors import draw_noise_in_one_thread

    draw_noise_in_one_thread()
    return run_chunk(data_json, tasks, series_dir)


def run_chunk(data_json: str, tasks: list[Task], series_dir: str | None = None) -> list[dict]:
    """Run tasks on the scenario (as JSON): their rows (and, with ``series_dir``, each
    run's time series as ``run-<id>.npz`` there)."""
    scn = _scenario(data_json)
    rows = []
    point = None  # the last design point's scenario: its seeds follow one another
    for task in tasks:
        row = {"run": task.run, "seed": task.seed}
        row.update({name: si_value(value) for name, value in task.changes})
        try:
            if point is None or point[0] != task.changes:
                point = (task.changes, scn.replace(**dict(task.changes)) if task.changes
                         else scn)
            run = point[1]
            if task.seed is not None:
                run = run.with_sensors(run.sensors.with_seed(task.seed))
            series = (Path(series_dir) / f"run-{task.run:06d}.npz") if series_dir else None
            metrics = _run(run, series)
            row["status"] = "ok"
            row.update(flat_metrics(metrics))
        except (ParameterError, SimulationError) as exc:
            row["status"] = " ".join(str(exc).split())
        except Exception as exc:  # a campaign records a run that fails, and goes on
            row["status"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
        rows.append(row)
    return rows


# --- in the parent --------------------------------------------------------------------

def _chunks(tasks: list[Task], workers: int, cap: int = 16) -> list[list[Task]]:
    """Batches of runs: about four a worker, at most ``cap`` runs each (a local worker's
    batch is cheap to hand over; a Dask task pays a round trip through the scheduler)."""
    size = max(1, min(cap, math.ceil(len(tasks) / max(1, 4 * workers))))
    return [tasks[i:i + size] for i in range(0, len(tasks), size)]


class _Progress:
    """tqdm on a terminal, plain lines otherwise (about every 10 %)."""

    def __init__(self, total: int, done: int, quiet: bool):
        self.total, self.done, self.quiet = total, done, quiet
        self.t0 = time.monotonic()
        self.start = done
        self.bar = None
        self.next_line = done
        if not quiet and sys.stderr.isatty():
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, initial=done, unit="run", file=sys.stderr)
            except ImportError:
                pass

    def update(self, n: int) -> None:
        self.done += n
        if self.quiet:
            return
        if self.bar is not None:
            self.bar.update(n)
            return
        if self.done >= self.next_line or self.done == self.total:
            rate = (self.done - self.start) / max(time.monotonic() - self.t0, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else float("nan")
            print(f"[{self.done}/{self.total}] runs, {rate:.1f} runs/s, ETA {eta:.0f} s",
                  file=sys.stderr, flush=True)
            self.next_line = self.done + max(1, self.total // 10)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _execute(data_json: str, chunks: list[list[Task]], *, workers: int,
             scheduler: "_Dask | None", series_dir: str | None = None) -> Iterable[list[dict]]:
    """Rows of each chunk as it finishes."""
    if scheduler is not None:
        yield from scheduler.run(data_json, chunks, series_dir)
        return
    if workers == 1 or len(chunks) <= 1:
        for chunk in chunks:
            yield run_chunk(data_json, chunk, series_dir)
        return
    # the first run in this process loads the compiled kernels once; forked workers
    # then start with them
    first, rest = chunks[0][:1], [chunks[0][1:]] + chunks[1:]
    yield run_chunk(data_json, first, series_dir)
    chunks = [c for c in rest if c]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # fork: the workers start with the parent's imports and compiled kernels
    context = multiprocessing.get_context("fork" if sys.platform != "win32" else "spawn")
    import os

    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                               initializer=_die_with_parent, initargs=(os.getpid(),))
    try:
        futures = [pool.submit(_run_chunk_in_worker, data_json, chunk, series_dir)
                   for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """A connection to a Dask scheduler (or a LocalCluster of our own), made before the
    campaign writes anything: an unreachable address is refused with nothing written."""

    def __init__(self, scheduler: str, timeout: float = 20.0):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError("--scheduler: needs the dask extra (pip install "
                                 "'pneumadrive[dask]')") from None
        self.cluster = None
        if scheduler.startswith("local:"):
            n = int(scheduler.split(":", 1)[1])  # check_scheduler made sure
            import dask

            # Dask's nannies start workers with MALLOC_TRIM_THRESHOLD_=65536, which also
            # fixes glibc's mmap threshold: each run's tables are then fresh pages, and a
            # run took 20 % longer than in a local pool's worker (29-31 ms against 24-26
            # ms). This cluster's workers are ours: started without it (thread caps kept)
            environ = {k: v for k, v in
                       (dask.config.get("distributed.nanny.pre-spawn-environ") or {}).items()
                       if k != "MALLOC_TRIM_THRESHOLD_"}
            with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1,
                                            processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout=timeout)
            except (OSError, TimeoutError) as exc:
                raise ParameterError(f"--scheduler {scheduler}: no Dask scheduler answered "
                                     f"within {timeout:g} s ({type(exc).__name__}); "
                                     "nothing was written") from None

    def run(self, data_json: str, chunks: list[list[Task]], series_dir: str | None):
        from distributed import as_completed

        futures = [self.client.submit(_run_chunk_in_worker, data_json, chunk, series_dir,
                                      pure=False) for chunk in chunks]
        for future in as_completed(futures):
            yield future.result()

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


_ADDRESS = re.compile(r"^(?:(?:tcp|tls|inproc|ucx|ws|wss)://)?[A-Za-z0-9._\-\[\]:]+:\d{1,5}$")


def _dask_workers(scheduler: str, default: int) -> int:
    """The workers a Dask campaign batches for: N of local:N, else ``default``."""
    if scheduler.startswith("local:"):
        return int(scheduler.split(":", 1)[1])
    return default


def check_scheduler(scheduler) -> None:
    """Refuse a ``--scheduler`` that cannot name a scheduler, before anything is written:
    ``local:N`` with N >= 1, or an address ``[tcp://]HOST:PORT``."""
    if scheduler is None:
        return
    if not isinstance(scheduler, str):
        raise ParameterError(f"--scheduler = {scheduler!r}: expected local:N or HOST:PORT")
    if scheduler.startswith("local:"):
        text = scheduler.split(":", 1)[1]
        if not (text.isdigit() and int(text) >= 1):
            raise ParameterError(f"--scheduler {scheduler}: local:N with N >= 1 workers")
        return
    if not _ADDRESS.match(scheduler):
        raise ParameterError(f"--scheduler {scheduler}: not a scheduler's address; expected "
                             "local:N or [tcp://]HOST:PORT")


@dataclass(frozen=True)
class Campaign:
    """A campaign resolved: the scenario's data, the design's points and the seeds."""

    scenario: dict
    params: dict
    design: str
    samples: int | None
    design_seed: int
    seeds: tuple[int | None, ...]
    tasks: tuple[Task, ...]

    def describe(self) -> dict:
        from pneumadrive._version import __version__

        return {"pneumadrive": __version__, "scenario": self.scenario,
                "params": {k: v if not isinstance(v, tuple) else list(v)
                           for k, v in self.params.items()},
                "design": self.design, "samples": self.samples,
                "design_seed": self.design_seed, "seeds": list(self.seeds),
                "runs": len(self.tasks)}


def _seed(value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ParameterError(f"--seeds: {value!r} is not a seed (an integer >= 0)")
    return int(value)


def plan(scenario, params: dict | None = None, *, seeds: int | Iterable[int] | None = None,
         design: str = "grid", samples: int | None = None, design_seed: int = 0) -> Campaign:
    """Resolve a campaign: the design's points times the seeds, each a run."""
    from pneumadrive.experiments.scenario import Scenario, load_scenario

    from pneumadrive.errors import expect

    expect(scenario, (Scenario, str, Path), "scenario",
           "a Scenario, a built-in scenario's name or a file")
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if params is not None and not isinstance(params, dict):
        raise ArgumentTypeError(f"params: expected a dict of dotted name -> spec, e.g. "
                                f"{{\"load.mass\": \"15 kg,17 kg\"}}, got "
                                f"{type(params).__name__}")
    params = dict(params or {})
    specs: list[Values | Distribution] = [parse_spec(k, v) for k, v in params.items()]
    points = design_points(specs, design=design, samples=samples, design_seed=design_seed)
    if seeds is None:
        seed_list: tuple[int | None, ...] = (None,)
    else:
        if scn.sensors.ideal:
            raise ParameterError("--seeds: the scenario's sensors are ideal (no noise to seed)")
        if isinstance(seeds, bool):
            raise ParameterError(f"--seeds = {seeds!r}: expected an integer >= 1 or a list")
        if isinstance(seeds, int):
            if seeds < 1:
                raise ParameterError(f"--seeds = {seeds}: must be >= 1")
            too_many(f"--seeds {seeds}", seeds)
            seed_list = tuple(scn.sensors.seed + i for i in range(seeds))
        else:
            try:
                seed_list = tuple(_seed(s) for s in seeds)
            except TypeError:
                raise ParameterError(f"--seeds = {seeds!r}: expected an integer >= 1 or a "
                                     "list of integers") from None
            if not seed_list:
                raise ParameterError("--seeds: an empty list")
    too_many("the campaign", len(points) * len(seed_list))
    # every value of every parameter checked before anything runs, each in the first
    # point's company (parameters that go together, faults.case with faults.start): a bad
    # name, unit or value stops here, not as a failed row
    first = points[0].as_dict() if points else {}
    if first:
        scn.replace(**first)
    checked = {(name, repr(value)) for name, value in first.items()}
    for point in points[1:]:
        for name, value in point.changes:
            key = (name, repr(value))
            if key not in checked:
                checked.add(key)
                scn.replace(**{**first, name: value})
    tasks = tuple(Task(i * len(seed_list) + j, seed, point.changes)
                  for i, point in enumerate(points) for j, seed in enumerate(seed_list))
    data = scn.to_dict()
    if scn.bench.base_dir is not None:
        data["_base"] = str(scn.bench.base_dir)
    return Campaign(data, params, design, samples, design_seed, seed_list, tasks)


def sweep(scenario, params: dict | None = None, *, seeds: int | Iterable[int] | None = None,
          design: str = "grid", samples: int | None = None, design_seed: int = 0,
          workers: int | None = None, scheduler: str | None = None,
          out: str | Path | None = None, resume: bool = False, keep_series: bool = False,
          quiet: bool = True):
    """Run a campaign; return its table (a pandas DataFrame, a row a run, by ``run``).

    Parameters
    ----------
    scenario : Scenario or str
        The scenario, or its name or file.
    params : dict
        Dotted parameter -> spec (see :mod:`pneumadrive.experiments.campaign.design`), e.g.
        ``{"bench.friction.stribeck_constant": "80:200:4"}``.
    seeds : int or list of int, optional
        Noise seeds per point: N (the scenario's seed and the next N - 1) or a list.
    design, samples, design_seed
        ``grid``, ``random`` or ``lhs``; the number of points of the last two; the seed
        of their draws.
    workers : int, optional
        Local processes (default: every core). ``scheduler``: a Dask scheduler's
        address, or ``local:N`` for a LocalCluster of N workers.
    out : path, optional
        The campaign's folder: its store, ``campaign.json``, ``runs.csv``,
        ``runs.parquet`` and ``summary.csv``; with ``resume``, only the runs missing
        from its store are run. ``keep_series`` also saves each run's time series as
        ``series/run-<id>.npz`` (not kept by default: a campaign's memory stays flat).
    """
    import os

    campaign = plan(scenario, params, seeds=seeds, design=design, samples=samples,
                    design_seed=design_seed)
    if workers is None:
        workers = os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError(f"--workers = {workers!r}: must be an integer >= 1")
    check_scheduler(scheduler)
    from pneumadrive.engine.simulate import memory_limit

    memory_limit()  # a bad PNEUMADRIVE_MEMORY_LIMIT stops here, not as every run failed
    folder = Path(out) if out is not None else None
    if folder is not None:
        check_folder(folder, resume)
    if keep_series and folder is None:
        raise ParameterError("--keep-series: needs --out (the series go to OUT/series/)")
    dask = _Dask(scheduler) if scheduler is not None else None  # before anything is written
    done: dict[int, dict] = {}
    store = None
    try:
        if folder is not None:
            done = _open_folder(folder, campaign, resume)
            store = Store(folder)
    except BaseException:
        if dask is not None:
            dask.close()
        raise
    series_dir = None
    if keep_series:
        series_dir = str((folder / "series").resolve())
        Path(series_dir).mkdir(parents=True, exist_ok=True)
    todo = [t for t in campaign.tasks if t.run not in done]
    rows = dict(done)
    data_json = json.dumps(campaign.scenario, sort_keys=True)
    progress = _Progress(len(campaign.tasks), len(done), quiet)
    try:
        chunks = (_chunks(todo, workers) if scheduler is None else
                  _chunks(todo, _dask_workers(scheduler, workers), cap=256))
        for chunk_rows in _execute(data_json, chunks, workers=workers,
                                   scheduler=dask, series_dir=series_dir):
            if store is not None:
                store.append(chunk_rows)
            rows.update({r["run"]: r for r in chunk_rows})
            progress.update(len(chunk_rows))
    finally:
        progress.close()
        if store is not None:
            store.close()
        if dask is not None:
            dask.close()
    table = _table([rows[t.run] for t in campaign.tasks])
    if folder is not None:
        _write_outputs(folder, table, list(campaign.params),
                       name=str(campaign.scenario.get("name", "")))
    return table


#: what a campaign's folder holds (anything else is someone else's)
CAMPAIGN_FILES = {"campaign.json", "runs.jsonl", "runs.csv", "runs.parquet", "summary.csv",
                  "figures", "series", "report.html", "reports"}


def check_folder(folder: Path, resume: bool) -> None:
    """Refuse a campaign folder before anything is written: a file, a folder of other
    files (a campaign writes campaign.json before anything else), a resume of nothing."""
    if folder.exists() and not folder.is_dir():
        raise ParameterError(f"--out {folder}: is a file, not a folder")
    meta = folder / "campaign.json"
    if resume and not meta.is_file():
        raise ParameterError(f"--resume: {folder} holds no campaign to resume")
    if folder.is_dir() and not meta.exists():
        entries = sorted(e.name for e in folder.iterdir())
        if entries:
            raise ParameterError(
                f"--out {folder}: holds files and no campaign.json ({', '.join(entries[:3])}"
                f"{' ...' if len(entries) > 3 else ''}); give a folder of its own")
    if meta.exists():
        foreign = sorted(e.name for e in folder.iterdir() if e.name not in CAMPAIGN_FILES
                         and not e.name.startswith("."))
        if foreign:
            raise ParameterError(f"--out {folder}: holds files a campaign does not write "
                                 f"({', '.join(foreign[:3])}); give a folder of its own")


def _open_folder(folder: Path, campaign: Campaign, resume: bool) -> dict[int, dict]:
    check_folder(folder, resume)
    described = campaign.describe()
    meta = folder / "campaign.json"
    if meta.exists():
        try:
            old = json.loads(meta.read_text(encoding="utf-8"))
        except (ValueError, UnicodeDecodeError, OSError):
            raise ParameterError(f"--out {folder}: its campaign.json is damaged (not a "
                                 "campaign's JSON); run the campaign in another folder") from None
        if not isinstance(old, dict):
            raise ParameterError(f"--out {folder}: its campaign.json is not a campaign's")
        same = {k: v for k, v in old.items() if k != "pneumadrive"} == {
            k: v for k, v in json.loads(json.dumps(described)).items() if k != "pneumadrive"}
        if not resume:
            raise ParameterError(f"--out {folder}: holds a campaign already; --resume to "
                                 "finish it, or another folder")
        if not same:
            raise ParameterError(f"--out {folder}: holds another campaign (its campaign.json "
                                 "differs); --resume needs the same command")
        return {run: row for run, row in read_runs(folder).items()
                if run < len(campaign.tasks)}
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(meta, lambda p: p.write_text(json.dumps(described, indent=2) + "\n",
                                              encoding="utf-8"))
    return {}


def _table(rows: list[dict]):
    try:
        import pandas as pd
    except ImportError:
        raise ParameterError("sweep: the table needs pandas (pip install "
                             "'pneumadrive[campaign]')") from None

    table = pd.DataFrame(rows)
    first = ["run", "seed"]
    rest = [c for c in table.columns if c not in first]
    return table[first + rest].reset_index(drop=True)


def _write_outputs(folder: Path, table, params: list[str], *, name: str = "") -> None:
    write_atomic(folder / "runs.csv", lambda p: table.to_csv(p, index=False))
    try:
        import pyarrow  # noqa: F401

        write_atomic(folder / "runs.parquet", lambda p: table.to_parquet(p, index=False))
    except ImportError:
        print("runs.parquet: not written (pip install 'pneumadrive[campaign]' for pyarrow)",
              file=sys.stderr)
    summary = summarise(table, params)
    write_atomic(folder / "summary.csv", lambda p: summary.to_csv(p, index=False))
    from pneumadrive.experiments.campaign.figures import plot_against, plot_histograms

    figures = folder / "figures"
    figures.mkdir(exist_ok=True)
    if (table["status"] == "ok").any():
        numeric = [p for p in params if pd_numeric(table[p])]
        for p in numeric:
            fig = plot_against(table, p, title=f"{name}: {len(table)} runs against {p}")
            write_atomic(figures / f"{p}.png", lambda path, fig=fig: fig.savefig(path, dpi=90,
                                                                                  format="png"))
        fig = plot_histograms(table, title=f"{name}: {len(table)} runs")
        write_atomic(figures / "histograms.png", lambda path: fig.savefig(path, dpi=90,
                                                                          format="png"))


def summarise(table, params: list[str]):
    """Per value of each swept parameter (or over all runs): the number of runs, the
    median and the 2.5 / 97.5 % quantiles of each metric, and the rates of runs with
    slips in static phases, slips while held and runaways."""
    import pandas as pd

    ok = table[table["status"] == "ok"]
    skip = {"run", "seed", "status", *params}
    metrics = [c for c in ok.columns if c not in skip and pd.api.types.is_numeric_dtype(ok[c])]
    groups = [(p, v, g) for p in params for v, g in ok.groupby(p, sort=True)] or [
        ("(all)", "", ok)]
    out = []
    for name, value, group in groups:
        row = {"parameter": name, "value": value, "runs": len(group),
               "failed": int((table[name] == value).sum() - len(group)) if name in table
               else int(len(table) - len(ok))}
        for m in metrics:
            col = group[m].astype(float)
            row[f"{m}_median"] = col.median()
            row[f"{m}_q2.5"] = col.quantile(0.025)
            row[f"{m}_q97.5"] = col.quantile(0.975)
        for key, rate in (("slip_events", "rate_slips"),
                          ("slip_events_after_switch", "rate_slips_after_switch"),
                          ("runaways", "rate_runaways")):
            if key in group:
                row[rate] = float((group[key] > 0).mean())
        out.append(row)
    return pd.DataFrame(out)


def pd_numeric(column) -> bool:
    import pandas as pd

    return pd.api.types.is_numeric_dtype(column)
