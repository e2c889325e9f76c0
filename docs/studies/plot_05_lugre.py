"""
A smooth friction model judges the cure wrongly
===============================================

True stick against LuGre on the paper's two experiments.

Runs paper-fig9 and paper-fig10 with friction.model = "stick" (the scenarios' step, Ts)
and "lugre" (Ts/4: its bristle is stiff at speed, docs/MODEL.md 2.6), with ideal sensors
and with the bench chain over noise seeds 0..N-1, prints mean, standard deviation and
range of each metric, and draws the figure below (seed 0, bench chain).

Run: python docs/studies/plot_05_lugre.py [--seeds 8]

This page ran at the docs build's size (3 seeds); the full study is ``--seeds 8`` (``PNEUMADRIVE_DOCS_FULL=1``).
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
from pneumadrive.results.metrics import static_phases
from pneumadrive.sensing.sensors import SensorChain

KEYS = (("max_dynamic_error_m", 1e3, "max dyn. error [mm]"),
        ("mean_static_error_m", 1e3, "mean static error [mm]"),
        ("slip_events", 1, "slips (plant)"),
        ("slip_events_after_switch", 1, "after a switch"),
        ("slip_events_detected", 1, "slips detected"),
        ("pressure_drift_pa_per_s", 1e-3, "drift [kPa/s]"),
        ("creep_m", 1e3, "static travel [mm]"))


def scenario(name: str, model: str):
    return pn.load_scenario(name).replace(**{
        "bench.friction.model": model, "simulation.substeps": 4 if model == "lugre" else 1})


def measured(exp) -> dict:
    m = dict(exp.metrics)
    r = exp.result
    settle = int(round(exp.scenario.metrics.settling_time / r.sample_time))
    # the largest travel of the carriage inside a static phase, after the settling time
    m["creep_m"] = max(float(np.ptp(r["y"][i0 + settle:i1])) for i0, i1 in static_phases(r))
    return m


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=8 if FULL else 3)
    args = ap.parse_args()
    shown = {}
    header = f"{'scenario':<12} {'friction':<8} {'sensors':<14}" + "".join(
        f" {label:>24}" for _, _, label in KEYS)
    print(header)
    print("-" * len(header))
    for name in ("paper-fig9", "paper-fig10"):
        for model in ("stick", "lugre"):
            base = scenario(name, model)
            for sensors in ("ideal", "bench"):
                seeds = [0] if sensors == "ideal" else list(range(args.seeds))
                runs = []
                for seed in seeds:
                    scn = (base.with_sensors(SensorChain.ideal_sensors()) if sensors == "ideal"
                           else base.replace(**{"sensors.seed": seed}))
                    exp = pn.run_scenario(scn)
                    runs.append(measured(exp))
                    if sensors == "bench" and seed == 0:
                        shown[(name, model)] = exp.result
                cells = []
                for key, scale, _ in KEYS:
                    v = np.array([len(r[key]) if isinstance(r[key], list) else r[key]
                                  for r in runs], float) * scale
                    cells.append(f"{v.mean():.3f}" if v.size == 1 else
                                 f"{v.mean():.2f} ± {v.std(ddof=1):.2f} [{v.min():.2f}, {v.max():.2f}]")
                label = "ideal" if sensors == "ideal" else f"bench x{len(seeds)}"
                print(f"{name:<12} {model:<8} {label:<14}" + "".join(f" {c:>24}" for c in cells))
    _figure(shown, None)


def _figure(shown: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    for ax, name in zip(axes[:2], ("paper-fig9", "paper-fig10")):
        for model, color in (("stick", "C0"), ("lugre", "C3")):
            r = shown[(name, model)]
            ax.plot(r.t, 1e3 * (r["y"] - r["y_d"]), color=color, lw=0.8,
                    label=f"{model}: true y - y_d")
        ax.set_ylabel("error [mm]")
        ax.set_title(f"{name}, bench chain, seed 0", fontsize="medium", loc="left")
        ax.legend(loc="upper left", fontsize="small")
    ax = axes[2]
    r = shown[("paper-fig10", "lugre")]
    bench = pn.default_bench()
    fr = bench.friction
    ax.axhspan(-fr.static_force_neg, fr.static_force_pos, color="C2", alpha=0.12,
               label="stiction band (true stick holds here)")
    ax.axhline(fr.coulomb_force_pos, color="0.4", ls=":", lw=0.8, label="$\\pm F_c$")
    ax.axhline(-fr.coulomb_force_neg, color="0.4", ls=":", lw=0.8)
    ax.plot(r.t, r["F_a"], color="C3", lw=0.8, label="LuGre: applied force $F_a$ (held)")
    ax.set_ylabel("force [N]")
    ax.set_xlabel("t [s]")
    ax.set_title("paper-fig10 with LuGre: the held force lies between F_c and F_s",
                 fontsize="medium", loc="left")
    ax.legend(loc="lower left", fontsize="small", ncol=3)


if __name__ == "__main__":
    main()
