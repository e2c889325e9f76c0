"""
The paper's two experiments, as statistics
==========================================

paper-fig9 (position control alone, Eq. 19) and paper-fig10 (the paper's switching
law), through the bench's measurement chain, over 200 noise seeds each: the median and
the 2.5 and 97.5 % quantiles of each metric, beside the paper's values.

A single run is one seed on one processor: stick-slip turns the last bits of a run
(which depend on the processor, numba and the C library's ``exp`` and ``pow``) into
other slip times, so one seed's figures differ between machines; the quantiles over
seeds reproduce. This page runs at full size in the docs build (about ten seconds).

Run: python docs/studies/plot_01_paper_experiments.py [--seeds 200]
"""

import argparse
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import pneumadrive as pn

STUDY_OUT = Path(os.environ.get("PNEUMADRIVE_STUDY_OUT", "out"))
METRICS = (  # key, scale, label, the paper's key
    ("max_dynamic_error_measured_m", 1e3, "max dynamic error, measured [mm]",
     "max_dynamic_error"),
    ("mean_static_error_measured_m", 1e3, "mean static error, measured [mm]",
     "mean_static_error"),
    ("mean_static_error_m", 1e3, "mean static error, true [mm]", None),
    ("slip_events", 1.0, "visible slips in static phases", "slip_events"),
    ("pressure_drift_pa_per_s", 1e-3, "pressure drift [kPa/s]", None),
)


def spread(column, scale=1.0) -> str:
    c = column.astype(float) * scale
    return (f"{c.median():.3g} [{c.quantile(0.025):.3g}, {c.quantile(0.975):.3g}]")


def main() -> dict:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=200)
    args = ap.parse_args()
    tables, paper = {}, {}
    for name in ("paper-fig9", "paper-fig10"):
        folder = STUDY_OUT / "paper" / name
        table = pn.sweep(name, seeds=args.seeds, out=folder,
                         resume=(folder / "campaign.json").exists())
        tables[name] = table[table["status"] == "ok"]
        paper[name] = pn.load_scenario(name).paper
    print(f"median [2.5 %, 97.5 %] over {args.seeds} noise seeds of the bench chain\n")
    print(f"{'metric':36s} {'paper-fig9':>24s} {'paper':>6s} {'paper-fig10':>24s} {'paper':>6s}")
    for key, scale, label, paper_key in METRICS:
        cells = []
        for name in tables:
            value = getattr(paper[name], paper_key) if paper_key else None
            if paper_key == "slip_events":
                value = f"{len(value)}"
            elif value is not None:
                value = f"{value * scale:.3g}"
            cells += [spread(tables[name][key], scale), value or "-"]
        print(f"{label:36s} {cells[0]:>24s} {cells[1]:>6s} {cells[2]:>24s} {cells[3]:>6s}")
    for name, t in tables.items():
        print(f"{name}: {int((t.slip_events > 0).sum())} runs of {len(t)} slip in a static "
              f"phase, {int((t.slip_events_after_switch > 0).sum())} while the pressures are "
              f"held, {int((t.runaways > 0).sum())} run away while held")
    figure(tables)
    return tables


def figure(tables: dict) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.8), layout="constrained")
    for ax, (key, scale, label, _) in zip(axes, (METRICS[0], METRICS[1], METRICS[3])):
        data = [t[key].astype(float).to_numpy() * scale for t in tables.values()]
        lo = min(d.min() for d in data)
        hi = max(d.max() for d in data)
        bins = np.linspace(lo, hi, 30) if key != "slip_events" else np.arange(lo, hi + 2) - 0.5
        for d, name in zip(data, tables):
            ax.hist(d, bins=bins, alpha=0.6, label=name)
        ax.set(xlabel=label, ylabel="runs")
    axes[0].legend()
    fig.suptitle(f"The paper's experiments over {len(next(iter(tables.values())))} noise "
                 "seeds of the bench chain")
    plt.show()


if __name__ == "__main__":
    main()
