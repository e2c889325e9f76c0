"""
Does a calibrated bench predict the drive?
==========================================

Does a calibrated bench predict what the true drive does? Recordings made by the tool on a drive that differs from the built-in bench, calibrated from the built-in bench, then campaigns over noise seeds of paper-fig9, paper-fig10 and no-stick-slip on the true drive and on the calibrated bench, side by side.

Two drives:

- "same physics": every fitted parameter changed (mass +10 %, F_s +15 / -10 %, F_c +10 /
  -8 %, Stribeck +25 %, viscous 84 N s/m, dead volumes +15 / -15 %);
- "physics the model lacks": the same, plus heat exchange with the walls (the thermal
  chambers, 50 W/(m^2 K)), a valve hysteresis of 0.05 V and twice the leakage, calibrated
  with the polytropic, hysteresis-free model of the built-in bench.

Both are calibrated from the built-in bench on the recommended tests (paper-fig9,
calibration-moves, calibration-chirp; y, v and both pressures through the bench chain).

Run: python docs/studies/plot_08_calibration.py [--seeds 100]   (about five minutes here)

This page ran at the docs build's size (3 seeds); the full study is ``--seeds 100`` (``PNEUMADRIVE_DOCS_FULL=1``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np

import pneumadrive as pn

import os

#: the docs build runs this study at the size below; PNEUMADRIVE_DOCS_FULL=1 (or the
#: command line's options) runs it at full size
FULL = os.environ.get("PNEUMADRIVE_DOCS_FULL") == "1"
STUDY_OUT = Path(os.environ.get("PNEUMADRIVE_STUDY_OUT", "out"))
from pneumadrive.calibration.drive import DEFAULT_FREE, _value_and_unit
from pneumadrive.calibration.recording import Recording

SCENARIOS = ("paper-fig9", "paper-fig10", "no-stick-slip")
RECORDINGS = ("paper-fig9", "calibration-moves", "calibration-chirp")
METRICS = {"max dynamic error, measured [mm]": ("max_dynamic_error_measured_m", 1e3),
           "mean static error, measured [mm]": ("mean_static_error_measured_m", 1e3),
           "slips (static)": ("slip_events", None)}


def drives():
    b = pn.default_bench()
    f, c = b.friction, b.cylinder
    same = b.replace(**{
        "load.mass": b.load.mass * 1.1, "load.viscous_friction": 84.0,
        "friction.static_force_pos": f.static_force_pos * 1.15,
        "friction.static_force_neg": f.static_force_neg * 0.9,
        "friction.coulomb_force_pos": f.coulomb_force_pos * 1.1,
        "friction.coulomb_force_neg": f.coulomb_force_neg * 0.92,
        "friction.stribeck_constant": f.stribeck_constant * 1.25,
        "cylinder.dead_volume_p": c.dead_volume_p * 1.15,
        "cylinder.dead_volume_n": c.dead_volume_n * 0.85})
    lacking = same.replace(**{"chamber.heat_transfer": "50 W/(m^2 K)",
                              "valve.hysteresis": "0.05 V",
                              "flow.leak_fraction": 2 * b.flow.leak_fraction})
    return {"same physics": same, "physics the model lacks": lacking}


def recording(scenario: str, bench) -> Recording:
    scn = dataclasses.replace(pn.load_scenario(scenario), bench=bench)
    r = pn.run_scenario(scn).result
    return Recording(path=Path(f"{scenario}.csv"), kind="drive", t=np.asarray(r.t),
                     signals={k: np.asarray(r[k]) for k in
                              ("u_P", "u_N", "y_meas", "v_meas", "p_P_meas", "p_N_meas")})


def campaign(scenario: str, bench, seeds: int, first: int = 0) -> dict:
    scn = dataclasses.replace(pn.load_scenario(scenario), bench=bench)
    rows = {label: [] for label in METRICS}
    for seed in range(first, first + seeds):
        m = pn.run_scenario(scn.with_sensors(scn.sensors.with_seed(seed))).metrics
        for label, (key, scale) in METRICS.items():
            value = m[key]
            rows[label].append(len(value) if scale is None else
                               (np.nan if value is None else value * scale))
    return {label: float(np.nanmedian(v)) for label, v in rows.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=100 if FULL else 3)
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args(argv)
    start = pn.default_bench()
    report = {}
    for label, true in drives().items():
        t0 = time.perf_counter()
        # the recommended set of tests (docs/guide/calibration.md)
        recs = [recording(s, true) for s in RECORDINGS]
        cal = pn.calibrate(recs, bench=start, progress=False, figures=False)
        seconds = time.perf_counter() - t0
        print(f"\n## {label}: calibrated in {seconds:.0f} s (recordings included)")
        print(cal.summary())
        print("| parameter | true | fitted | error |\n|---|---|---|---|")
        for name in DEFAULT_FREE:
            want = _value_and_unit(true, name)[0]
            got = cal.estimates[name]["estimate"]
            print(f"| {name} | {want:.4g} | {got:.4g} | {100 * (got / want - 1):+.1f} % |")
        print(f"\nmedians over {args.seeds} noise seeds of the bench chain:\n")
        print("| scenario | metric | true drive | calibrated bench | difference | true "
              "drive, the next seeds (the medians' own spread) |")
        print("|---|---|---|---|---|---|")
        rows = []
        for scenario in SCENARIOS:
            a = campaign(scenario, true, args.seeds)
            b = campaign(scenario, cal.bench, args.seeds)
            c = campaign(scenario, true, args.seeds, first=args.seeds)
            for metric in METRICS:
                diff = (b[metric] / a[metric] - 1) if a[metric] else float("nan")
                floor = (c[metric] / a[metric] - 1) if a[metric] else float("nan")
                print(f"| {scenario} | {metric} | {a[metric]:.4g} | {b[metric]:.4g} | "
                      f"{100 * diff:+.1f} % | {c[metric]:.4g} ({100 * floor:+.1f} %) |")
                rows.append({"scenario": scenario, "metric": metric, "true": a[metric],
                             "calibrated": b[metric], "difference": diff,
                             "true_next_seeds": c[metric], "seed_spread": floor})
        report[label] = {"seconds": seconds, "estimates": cal.estimates, "predictions": rows}
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    main()
