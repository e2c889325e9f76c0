"""
Faults, and a guard that sees them
==================================

What each fault does to each law, and what the guard changes.

Every fault case of :data:`pneumadrive.faults.CASES`, started at 13 s (in the middle of
the second move, the carriage at about 0 mm going to -125 mm), on each of six shipped
scenarios (the linearising, PID and sliding position laws alone, the paper's switching
supervisor, the robust one and the settle one), without and with the guard, over noise
seeds of the bench chain: one campaign a scenario (``pn.sweep`` over ``faults.case`` and
``guard.enabled``), and one with the guard's full safe state (the dump valve and the rod
clamp: ``guard.safe_state = "dump"``, ``guard.clamp = true``), written to
``out/faults/``; printed as two tables and drawn in
the figure below.

Run: python docs/studies/plot_07_faults.py [--seeds 10]

This page ran at the docs build's size (1 seed); the full study is ``--seeds 10`` (``PNEUMADRIVE_DOCS_FULL=1``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import pneumadrive as pn

import os

#: the docs build runs this study at the size below; PNEUMADRIVE_DOCS_FULL=1 (or the
#: command line's options) runs it at full size
FULL = os.environ.get("PNEUMADRIVE_DOCS_FULL") == "1"
STUDY_OUT = Path(os.environ.get("PNEUMADRIVE_STUDY_OUT", "out"))
from pneumadrive.faults import CASES

SCENARIOS = {"paper-fig9": "linearising", "pid": "PID", "sliding": "sliding",
             "paper-fig10": "switching", "robust-switching": "robust", "no-stick-slip": "settle"}
START = "13 s"
OUT = STUDY_OUT / "faults"


def campaign(name: str, seeds: int, clamp: bool = False):
    folder = OUT / (name + ("-clamp" if clamp else ""))
    scn = pn.load_scenario(name).replace(**{"sensors.chain": "bench"})
    guard = ({"guard.enabled": "true", "guard.safe_state": "dump", "guard.clamp": "true"}
             if clamp else {"guard.enabled": "false,true"})
    return pn.sweep(scn, {"faults.case": ",".join(("none",) + tuple(CASES)), "faults.start": START,
                          **guard}, seeds=seeds, out=folder,
                    resume=(folder / "campaign.json").exists(), quiet=False)


def _range(values, scale=1e3, digits=0) -> str:
    v = np.asarray(values, dtype=float) * scale
    if v.size == 0:
        return "-"
    fmt = f"{{:.{digits}f}}"
    med, lo, hi = (fmt.format(x) for x in (np.median(v), v.min(), v.max()))
    return med if lo == hi else f"{med} [{lo}-{hi}]"


def tables(runs: dict, clamped: dict) -> tuple[str, str, dict]:
    """The two tables (markdown) and what the figure draws: the median error
    without the guard, the guard's median detection delay (NaN: not detected)."""
    head = "| fault | " + " | ".join(SCENARIOS.values()) + " |"
    lines = [head, "|---" * (len(SCENARIOS) + 1) + "|"]
    base = []
    for name in SCENARIOS:
        t = runs[name]
        t = t[(t["faults.case"] == "none") & (t["status"] == "ok")
              & (t["guard.enabled"].astype(str).str.lower() == "false")]
        base.append(_range(t["max_dynamic_error_m"]))
    lines.append("| none (the run's max dynamic error) | " + " | ".join(base) + " |")
    grid = {False: np.zeros((len(CASES), len(SCENARIOS))),
            True: np.full((len(CASES), len(SCENARIOS)), np.nan)}
    guard_lines = ["| fault | detected | delay [ms] | why (most runs) | travel after trip [mm]: "
                   "hold, dump + clamp | runs into an end stop: without -> hold -> dump + clamp |",
                   "|---|---|---|---|---|---|"]
    for i, case in enumerate(("none",) + tuple(CASES)):
        i -= 1  # the grid's row (none has none)
        cells = []
        trips, delays, travel, why = 0, [], [], []
        hit = {False: 0, True: 0}
        c_hit, c_travel = 0, []
        total = 0
        for j, name in enumerate(SCENARIOS):
            c = clamped[name]
            c = c[(c["faults.case"] == case) & (c["status"] == "ok")]
            c_hit += int((c["end_stop_impacts_after_fault"] > 0).sum())
            c_travel += list(c[c["guard_tripped"] == True]["guard_travel_after_trip_m"])  # noqa: E712
            t = runs[name]
            t = t[(t["faults.case"] == case) & (t["status"] == "ok")]
            for guarded in (False, True):
                rows = t[t["guard.enabled"].astype(str).str.lower() == str(guarded).lower()]
                hit[guarded] += int((rows["end_stop_impacts_after_fault"] > 0).sum())
                if guarded:
                    total += len(rows)
                    tripped = rows[rows["guard_tripped"] == True]  # noqa: E712 (a column)
                    if len(tripped) and case != "none":
                        grid[True][i, j] = np.median(tripped["guard_time_s"] - 13.0) * 1e3
                    trips += len(tripped)
                    delays += list(tripped["guard_time_s"] - 13.0)
                    travel += list(tripped["guard_travel_after_trip_m"])
                    why += list(tripped["guard_reason"])
                elif case != "none":
                    grid[False][i, j] = np.median(rows["max_error_after_fault_m"]) * 1e3
                    impacts = int((rows["end_stop_impacts_after_fault"] > 0).sum())
                    cell = _range(rows["max_error_after_fault_m"])
                    cells.append(cell + (f" ({impacts}/{len(rows)} stop)" if impacts else ""))
        if case != "none":
            lines.append(f"| {case} | " + " | ".join(cells) + " |")
        common = max(set(why), key=why.count) if why else "-"
        guard_lines.append(f"| {case} | {trips}/{total} | {_range(delays)} | {common} | "
                           f"{_range(travel)}; {_range(c_travel)} | "
                           f"{hit[False]} -> {hit[True]} -> {c_hit} |")
    return "\n".join(lines), "\n".join(guard_lines), grid


def figure(grid: dict, seeds: int) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 9.5), sharey=True, constrained_layout=True)
    panels = ((False, "without the guard: max |y - y_d| after the fault [mm]", "magma_r"),
              (True, "the guard: delay from the fault to its trip [ms]\n(blank: not detected)",
               "viridis"))
    for ax, (guarded, title, cmap) in zip(axes, panels):
        values = grid[guarded]
        shown = np.log10(np.maximum(values, 0.1 if not guarded else 1.0))
        image = ax.imshow(shown, cmap=cmap, aspect="auto",
                          vmin=-1 if not guarded else 0, vmax=np.nanmax(shown))
        ax.set_xticks(range(len(SCENARIOS)), SCENARIOS.values(), rotation=30)
        ax.set_yticks(range(len(CASES)), CASES.keys())
        ax.set_title(title + f", median over {seeds} seeds", fontsize=10)
        lo, hi = image.get_clim()
        for (r, c), value in np.ndenumerate(values):
            if np.isfinite(value):
                # white on the dark end of each map (magma_r: high, viridis: low)
                light = (shown[r, c] - lo) / (hi - lo)
                dark = light > 0.6 if not guarded else light < 0.45
                ax.text(c, r, f"{value:.0f}" if value >= 1 or value == 0 else f"{value:.1f}",
                        ha="center", va="center", fontsize=7,
                        color="white" if dark else "black")
        fig.colorbar(image, ax=ax, label="log10 of the value", shrink=0.5)
    fig.suptitle("Each fault at 13 s (mid second move), each law, the bench's measurement chain")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10 if FULL else 1)
    args = ap.parse_args()
    runs = {name: campaign(name, args.seeds) for name in SCENARIOS}
    clamped = {name: campaign(name, args.seeds, clamp=True) for name in SCENARIOS}
    errors, guard, grid = tables(runs, clamped)
    print(f"\nmax |y - y_d| after the fault [mm], without the guard: median [min-max] over "
          f"{args.seeds} seeds (runs that hit an end stop)\n")
    print(errors)
    print("\nthe guard, over every law and seed\n")
    print(guard)
    figure(grid, args.seeds)


if __name__ == "__main__":
    main()
