"""Calibration's wall clock (issue 24): nine parameters from two 40 s drive recordings
(paper-fig9 and calibration-moves, made through the bench chain on a drive that differs
from the built-in bench), fitted from the built-in bench; the median of N runs in this
process, the kernels compiled by a first run that is not counted.

Run: python benchmarks/bench_calibrate.py [--runs 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "docs" / "studies"))

import pneumadrive as pn  # noqa: E402
from plot_08_calibration import drives, recording  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args(argv)
    true = drives()["same physics"]
    recs = [recording("paper-fig9", true), recording("calibration-moves", true)]
    pn.calibrate(recs, progress=False, figures=False)          # compiles
    walls = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        cal = pn.calibrate(recs, progress=False, figures=False)
        walls.append(time.perf_counter() - t0)
    print(f"calibrate, 9 parameters, two 40 s recordings: median {statistics.median(walls):.1f} s "
          f"over {args.runs} runs ({', '.join(f'{w:.1f}' for w in walls)} s); "
          f"{len(cal.estimates)} estimates, converged {cal.converged}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
