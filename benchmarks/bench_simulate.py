"""Speed of the open-loop simulator (issue: the drive's physical model).

Prints a table:
- a 40 s run at Ts = 1 ms with the full model, median of 5 warm runs, as a real-time
  factor, for several integration steps (with their error against the reference);
- the same model in a straightforward SciPy ``solve_ivp`` loop restarted every sample
  (tests/reference.py), in the same process, and the ratio;
- the first run in a fresh process with a warm numba cache, import included.

Run: python benchmarks/bench_simulate.py [--quick]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import pneumadrive as pn  # noqa: E402
from _timing import median_time  # noqa: E402
from reference import ReferenceDrive  # noqa: E402

TS = 1e-3


def case(bench, seconds):
    c = bench.cylinder
    p_p = 4.5e5
    p_n = (p_p * c.area_p - bench.external_force) / c.area_n
    t = np.arange(int(round(seconds / TS))) * TS
    u = np.sin(2 * np.pi * 0.5 * t)
    return np.column_stack([u, -u]), p_p, p_n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="shorter SciPy baseline")
    args = ap.parse_args()
    bench = pn.default_bench()
    commands, p_p, p_n = case(bench, 40.0)
    ini = pn.InitialState(pressure_p=p_p, pressure_n=p_n)
    # accuracy of each step on the first 5 s, against the tight reference
    ref5, _ = ReferenceDrive(bench, p_p, p_n).run(commands[:5000], TS, rtol=1e-11)

    print("pneumadrive open loop, 40 s at Ts = 1 ms, full model (median of 5 warm runs)")
    print(f"{'substeps':>8} {'h [ms]':>7} {'wall [ms]':>10} {'x real time':>12} "
          f"{'max|dy| [m]':>12} {'max|dp| [Pa]':>13}")
    rows = {}
    for n in (1, 2, 4):
        pn.simulate(bench, commands[:10], initial=ini, substeps=n)  # compile / load cache
        wall = median_time(lambda: pn.simulate(bench, commands, initial=ini, substeps=n), 5)
        r = pn.simulate(bench, commands[:5000], initial=ini, substeps=n)
        ey = np.max(np.abs(r["y"] - ref5[:, 0]))
        ep = max(np.max(np.abs(r["p_P"] - ref5[:, 2])), np.max(np.abs(r["p_N"] - ref5[:, 3])))
        rows[n] = wall
        mark = " (default)" if n == pn.simulate.__kwdefaults__["substeps"] else ""
        print(f"{n:>8} {1e3 * TS / n:>7.3f} {1e3 * wall:>10.1f} {40.0 / wall:>12.0f} "
              f"{ey:>12.2e} {ep:>13.2e}{mark}")

    seconds = 2.0 if args.quick else 4.0
    base_cmds = commands[: int(seconds / TS)]
    print(f"\nSciPy solve_ivp loop restarted every sample, same model, {seconds:g} s simulated "
          "(median of 3):")
    print(f"{'rtol':>8} {'wall [s]':>9} {'x real time':>12} {'pneumadrive default is faster by':>34}")
    default_rate = 40.0 / rows[2]
    for rtol in (1e-6, 1e-9):
        ref = ReferenceDrive(bench, p_p, p_n)
        wall = median_time(lambda: ref.run(base_cmds, TS, rtol=rtol), 3)
        rate = seconds / wall
        print(f"{rtol:>8.0e} {wall:>9.2f} {rate:>12.2f} {default_rate / rate:>33.0f}x")

    code = ("import numpy as np, pneumadrive as pn; b = pn.default_bench(); "
            "t = np.arange(40000) * 1e-3; u = np.sin(np.pi * t); "
            "pn.simulate(b, np.column_stack([u, -u]), "
            "initial=pn.InitialState(pressure_p=4.5e5, pressure_n=4.8e5))")
    subprocess.run([sys.executable, "-c", code], check=True)  # make sure the cache is warm
    walls = []
    for _ in range(3):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        walls.append(time.perf_counter() - t0)
    print(f"\nfirst run in a fresh process (warm numba cache, import included, 40 s run): "
          f"median {statistics.median(walls):.2f} s of 3")


if __name__ == "__main__":
    main()
