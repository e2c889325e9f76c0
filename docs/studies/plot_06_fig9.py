"""
Fig. 9 as the paper saw it
==========================

Fig. 9 as the paper saw it: which mechanism turns the hunting cycle into late, rare slips?

9. paper-fig9 (position
control alone) with the bench's measurement chain, over noise seeds 0 to 49, for the
default bench and for each candidate mechanism alone and in combination, at plausible
values:

- a spool overlap (``valve.overlap``): a dead band around null in which the spool's lands
  cover both ports;
- heat exchange between the air and the walls (``chamber.heat_transfer``, MODEL.md 2.3.1);
- more or less leakage at null (``flow.leak_fraction``);
- a spool's hysteresis (``valve.hysteresis``, a play between command and spool);

and, not a mechanism of the plant but what the answer turns on, a quieter velocity
channel (``sensors.velocity_noise``), which sets most of the command's noise while stuck.

Each run is scored as the paper describes Fig. 9: 1 to 6 visible slips (travel above
10 um) in the static phases; the first of them at least 2 s after its phase's stop; at
least one static phase without a slip; the measured max dynamic error and mean static
error within +-30 % of the paper's 1.5 mm and 0.13 mm. A configuration reproduces the
paper's picture if at least half the seeds meet all five. The one retained is then run as
paper-fig10 (the switching law): no slip after the switch in any seed, errors within
+-30 % of 1.65 mm and 0.18 mm in at least half.

Writes out/fig9-study/ (each campaign's table) and prints the tables below.

Run: python docs/studies/plot_06_fig9.py [--seeds 50]

This page ran at the docs build's size (5 seeds); the full study is ``--seeds 50`` (``PNEUMADRIVE_DOCS_FULL=1``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import pneumadrive as pn

import os

#: the docs build runs this study at the size below; PNEUMADRIVE_DOCS_FULL=1 (or the
#: command line's options) runs it at full size
FULL = os.environ.get("PNEUMADRIVE_DOCS_FULL") == "1"
STUDY_OUT = Path(os.environ.get("PNEUMADRIVE_STUDY_OUT", "out"))

OUT = STUDY_OUT / "fig9-study"
# (label, dotted changes): each mechanism alone, then together
CONFIGS = [
    ("default bench", {}),
    ("overlap 0.5 V", {"valve.overlap": 0.5}),
    ("overlap 1 V", {"valve.overlap": 1.0}),
    ("overlap 2 V", {"valve.overlap": 2.0}),
    ("overlap 2.5 V", {"valve.overlap": 2.5}),
    ("overlap 3 V", {"valve.overlap": 3.0}),
    ("heat exchange 10 W/(m^2 K)", {"chamber.heat_transfer": 10.0}),
    ("heat exchange 30 W/(m^2 K)", {"chamber.heat_transfer": 30.0}),
    ("heat exchange 100 W/(m^2 K)", {"chamber.heat_transfer": 100.0}),
    ("leakage 0.5 %", {"flow.leak_fraction": 0.005}),
    ("leakage 5 %", {"flow.leak_fraction": 0.05}),
    # a spool's hysteresis (a play): catalogue servo valves 0.4 to 3 % of the span
    ("hysteresis 0.1 V", {"valve.hysteresis": 0.1}),
    ("hysteresis 0.5 V", {"valve.hysteresis": 0.5}),
    ("hysteresis 2 V", {"valve.hysteresis": 2.0}),
    ("overlap 2 V + heat 30", {"valve.overlap": 2.0, "chamber.heat_transfer": 30.0}),
    ("overlap 2.5 V + heat 10", {"valve.overlap": 2.5, "chamber.heat_transfer": 10.0}),
    ("overlap 2.5 V + heat 30", {"valve.overlap": 2.5, "chamber.heat_transfer": 30.0}),
    ("overlap 3 V + heat 30", {"valve.overlap": 3.0, "chamber.heat_transfer": 30.0}),
    # not a mechanism of the plant: how quiet the command must be for a dead band to gate it
    ("quiet velocity", {"sensors.velocity_noise": 1e-4}),
    ("quiet velocity + overlap 1 V", {"sensors.velocity_noise": 1e-4, "valve.overlap": 1.0}),
    ("quiet velocity + overlap 2 V + heat 30",
     {"sensors.velocity_noise": 1e-4, "valve.overlap": 2.0, "chamber.heat_transfer": 30.0}),
]
PAPER_FIG9 = (1.5e-3, 0.13e-3)    # max dynamic, mean static error [m], section 4
PAPER_FIG10 = (1.65e-3, 0.18e-3)


def within(value, paper, tol=0.3):
    return (np.abs(value / paper - 1.0) <= tol)


def score_fig9(table):
    """Each run's five criteria (booleans) and all of them."""
    first = table["first_slip_after_stop_s"].astype(float)
    out = {
        "1-6 slips": table["slip_events"].between(1, 6),
        "first >= 2 s": first >= 2.0,   # the run's first slip, from its phase's stop
        "a quiet phase": table["static_phases_without_slip"] >= 1,
        "dyn. error": within(table["max_dynamic_error_measured_m"], PAPER_FIG9[0]),
        "static error": within(table["mean_static_error_measured_m"], PAPER_FIG9[1]),
    }
    out["all"] = np.logical_and.reduce(list(out.values()))
    return out


def campaign(name: str, label: str, changes: dict, seeds: int):
    # a lapped spool is not the paper's q = phi + psi u (R^2 0.13 to 0.55): the laws run
    # on the model fitted to it anyway, as a bench engineer would before compensating
    scn = pn.load_scenario(name).replace(**{"identification.allow_poor_fit": True})
    if changes:
        scn = scn.replace(**changes)
    folder = OUT / f"{name}-{label.replace(' ', '_').replace('/', '_').replace('^', '')}"
    table = pn.sweep(scn, {}, seeds=list(range(seeds)), out=folder,
                     resume=(folder / "campaign.json").exists())
    failed = int((table["status"] != "ok").sum())
    return table[table["status"] == "ok"], failed


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seeds", type=int, default=50 if FULL else 5)
    args = parser.parse_args()
    rows = []
    for label, changes in CONFIGS:
        table, failed = campaign("paper-fig9", label, changes, args.seeds)
        crit = score_fig9(table)
        first = table["first_slip_after_stop_s"].astype(float)
        rows.append({
            "config": label, "runs": len(table), "failed": failed,
            "slips": np.percentile(table["slip_events"], [10, 50, 90]).tolist(),
            "first slip [s]": float(np.nanmedian(first)) if first.notna().any() else None,
            "quiet phases": float(table["static_phases_without_slip"].median()),
            "dyn [mm]": float(table["max_dynamic_error_measured_m"].median() * 1e3),
            "static [mm]": float(table["mean_static_error_measured_m"].median() * 1e3),
            **{k: float(v.mean()) for k, v in crit.items()},
        })
        print(_line(rows[-1]), flush=True)
    best = max(rows, key=lambda r: r["all"])
    print(f"\nbest: {best['config']} ({best['all']:.0%} of the seeds meet all five)")
    changes = dict(CONFIGS[[r["config"] for r in rows].index(best["config"])][1])
    table, failed = campaign("paper-fig10", best["config"], changes, args.seeds)
    held = (table["slip_events_after_switch"] == 0) & (table["runaways"] == 0)
    errors = (within(table["max_dynamic_error_measured_m"], PAPER_FIG10[0])
              & within(table["mean_static_error_measured_m"], PAPER_FIG10[1]))
    fig10 = {"config": best["config"], "runs": len(table), "failed": failed,
             "no slip after the switch": float(held.mean()), "errors within 30 %": float(errors.mean()),
             "dyn [mm]": float(table["max_dynamic_error_measured_m"].median() * 1e3),
             "static [mm]": float(table["mean_static_error_measured_m"].median() * 1e3)}
    print("paper-fig10:", json.dumps(fig10))
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "study.json").write_text(json.dumps({"fig9": rows, "fig10": fig10}, indent=1) + "\n")
    figure(changes, best["config"], args.seeds)


def figure(changes: dict, label: str, seeds: int) -> None:
    """Fig. 9 of the closest configuration for its most typical seed (the one whose slip
    count and first-slip delay are nearest the medians over the seeds)."""
    base = pn.load_scenario("paper-fig9").replace(**changes,
                                                  **{"identification.allow_poor_fit": True})
    runs = [(seed, pn.run_scenario(base.with_sensors(base.sensors.with_seed(seed))))
            for seed in range(seeds)]
    slips = np.array([len(e.metrics["slip_events"]) for _, e in runs], float)
    first = np.array([e.metrics["first_slip_after_stop_s"] or np.nan for _, e in runs])
    cost = (np.abs(slips - np.median(slips)) / max(1.0, np.median(slips))
            + np.abs(first - np.nanmedian(first)) / np.nanmedian(first))
    seed, exp = runs[int(np.nanargmin(cost))]
    fig = pn.plot_experiment(exp.result, metrics=exp.metrics,
                             title=f"paper-fig9, {label}, bench chain seed {seed}")
    _show(fig)


def _show(fig) -> None:
    """Show a figure made apart from pyplot (pn.plot_experiment's) on this page."""
    import io

    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    buf.seek(0)
    image = mpimg.imread(buf)
    shown = plt.figure(figsize=(image.shape[1] / 90, image.shape[0] / 90), dpi=90)
    shown.figimage(image)


def _line(r: dict) -> str:
    s10, s50, s90 = r["slips"]
    first = "n/a" if r["first slip [s]"] is None else f"{r['first slip [s]']:.1f}"
    return (f"{r['config']:<28} slips {s50:4.0f} ({s10:.0f}-{s90:.0f})  first {first:>4} s  "
            f"quiet {r['quiet phases']:.0f}  dyn {r['dyn [mm]']:.2f}  static "
            f"{r['static [mm]']:.3f} mm | 1-6: {r['1-6 slips']:.0%} first>=2s: "
            f"{r['first >= 2 s']:.0%} quiet: {r['a quiet phase']:.0%} dyn: "
            f"{r['dyn. error']:.0%} stat: {r['static error']:.0%} | all: {r['all']:.0%}")


if __name__ == "__main__":
    main()
