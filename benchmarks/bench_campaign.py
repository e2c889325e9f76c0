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
from pneumadrive.campaign import sweep
from pneumadrive.campaign.runner import _identified, _rest
from pneumadrive.scenario import build_controller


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
    # where a run's time goes, in this process: the compiled loop alone
    model = _identified(scn.bench, scn.identification.u_step, scn.identification.pressures)
    p_p, p_n = _rest(scn.bench)
    ctrl = build_controller(scn, model)
    init = pn.InitialState(pressure_p=p_p, pressure_n=p_n)
    t0 = time.perf_counter()
    for seed in range(20):
        pn.simulate(scn.bench, ctrl, trajectory=scn.trajectory, substeps=scn.substeps,
                    initial=init, sensors=scn.sensors.with_seed(seed))
    sim = (time.perf_counter() - t0) / 20
    print(f"simulate alone {1e3 * sim:.1f} ms a run: outside it {1e3 * (walls[1] / args.runs - sim):.1f}"
          " ms a run (metrics, scenario changes, the table)")
    print(f"peak memory: this process {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f}"
          f" MB, the largest worker {resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
