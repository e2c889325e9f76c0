"""
Which reconstructed values the conclusions depend on
====================================================

Which of the reconstructed values do the paper's conclusions depend on?

For paper-fig9 (position
control) and paper-fig10 (switching), each reconstructed value is swept one at a time
over a plausible range (5 values, 10 noise seeds each), then all together over a Latin
hypercube of 500 points; written to ``out/sensitivity/`` (the campaigns' tables) and
the figure below, and printed as two tables.

Run: python docs/studies/plot_04_sensitivity.py [--seeds 10] [--samples 500]

This page ran at the docs build's size (2 seeds, 30 samples); the full study is ``--seeds 10``, ``--samples 500`` (``PNEUMADRIVE_DOCS_FULL=1``).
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

# the reconstructed values and a plausible range for each (bench.toml, docs/MODEL.md 1)
RANGES = {
    "friction.static_force_pos": (100.0, 160.0, "N"),
    "friction.static_force_neg": (100.0, 160.0, "N"),
    "friction.coulomb_force_pos": (50.0, 95.0, "N"),
    "friction.coulomb_force_neg": (50.0, 95.0, "N"),
    "friction.stribeck_constant": (50.0, 200.0, "s/m"),
    "load.viscous_friction": (30.0, 150.0, "N s/m"),
    "cylinder.dead_volume_p": (5e-5, 4e-4, "m^3"),
    "cylinder.dead_volume_n": (5e-5, 4e-4, "m^3"),
    "flow.leak_fraction": (0.005, 0.05, ""),
    "valve.bandwidth": (100.0, 300.0, "Hz"),
    "sensors.lipschitz": (500.0, 4000.0, "m/s^3"),
    "sensors.velocity_noise": (0.5e-3, 2e-3, "m/s"),
}
METRICS = (("slip_events", 1.0, "slips (static)"),
           ("slip_events_after_switch", 1.0, "slips while held"),
           ("runaways", 1.0, "runaways"),
           ("max_dynamic_error_measured_m", 1e3, "max dyn. err [mm]"),
           ("mean_static_error_measured_m", 1e3, "static err [mm]"))
OUT = STUDY_OUT / "sensitivity"  # the errors as measured, slips visible (> 10 um)


def _spec(lo, hi, unit, n=5):
    return f"{lo}{' ' + unit if unit else ''}:{hi}{' ' + unit if unit else ''}:{n}"


def one_at_a_time(name: str, seeds: int) -> dict:
    """For each parameter: the median of each metric at each of its 5 values."""
    out = {}
    for param, (lo, hi, unit) in RANGES.items():
        folder = OUT / name / param
        table = pn.sweep(name, {param: _spec(lo, hi, unit)}, seeds=seeds, out=folder,
                         resume=(folder / "campaign.json").exists())
        ok = table[table["status"] == "ok"]
        out[param] = {key: ok.groupby(param)[key].median().to_numpy() * scale
                      for key, scale, _ in METRICS}
        held = (ok["slip_events_after_switch"] > 0) | (ok["runaways"] > 0)
        out[param]["held_rate"] = held.groupby(ok[param]).mean().to_numpy()
        out[param]["failed"] = int((table["status"] != "ok").sum())
    return out


def hypercube(name: str, samples: int):
    """All values together, each uniform over its range."""
    params = {p: f"uniform({lo}{' ' + u if u else ''},{hi}{' ' + u if u else ''})"
              for p, (lo, hi, u) in RANGES.items()}
    folder = OUT / name / "lhs"
    return pn.sweep(name, params, design="lhs", samples=samples, design_seed=1, out=folder,
                    resume=(folder / "campaign.json").exists())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=10 if FULL else 2)
    ap.add_argument("--samples", type=int, default=500 if FULL else 30)
    args = ap.parse_args()
    results, cubes = {}, {}
    for name in ("paper-fig9", "paper-fig10"):
        results[name] = one_at_a_time(name, args.seeds)
        cubes[name] = hypercube(name, args.samples)
        print(f"\n{name}: median of each metric at the low end -> high end of each range "
              f"({args.seeds} seeds a value)")
        print(f"{'parameter':<30}" + "".join(f" {label:>22}" for _, _, label in METRICS))
        for param, med in results[name].items():
            cells = [f"{med[k][0]:.3g} -> {med[k][-1]:.3g}" for k, _, _ in METRICS]
            print(f"{param:<30}" + "".join(f" {c:>22}" for c in cells))
        cube = cubes[name]
        ok = cube[cube["status"] == "ok"]
        print(f"Latin hypercube, {len(cube)} points ({len(cube) - len(ok)} failed): "
              + ", ".join(f"{label} median {ok[k].median() * s:.3g} "
                          f"[{ok[k].quantile(0.025) * s:.3g}, {ok[k].quantile(0.975) * s:.3g}]"
                          for k, s, label in METRICS)
              + f"; runs with a slip while held or a runaway: "
                f"{int(((ok['slip_events_after_switch'] > 0) | (ok['runaways'] > 0)).sum())}")
        # rank correlation of each value with the slips over the hypercube
        ranks = {p: np.corrcoef(ok[p].rank(), ok["slip_events"].rank())[0, 1] for p in RANGES}
        print("Spearman rank correlation with slips (static): " + ", ".join(
            f"{p.split('.')[-1]} {r:+.2f}" for p, r in sorted(ranks.items(),
                                                               key=lambda kv: -abs(kv[1]))))
    _figure(results, None)


def _figure(results: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    params = list(RANGES)
    fig = plt.figure(figsize=(12, 6.5), layout="constrained")
    axes = fig.subplots(1, 4, sharey=True)
    y = np.arange(len(params))
    panels = (METRICS[0], ("held_rate", 1.0, "runs slipping or running away while held"),
              METRICS[3], METRICS[4])
    for ax, (key, _, label) in zip(axes, panels):
        for offset, (name, color) in ((-0.18, ("paper-fig9", "C3")), (0.18, ("paper-fig10", "C0"))):
            for i, p in enumerate(params):
                med = results[name][p][key]
                ax.plot([med.min(), med.max()], [i + offset] * 2, color=color, lw=4,
                        solid_capstyle="butt", label=name if i == 0 else None)
                ax.plot(med[0], i + offset, "|", color="k", ms=8)  # the low end of the range
        ax.set_title(label, fontsize="medium")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, [p for p in params], fontsize="small")
    axes[0].invert_yaxis()
    axes[0].legend(loc="lower right", fontsize="small")
    fig.suptitle("Median of each metric over the range of each reconstructed value (one at a "
                 "time; | marks the range's low end)", fontsize="medium")


if __name__ == "__main__":
    main()
