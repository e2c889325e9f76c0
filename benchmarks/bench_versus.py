"""The closed loop's speed against an earlier commit, measured in the same run.

Times the 40 s paper-fig10 experiment with the bench's measurement chain at the
scenario's step (median of 7 warm runs of ``simulate`` in each process), alternately for
this checkout and for ``--base`` (a git revision, exported to a temporary folder), in
fresh processes, ``--rounds`` times, and prints each round and the median ratio.

Run: python benchmarks/bench_versus.py --base REV [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import statistics, time
import pneumadrive as pn
from pneumadrive.experiments.scenario import build_controller
scn = pn.load_scenario("paper-fig10")
model, _ = pn.identify(scn.bench)
ctrl = build_controller(scn, model)
p_p, p_n, _ = pn.rest_pressures(scn.bench)
initial = pn.InitialState(pressure_p=p_p, pressure_n=p_n)
def run():
    return pn.simulate(scn.bench, ctrl, trajectory=scn.trajectory, substeps=scn.substeps,
                       initial=initial, sensors=scn.sensors)
run()
times = []
for _ in range(7):
    t0 = time.perf_counter()
    run()
    times.append(time.perf_counter() - t0)
print(statistics.median(times))
"""


def _export(rev: str, into: Path) -> Path:
    archive = into / "base.tar"
    subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", "-o", str(archive), rev,
                    "src"], check=True)
    with tarfile.open(archive) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def _time(src: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, check=True,
                         capture_output=True, text=True, cwd=tempfile.gettempdir())
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="git revision to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = _export(args.base, Path(tmp))
        ratios = []
        print(f"{'round':>5} {'base [ms]':>10} {'this [ms]':>10} {'this/base':>10}")
        for i in range(args.rounds):
            t_base = _time(base)
            t_this = _time(ROOT / "src")
            ratios.append(t_this / t_base)
            print(f"{i + 1:>5} {1e3 * t_base:>10.1f} {1e3 * t_this:>10.1f} {ratios[-1]:>10.3f}")
        print(f"median ratio this/base: {statistics.median(ratios):.3f} "
              f"(> 1: this checkout is slower)")


if __name__ == "__main__":
    main()
