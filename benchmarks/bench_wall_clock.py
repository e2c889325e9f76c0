"""The user's wall clock (issue 14): what a user waits for, in fresh processes.

Each figure is the median of N fresh processes (default 5), measured with the wall
clock and the child's own peak resident memory (``os.wait4``):

- ``python -c "import pneumadrive"``;
- warm ``pneumadrive run paper-fig10 --out DIR`` (time series, metrics and figure);
- the same on an empty kernel cache (a fresh ``XDG_CACHE_HOME``), the first run;
- 400 s and 4000 s of paper-fig10 (a scenario file repeating its moves every 40 s), warm,
  with their linearity: the wall time a simulated second adds from 40 to 400 s and from
  400 to 4000 s (equal if the cost is linear, a fixed start-up cost apart);
- the 40 s kernel at the scenario's step with the bench chain, in process, median of 5.

Python's bytecode is kept (``PYTHONDONTWRITEBYTECODE`` unset), as in an installation.

``--baseline REV`` measures the same in a git worktree of revision REV of this
repository (its ``src`` first on ``PYTHONPATH``, its own kernel cache), in the same run,
and prints the ratio of each figure.

Run: python benchmarks/bench_wall_clock.py [--runs N] [--baseline REV] [--quick]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

LONG = """name = "paper-fig10-{seconds}s"
title = "paper-fig10's moves repeated every 40 s for {seconds} s"
bench = "default"

[controller]
law = "switching"
k_y = 96000.0
k_v = 6800.0
k_a = 150.0
k_p = 300.0
k_n = 300.0
eps1 = "0.3 mm"
eps2 = "3 mm/s"

[simulation]
sample_time = "1 ms"
substeps = 1

[sensors]
chain = "bench"
seed = 0

[metrics]
settling_time = "0.5 s"

[trajectory]
start = "0 mm"
end = "{seconds} s"
max_speed = "0.5 m/s"
"""


def long_scenario(folder: Path, seconds: int) -> Path:
    text = LONG.format(seconds=seconds)
    sign = 1
    for period in range(seconds // 40):
        for start in (1, 12, 24):  # the moves' times; the targets alternate +-125 mm
            text += (f'\n[[trajectory.moves]]\nstart = "{40 * period + start} s"\n'
                     f'duration = "2 s"\nto = "{125 * sign} mm"\n')
            sign = -sign
    path = folder / f"paper-fig10-{seconds}s.toml"
    path.write_text(text)
    return path


def timed(cmd: list[str], env: dict) -> tuple[float, float]:
    """(wall [s], peak resident memory [MB]) of one fresh process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    proc.stderr.close()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {err.strip()[-400:]}")
    return wall, usage.ru_maxrss / 1024.0


def median(cmd, env, runs, before=None) -> tuple[float, float]:
    """``cmd`` a list, or a function giving each process its list (its own --out folder:
    an output folder holding a run is refused)."""
    walls, peaks = [], []
    for _ in range(runs):
        if before is not None:
            before()
        w, m = timed(cmd() if callable(cmd) else cmd, env)
        walls.append(w)
        peaks.append(m)
    return statistics.median(walls), statistics.median(peaks)


KERNEL = """
import statistics, time
import pneumadrive as pn
try:
    from pneumadrive.experiments.scenario import build_controller
except ImportError:  # a revision before the package was grouped
    from pneumadrive.scenario import build_controller
from pneumadrive.sensing.sensors import SensorChain
scn = pn.load_scenario("paper-fig10")
model, _ = pn.identify(scn.bench)
ctrl = build_controller(scn, model)
p_p, p_n, _ = pn.rest_pressures(scn.bench)
ini = pn.InitialState(pressure_p=p_p, pressure_n=p_n)
run = lambda: pn.simulate(scn.bench, ctrl, trajectory=scn.trajectory, substeps=1,
                          initial=ini, sensors=SensorChain())
run()
walls = []
for _ in range(5):
    t0 = time.perf_counter(); run(); walls.append(time.perf_counter() - t0)
print(scn.trajectory.end / statistics.median(walls))
"""


class Tree:
    """One checkout to measure: its Python path and its own kernel cache."""

    def __init__(self, label: str, src: Path, work: Path):
        self.label = label
        self.cache = work / f"cache-{label}"
        self.env = dict(os.environ, PYTHONPATH=str(src), XDG_CACHE_HOME=str(self.cache))
        self.env.pop("NUMBA_CACHE_DIR", None)
        # a user's installation keeps Python's bytecode (pip compiles it on install); a
        # machine that sets PYTHONDONTWRITEBYTECODE would recompile every module each run
        self.env.pop("PYTHONDONTWRITEBYTECODE", None)
        self.cli = [sys.executable, "-c", "import sys; from pneumadrive.cli import main; "
                    "sys.exit(main())"]

    def empty_cache(self) -> None:
        shutil.rmtree(self.cache, ignore_errors=True)


def measure(tree: Tree, work: Path, runs: int, long_runs: int) -> dict[str, tuple]:
    out = work / f"out-{tree.label}"
    count = iter(range(10**6))

    def fresh() -> str:
        shutil.rmtree(out, ignore_errors=True)  # the last run's files (a GB for 4000 s)
        return str(out / f"run-{next(count)}")

    def run_cmd() -> list[str]:
        return tree.cli + ["run", "paper-fig10", "--out", fresh()]
    fig = {}
    print(f"[{tree.label}] first run on an empty cache ...", file=sys.stderr, flush=True)
    fig["first run, empty cache [s]"] = median(run_cmd, tree.env, runs, tree.empty_cache)
    timed(run_cmd(), tree.env)  # make sure every kernel is cached
    print(f"[{tree.label}] import, warm run ...", file=sys.stderr, flush=True)
    fig["import pneumadrive [s]"] = median([sys.executable, "-c", "import pneumadrive"],
                                           tree.env, runs)
    fig["warm run paper-fig10 [s]"] = median(run_cmd, tree.env, runs)
    for seconds in (400, 4000):
        print(f"[{tree.label}] {seconds} s run ...", file=sys.stderr, flush=True)
        path = long_scenario(work, seconds)
        fig[f"{seconds} s run [s]"] = median(
            lambda path=path: tree.cli + ["run", str(path), "--out", fresh()], tree.env,
            long_runs)
    print(f"[{tree.label}] kernel ...", file=sys.stderr, flush=True)
    rt = subprocess.run([sys.executable, "-c", KERNEL], env=tree.env, check=True,
                        capture_output=True, text=True).stdout.split()[-1]
    fig["kernel 40 s, bench chain [x real time]"] = (float(rt), float("nan"))
    return fig


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="fresh processes per figure (default 5)")
    ap.add_argument("--baseline", help="a git revision to measure in the same run")
    ap.add_argument("--quick", action="store_true", help="one process per figure")
    args = ap.parse_args()
    runs = 1 if args.quick else args.runs
    long_runs = 1 if args.quick else min(runs, 3)
    work = Path(tempfile.mkdtemp(prefix="pneumadrive-wall-"))
    trees = [Tree("this", ROOT / "src", work)]
    if args.baseline:
        wt = work / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        args.baseline], check=True, capture_output=True)
        trees.append(Tree("baseline", wt / "src", work))
    try:
        results = {t.label: measure(t, work, runs, long_runs) for t in trees}
    finally:
        if args.baseline:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                            str(work / "baseline")], capture_output=True)
        shutil.rmtree(work, ignore_errors=True)
    this = results["this"]
    base = results.get("baseline")
    print(f"median of {runs} fresh processes ({long_runs} for the long runs); "
          f"peak = the process's peak resident memory")
    head = f"{'figure':<40} {'this':>9} {'peak MB':>8}"
    if base:
        head += f" {'baseline':>9} {'peak MB':>8} {'ratio':>6}"
    print(head)
    for key, (wall, peak) in this.items():
        line = f"{key:<40} {wall:>9.3f} {peak:>8.0f}"
        if base:
            bw, bp = base[key]
            line += f" {bw:>9.3f} {bp:>8.0f} {bw / wall if 'real time' not in key else wall / bw:>6.2f}"
        print(line)
    w40 = this["warm run paper-fig10 [s]"][0]
    w400, w4000 = this["400 s run [s]"][0], this["4000 s run [s]"][0]
    near, far = (w400 - w40) / 360.0, (w4000 - w400) / 3600.0
    print(f"linearity: a simulated second adds {1e3 * near:.2f} ms from 40 to 400 s, "
          f"{1e3 * far:.2f} ms from 400 to 4000 s (ratio {far / near:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
