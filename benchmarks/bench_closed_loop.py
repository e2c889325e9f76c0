"""Speed of the closed-loop experiments (the paper's control chain).

The 40 s paper-fig10 (and paper-fig9) experiment, built-in laws inside the compiled
loop, median of 5 warm runs, as a real-time factor, at the integration steps the
open-loop accuracy check validated (Ts/2 by default; Ts/1 also meets the bound), and
the generic Python path for comparison (median of 3).

Run: python benchmarks/bench_closed_loop.py
"""

from __future__ import annotations

import statistics
import time

import pneumadrive as pd
from pneumadrive.scenario import build_controller


def median_time(fn, runs):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    print(f"{'scenario':<12} {'path':<9} {'substeps':>8} {'wall [ms]':>10} {'x real time':>12}")
    for name in ("paper-fig10", "paper-fig9"):
        scn = pd.load_scenario(name)
        model, _ = pd.identify(scn.bench)
        ctrl = build_controller(scn, model)
        p_p, p_n, _ = pd.rest_pressures(scn.bench)
        initial = pd.InitialState(pressure_p=p_p, pressure_n=p_n)
        for substeps, compiled, runs in ((2, True, 5), (1, True, 5), (2, False, 3)):
            def run():
                return pd.simulate(scn.bench, ctrl, trajectory=scn.trajectory, substeps=substeps,
                                   initial=initial, compiled=compiled)
            run()  # compile or load the cache
            wall = median_time(run, runs)
            path = "compiled" if compiled else "generic"
            print(f"{name:<12} {path:<9} {substeps:>8} {1e3 * wall:>10.1f} "
                  f"{scn.trajectory.end / wall:>12.0f}")
    # the whole experiment as the CLI runs it: identification, rest pressures, metrics
    scn = pd.load_scenario("paper-fig10")
    pd.run_scenario(scn)
    wall = median_time(lambda: pd.run_scenario(scn), 5)
    print(f"\nrun_scenario('paper-fig10') end to end (identify + simulate + metrics): "
          f"{1e3 * wall:.0f} ms, {scn.trajectory.end / wall:.0f}x real time")


if __name__ == "__main__":
    main()
