"""Throughput of a campaign: N runs of paper-fig10 with the bench chain (40 s each,
different noise seeds), with 1 and 2 local workers in the same benchmark run, and the
per-run time outside the compiled loop.

Run: python benchmarks/bench_campaign.py [--runs 1000]
"""

from __future__ import annotations

import argparse
import resource
import time

import pneumadrive as pn
from pneumadrive.experiments.campaign import sweep


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=200)
    args = ap.parse_args()
    scn = pn.load_scenario("paper-fig10")
    sweep(scn, seeds=4, workers=1)  # load the kernels in this process
    walls = {}
    import os

    def rss_mb() -> float:
        with open(f"/proc/{os.getpid()}/status") as handle:
            return next(int(line.split()[1]) for line in handle if line.startswith("VmRSS")) / 1024

    for workers in (1, 2):
        before = rss_mb()
        t0 = time.perf_counter()
        table = sweep(scn, seeds=args.runs, workers=workers)
        walls[workers] = time.perf_counter() - t0
        assert (table["status"] == "ok").all()
        print(f"{args.runs} runs, {workers} worker(s): {walls[workers]:.2f} s wall, "
              f"{1e3 * walls[workers] / args.runs:.1f} ms a run, "
              f"{args.runs * scn.trajectory.end / walls[workers]:.0f}x real time in aggregate; "
              f"resident memory {before:.0f} -> {rss_mb():.0f} MB")
    print(f"speed-up 1 -> 2 workers: {walls[1] / walls[2]:.2f}x")
    # where a run's time goes, in this process: the same runs, one worker, with the
    # compiled loop's calls timed apart (the rest is the per-run overhead)
    overhead(scn, runs=min(args.runs, 100))
    print(f"peak memory: this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"
          f" MB, the largest worker {resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MB")


def overhead(scn, runs: int) -> None:
    """Median per-run time of a campaign's runs in one process, the compiled loop's
    share, and where the rest goes (noise draws, reference, metrics)."""
    import json
    import statistics
    import sys

    from pneumadrive.experiments.campaign.runner import Task, run_chunk

    simulate_module = sys.modules["pneumadrive.engine.simulate"]
    metrics_module = sys.modules["pneumadrive.results.metrics"]
    timed = {"kernel": [], "noise": [], "reference": [], "metrics": []}

    def timer(key, fn):
        def wrapped(*a, **k):
            t0 = time.perf_counter()
            out = fn(*a, **k)
            timed[key].append(time.perf_counter() - t0)
            return out
        return wrapped

    class Timed:
        def __init__(self, module):
            self.module = module
            self.run_closed_loop = timer("kernel", module.run_closed_loop)

        def __getattr__(self, name):
            return getattr(self.module, name)

    loop_module = simulate_module.loop_module
    saved = (simulate_module.loop_module, simulate_module.noise_table,
             metrics_module.compute_metrics)
    simulate_module.loop_module = lambda *a, **k: Timed(loop_module(*a, **k))
    simulate_module.noise_table = timer("noise", simulate_module.noise_table)
    from pneumadrive.experiments.campaign import runner

    runner_metrics = timer("metrics", metrics_module.compute_metrics)
    reference = simulate_module._reference
    simulate_module._reference = timer("reference", reference)
    data = json.dumps(scn.to_dict())
    walls = []
    try:
        metrics_module.compute_metrics = runner_metrics
        for rep in range(3):
            for v in timed.values():
                v.clear()
            tasks = [Task(i, 10_000 + rep * runs + i, ()) for i in range(runs)]
            t0 = time.perf_counter()
            run_chunk(data, tasks)
            walls.append((time.perf_counter() - t0) / runs)
            med = {k: statistics.median(v) for k, v in timed.items()}
            print(f"  pass {rep}: {1e3 * walls[-1]:.2f} ms a run, compiled loop "
                  f"{1e3 * med['kernel']:.2f} ms, outside it {1e3 * (walls[-1] - med['kernel']):.2f}"
                  f" ms (noise draws {1e3 * med['noise']:.2f}, reference "
                  f"{1e3 * med['reference']:.2f}, metrics {1e3 * med['metrics']:.2f}, the rest "
                  f"{1e3 * (walls[-1] - sum(med.values())):.2f})")
    finally:
        (simulate_module.loop_module, simulate_module.noise_table,
         metrics_module.compute_metrics) = saved
        simulate_module._reference = reference


if __name__ == "__main__":
    main()
