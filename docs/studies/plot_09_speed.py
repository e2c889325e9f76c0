"""
The loop's speed
================

The real-time factor (simulated time over wall-clock time) of 40 s at Ts = 1 ms on the
machine that built this page: the open loop, a whole experiment of paper-fig10 (bench
chain; ``run_scenario``: the control model identified, the compiled closed loop at one
and two Runge-Kutta steps a sample, the metrics), and the generic path, which
calls a controller written in Python at every sample. Each is the median of five warm
runs, after one that compiles; all are measured in this one process, alternating, and
given also as a ratio to the open loop, which holds better between machines and hours
than the factors themselves.

Run: python docs/studies/plot_09_speed.py [--runs 5]
"""

import argparse
import time

import matplotlib.pyplot as plt
import numpy as np

import pneumadrive as pn

DURATION = 40.0


class PythonLinearising:
    """The built-in Eq. 19 law called from Python at every sample: the generic path."""

    def __init__(self, law):
        self.law = law

    def reset(self, m, r):
        self.law.reset(m, r)

    def step(self, t, m, r):
        return self.law.step(t, m, r)


def cases():
    bench = pn.default_bench()
    scn = pn.load_scenario("paper-fig10")
    n = int(DURATION / 1e-3)
    t = np.arange(n) * 1e-3
    u = np.sin(2 * np.pi * 0.5 * t)
    commands = np.column_stack([u, -u])
    initial = pn.InitialState(pressure_p=4.5e5, pressure_n=4.8e5)
    law = pn.FeedbackLinearising(bench, pn.identify(bench))
    return {
        "open loop, Ts/2": lambda: pn.simulate(bench, commands, initial=initial),
        "paper-fig10 run_scenario, Ts": lambda: pn.run_scenario(scn),
        "paper-fig10 run_scenario, Ts/2": lambda: pn.run_scenario(
            scn.replace(**{"simulation.substeps": 2})),
        "generic path (Python law), Ts": lambda: pn.simulate(
            bench, PythonLinearising(law), trajectory=scn.trajectory, substeps=1),
    }


def main() -> dict:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()
    runs = cases()
    for f in runs.values():  # compile (or load the cache) first
        f()
    times = {name: [] for name in runs}
    for _ in range(args.runs):
        for name, f in runs.items():
            t0 = time.perf_counter()
            f()
            times[name].append(time.perf_counter() - t0)
    median = {name: float(np.median(v)) for name, v in times.items()}
    base = median["open loop, Ts/2"]
    print(f"{'run':34s} {'median [s]':>10s} {'real-time factor':>17s} {'vs open loop':>13s}")
    for name, m in median.items():
        print(f"{name:34s} {m:10.4f} {DURATION / m:16.0f}x {base / m:12.2f}")
    fig, ax = plt.subplots(figsize=(8, 3.2), layout="constrained")
    names = list(median)
    ax.barh(names, [DURATION / median[n] for n in names], color="C0")
    ax.set_xscale("log")
    ax.invert_yaxis()
    ax.set(xlabel="real-time factor (log scale)",
           title=f"40 s at Ts = 1 ms, median of {args.runs} warm runs")
    plt.show()
    return median


if __name__ == "__main__":
    main()
