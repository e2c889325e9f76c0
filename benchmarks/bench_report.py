"""The interactive report's size, build time and opening time (issue 23): paper-fig9 and
paper-fig10 (40 s, bench chain), a 4000 s run of paper-fig10 (timeseries.npz) and a
campaign of 200 runs of paper-fig10 (5 masses, 40 seeds), each report built from its
folder and opened in headless Chromium (Playwright) until drawn; the median of N builds
and N openings.

Run: python benchmarks/bench_report.py [--runs 3] [--chromium /usr/bin/chromium]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from pneumadrive.cli.commands import main as cli
from pneumadrive.experiments.campaign.report import write_campaign_report
from pneumadrive.results.interactive import report_folder

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
CASES = (("paper-fig9", ["run"]), ("paper-fig10", ["run"]),
         ("paper-fig10 4000 s", ["run", "--set", "trajectory.end=4000 s", "--format", "npz"]),
         ("paper-fig10 campaign of 200 runs", ["sweep", "--set", "load.mass=12 kg:22 kg:5",
                                               "--seeds", "40"]))


def main(argv=None) -> int:
    from playwright.sync_api import sync_playwright

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args(argv)
    print("| run | samples | report | built in (median) | drawn in Chromium (median) |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as p:
        browser = p.chromium.launch(executable_path=args.chromium, args=FLAGS)
        for label, extra in CASES:
            folder = Path(tmp) / label.replace(" ", "-")
            assert cli([extra[0], label.split()[0], *extra[1:], "--out", str(folder)]) == 0
            builds, opens = [], []
            for i in range(args.runs):
                t0 = time.perf_counter()
                if extra[0] == "sweep":
                    path = write_campaign_report(folder, overwrite=i > 0)
                else:
                    path = report_folder(folder, overwrite=i > 0)
                builds.append(time.perf_counter() - t0)
                page = browser.new_page(viewport={"width": 1400, "height": 1500})
                t0 = time.perf_counter()
                page.goto(path.resolve().as_uri())
                page.wait_for_function("window.pneumadriveReport && "
                                       "window.pneumadriveReport.ready", timeout=120_000)
                opens.append(time.perf_counter() - t0)
                data = page.evaluate("() => { const d = window.pneumadriveReport.data; "
                                     "return d.rows ? [d.rows.length + ' runs', d.rows.length]"
                                     " : [d.samples, d.embedded]; }")
                page.close()
            size = data[0] if isinstance(data[0], str) else f"{data[0]:,}"
            print(f"| {label} | {size} ({data[1]:,} embedded) | "
                  f"{path.stat().st_size / 1e6:.1f} MB | {statistics.median(builds):.2f} s | "
                  f"{statistics.median(opens):.2f} s |", flush=True)
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
