"""A campaign on a Dask LocalCluster against the local pool: N runs of paper-fig10 with
the bench chain, both of the same worker count, alternating in fresh processes (each
pays its own start: the pool's fork, the cluster's start and its workers' first run),
several pairs, the median ratio. Also checks that the Dask leg printed no error (a
worker's heartbeat traceback was seen once).

Run: python benchmarks/bench_dask.py [--runs 1000] [--pairs 3] [--workers 2]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def one(runs: int, workers: int, dask: bool, folder: Path) -> tuple[float, str]:
    cmd = [sys.executable, "-m", "pneumadrive", "sweep", "paper-fig10", "--seeds", str(runs),
           "--out", str(folder)]
    cmd += ["--scheduler", f"local:{workers}"] if dask else ["--workers", str(workers)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stderr[-2000:]}")
    noise = "\n".join(line for line in proc.stderr.splitlines()
                      if "ERROR" in line or "Traceback" in line)
    return wall, noise


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=1000)
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp())
    one(8, args.workers, False, root / "warm")  # the kernel cache, once
    ratios, pool, dask = [], [], []
    for i in range(args.pairs):
        a, _ = one(args.runs, args.workers, False, root / f"pool-{i}")
        b, noise = one(args.runs, args.workers, True, root / f"dask-{i}")
        same = (root / f"pool-{i}" / "runs.csv").read_bytes() == \
            (root / f"dask-{i}" / "runs.csv").read_bytes()
        pool.append(a), dask.append(b), ratios.append(b / a)
        print(f"pair {i + 1}: local pool {a:.2f} s, Dask local:{args.workers} {b:.2f} s, "
              f"ratio {b / a:.3f}; tables equal: {same}; errors printed: "
              f"{'none' if not noise else noise}")
    print(f"{args.runs} runs of paper-fig10, {args.workers} workers, {args.pairs} pairs: "
          f"median local pool {statistics.median(pool):.2f} s, Dask "
          f"{statistics.median(dask):.2f} s, median ratio {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
