"""
Every law, alone and under each supervisor, over seeds
======================================================

Every strategy over noise seeds, in one table and one figure.

Each law alone and under the paper's supervisor, the robust supervisor and the
no-stick-slip strategy, over 200 noise seeds of the bench chain; written to
``out/laws/<scenario>/`` (the campaigns' tables) and the figure below, and
printed as this page's table (median [2.5 %, 97.5 %]; runs of 200).

Run: python docs/studies/plot_02_laws.py [--seeds 200]

This page ran at the docs build's size (40 seeds); the full study is ``--seeds 200`` (``PNEUMADRIVE_DOCS_FULL=1``).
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

SCENARIOS = ("paper-fig9", "paper-fig10", "robust-switching", "no-stick-slip",
             "backstepping", "backstepping-switching", "sliding", "sliding-switching",
             "supertwisting", "supertwisting-switching", "pid", "pid-switching")
OUT = STUDY_OUT / "laws"


def _q(col, fmt="{:.3g}", scale=1.0) -> str:
    c = col.astype(float) * scale
    return (f"{fmt.format(c.median())} [{fmt.format(c.quantile(0.025))}, "
            f"{fmt.format(c.quantile(0.975))}]")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=200 if FULL else 40)
    args = ap.parse_args()
    tables = {}
    for name in SCENARIOS:
        folder = OUT / name
        table = pn.sweep(name, seeds=args.seeds, out=folder,
                         resume=(folder / "campaign.json").exists())
        tables[name] = table[table["status"] == "ok"]
    print("| scenario | max dyn. error, measured [mm] | mean static error, measured [mm] | "
          "mean static error, true [mm] | slips (static) | runs with a slip | runs with a "
          "slip while held | runs with a runaway | drift [kPa/s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, t in tables.items():
        print(f"| {name} | {_q(t.max_dynamic_error_measured_m, scale=1e3)} | "
              f"{_q(t.mean_static_error_measured_m, scale=1e3)} | "
              f"{_q(t.mean_static_error_m, scale=1e3)} | {_q(t.slip_events, '{:.0f}')} | "
              f"{int((t.slip_events > 0).sum())} | {int((t.slip_events_after_switch > 0).sum())} | "
              f"{int((t.runaways > 0).sum())} | {_q(t.pressure_drift_pa_per_s, scale=1e-3)} |")
    _figure(tables, None)


def _figure(tables: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    names = [n for n in tables if not n.startswith("pid")]  # the PID is off these scales
    panels = (("max_dynamic_error_measured_m", 1e3, "max dynamic error, measured [mm]"),
              ("mean_static_error_measured_m", 1e3, "mean static error, measured [mm]"),
              ("slip_events", 1.0, "visible slips in static phases"))
    fig = plt.figure(figsize=(12, 5.5), layout="constrained")
    axes = fig.subplots(1, len(panels) + 1, sharey=True)
    y = np.arange(len(names))
    for ax, (key, scale, label) in zip(axes, panels):
        data = [tables[n][key].astype(float).to_numpy() * scale for n in names]
        ax.boxplot(data, positions=y, orientation="horizontal", widths=0.6, showfliers=False,
                   whis=(2.5, 97.5))
        ax.set_title(label, fontsize="medium")
        ax.grid(axis="x", alpha=0.3)
    ax = axes[-1]
    held = [((tables[n].slip_events_after_switch > 0) | (tables[n].runaways > 0)).mean()
            for n in names]
    ax.barh(y, held, color="C3")
    ax.set_title("runs that slip or run away\nwhile held", fontsize="medium")
    ax.set_xlim(0, max(0.15, max(held) * 1.1))
    axes[0].set_yticks(y, names, fontsize="small")
    axes[0].invert_yaxis()
    fig.suptitle(f"Every strategy over {len(next(iter(tables.values())))} noise seeds of "
                 "the bench chain (boxes: quartiles, whiskers: 2.5-97.5 %)",
                 fontsize="medium")


if __name__ == "__main__":
    main()
