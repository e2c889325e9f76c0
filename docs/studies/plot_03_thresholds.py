"""
The switch thresholds exercised
===============================

The switch thresholds exercised: eps1, eps2 and the move time.

With the paper's 2 s moves the carriage is already stuck when v_d reaches 0, so the
switch fires at that sample and eps1, eps2 never bind. Shorter moves leave the carriage
lagging and still moving at the stop: then eps2 decides when the pressures are captured
(a wide one captures them during the motion) and eps1 whether the switch fires at all
(one below the stuck error never does, and position control stick-slips). For the
paper's supervisor and the robust one, each (move time, eps1, eps2) over noise seeds of
the bench chain; written to ``out/thresholds/`` (the campaigns' tables) and
the figure below, and printed as a table.

Run: python docs/studies/plot_03_thresholds.py [--seeds 20]

This page ran at the docs build's size (6 seeds); the full study is ``--seeds 20`` (``PNEUMADRIVE_DOCS_FULL=1``).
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

DURATIONS = ("2 s", "1.2 s", "0.8 s")   # every move; 0.8 s peaks at 0.68 m/s
EPS1 = ("0.1 mm", "0.3 mm", "0.6 mm", "1 mm")
EPS2 = ("1 mm/s", "3 mm/s", "10 mm/s", "30 mm/s")
SCENARIOS = ("paper-fig10", "robust-switching")
OUT = STUDY_OUT / "thresholds"
KEYS = ("trajectory.moves.duration", "controller.eps1", "controller.eps2")


def campaign(name: str, seeds: int):
    folder = OUT / name
    scn = pn.load_scenario(name).replace(**{"trajectory.max_speed": "1 m/s"})
    return pn.sweep(scn, {KEYS[0]: ",".join(DURATIONS), KEYS[1]: ",".join(EPS1),
                          KEYS[2]: ",".join(EPS2)}, seeds=seeds, out=folder,
                    resume=(folder / "campaign.json").exists())


def summary(table):
    ok = table[table["status"] == "ok"]
    held = (ok["slip_events_after_switch"] > 0) | (ok["runaways"] > 0)
    g = ok.assign(held=held, slipped=ok["slip_events"] > 0).groupby(list(KEYS))
    return g.agg(static_mm=("mean_static_error_measured_m", "median"),
                 dynamic_mm=("max_dynamic_error_measured_m", "median"),
                 slips=("slip_events", "median"), slipped=("slipped", "mean"),
                 held=("held", "mean"), runs=("seed", "size"))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=20 if FULL else 6)
    args = ap.parse_args()
    sums = {}
    for name in SCENARIOS:
        sums[name] = summary(campaign(name, args.seeds))
        s = sums[name].reset_index()
        print(f"\n{name} ({args.seeds} seeds a point): medians of the measured static error "
              "[mm], of the visible slips; rates of runs with a slip, with a slip or a "
              "runaway while held")
        print(f"{'move':>6} {'eps1':>7} {'eps2':>8} {'static':>7} {'slips':>6} {'slipped':>8} "
              f"{'held':>6}")
        for _, r in s.iterrows():
            print(f"{r[KEYS[0]]:>6.2g} {1e3 * r[KEYS[1]]:>7.2g} {1e3 * r[KEYS[2]]:>8.3g} "
                  f"{1e3 * r['static_mm']:>7.3f} {r['slips']:>6.0f} {r['slipped']:>8.2f} "
                  f"{r['held']:>6.2f}")
    _figure(sums, None)


def _figure(sums: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    rows = (("static_mm", 1e3, "static error, measured [mm]"),
            ("slipped", 1.0, "runs with a visible slip"),
            ("held", 1.0, "runs slipping or running away while held"))
    durations = sorted({float(d.split()[0]) for d in DURATIONS}, reverse=True)
    fig = plt.figure(figsize=(12, 9.2), layout="constrained")
    axes = fig.subplots(len(rows), len(durations), sharex=True, sharey="row")
    for (name, s), style in zip(sums.items(), ("-", "--")):
        s = s.reset_index()
        for j, d in enumerate(durations):
            part = s[np.isclose(s[KEYS[0]], d)]
            for c, e2 in enumerate(sorted(part[KEYS[2]].unique())):
                line = part[part[KEYS[2]] == e2].sort_values(KEYS[1])
                for i, (key, scale, label) in enumerate(rows):
                    ax = axes[i, j]
                    ax.plot(1e3 * line[KEYS[1]], scale * line[key], style, marker="o", ms=3,
                            color=f"C{c}", label=f"{name}, eps2 = {1e3 * e2:g} mm/s")
                    ax.set_ylabel(label if j == 0 else "")
                    ax.grid(alpha=0.3)
            axes[0, j].set_title(f"moves of {d:g} s")
            axes[-1, j].set_xlabel("eps1 [mm]")
            axes[-1, j].set_xscale("log")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=4, fontsize="small")
    fig.suptitle("The switch thresholds over the move time: the paper's supervisor (solid) "
                 "and the robust one (dashed); medians and rates over noise seeds",
                 fontsize="medium")


if __name__ == "__main__":
    main()
