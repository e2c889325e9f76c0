"""How pneumadrive measures an experiment (docs/MODEL.md section 8). Takes a Result only.

Static phases are the runs of samples with v_d = 0 that follow a move (the rest before
the first move is not a static phase of the experiment). Errors and drifts are taken
after a settling time from the phase's start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .errors import ParameterError
from .params import _q, _Section
from .result import Result


@dataclass(frozen=True)
class MetricOptions(_Section):
    """How an experiment is measured (the one place of these defaults).

    settling_time [s] before static-phase statistics. A detected slip is a measured
    speed, averaged over detect_window [s], above detect_speed [m/s] after at least
    detect_still [s] below it. Pressures are averaged over smoothing [s] for the drift.
    """

    section: ClassVar[str] = "metrics"
    settling_time: float = _q("s", 0.0, 1e6, doc="settling before static statistics",
                              default=0.5)
    detect_speed: float = _q("m/s", 0.0, 10.0, lo_open=True,
                             doc="speed of a detected slip", default=2e-3)
    detect_still: float = _q("s", 0.0, 1e3, doc="standstill before a detected slip",
                             default=0.05)
    detect_window: float = _q("s", 0.0, 1e3, doc="averaging window of the measured speed",
                              default=0.01)
    smoothing: float = _q("s", 0.0, 1e3, doc="smoothing of the pressures for the drift",
                          default=0.2)


def static_phases(result: Result) -> list[tuple[int, int]]:
    """Index ranges [i0, i1) of the static phases that follow a move."""
    still = result["v_d"] == 0.0
    edges = np.flatnonzero(np.diff(still.astype(np.int8)))
    starts = [i + 1 for i in edges if still[i + 1]]
    phases = []
    for i0 in starts:
        i1 = i0 + int(np.argmin(still[i0:])) if not still[i0:].all() else still.size
        phases.append((i0, i1))
    return phases


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    if n <= 1 or x.size < n:
        return x
    return np.convolve(x, np.ones(n) / n, mode="valid")


def detect_slips(t: np.ndarray, v: np.ndarray, i0: int, i1: int, speed: float,
                 still_samples: int, window: int = 1) -> list[float]:
    """Times where |v|, averaged over ``window`` samples (trailing), rises above ``speed``
    after ``still_samples`` samples below it: a velocity burst after a standstill, as
    found in measured signals."""
    seg = np.abs(v[i0:i1])
    if window > 1:
        c = np.cumsum(np.concatenate([[0.0], v[i0:i1]]))
        avg = np.empty(seg.size)
        avg[window - 1:] = (c[window:] - c[:-window]) / window
        head = min(window - 1, seg.size)  # a phase shorter than the window: partial means
        avg[:head] = c[1:head + 1] / np.arange(1, head + 1)
        seg = np.abs(avg)
    fast = np.flatnonzero(seg > speed)
    # the samples below the speed just before each fast one
    still = np.diff(fast, prepend=-1) - 1
    return [float(x) for x in t[i0 + fast[still >= still_samples]]]


def compute_metrics(result: Result, options: MetricOptions | None = None) -> dict:
    """The metrics of a closed-loop Result as a JSON-ready dict (SI units in the keys).

    Keys: max_dynamic_error_m, mean_static_error_m, slip_events (breakaways in static
    phases, from the plant's friction mode), slip_events_after_switch (those while the
    switching law held the pressures), slip_events_detected (from the measured
    velocity only),
    pressure_drift_pa_per_s (worst static phase and chamber: total variation of the
    pressure, smoothed over ``smoothing`` s, per second), pressure_slope_pa_per_s (worst
    linear-fit slope), min_stiction_margin_n (Eq. 13: distance of F_a to the nearest
    edge of the stiction band over static phases; negative means outside). The errors
    use the true position; with a measurement chain, ``*_measured`` keys give the errors
    of the measured position, which is what a bench (and the paper) reports.
    """
    opt = options or MetricOptions()
    for name in ("y_d", "v_d"):
        if name not in result.signals:
            raise ParameterError(f"metrics need a closed-loop Result (no signal {name!r})")
    t, ts = result.t, result.sample_time
    err = result["y"] - result["y_d"]
    moving = result["v_d"] != 0.0
    phases = static_phases(result)
    settle = int(round(opt.settling_time / ts))
    v_meas = result.signals.get("v_meas", result["v"])
    lo, hi = result.info.get("stiction_band", (-np.inf, np.inf))
    static_err, drift, slope, margin = [], 0.0, 0.0, np.inf
    slips, detected, per_phase = [], [], []
    breakaways = [e for e in result.events if e.kind in ("breakaway+", "breakaway-")]
    # the supervisor's pressure regulation (ctrl_mode 1) holds the pressures
    held = result.signals.get("ctrl_mode", np.zeros(t.size)) == 1
    smooth_n = max(1, int(round(opt.smoothing / ts)))
    for i0, i1 in phases:
        t0, t1 = t[i0], t[i1 - 1]
        phase_slips = [{"t": round(e.t, 6), "direction": e.kind[-1],
                        "after_switch": bool(held[min(int(e.t / ts), held.size - 1)])}
                       for e in breakaways if t0 <= e.t < t1]
        slips += phase_slips
        found = detect_slips(t, v_meas, i0, i1, opt.detect_speed,
                             int(round(opt.detect_still / ts)),
                             max(1, int(round(opt.detect_window / ts))))
        detected += [{"t": round(x, 6)} for x in found]
        j0 = min(i0 + settle, i1)
        entry = {"t_start": round(float(t0), 6), "t_end": round(float(t[i1 - 1]), 6),
                 "slip_events": len(phase_slips)}
        if i1 - j0 >= 2:
            static_err.append(np.abs(err[j0:i1]))
            duration = t[i1 - 1] - t[j0]
            for name in ("p_P", "p_N"):
                p = result[name][j0:i1]
                tv = float(np.sum(np.abs(np.diff(_smooth(p, smooth_n))))) / duration
                fit = float(np.polyfit(t[j0:i1] - t[j0], p, 1)[0])
                drift, slope = max(drift, tv), max(slope, abs(fit))
                entry[f"{name}_drift_pa_per_s"] = tv
            entry["mean_error_m"] = float(np.mean(np.abs(err[j0:i1])))
        f_a = result["F_a"][i0:i1]
        margin = min(margin, float(np.min(np.minimum(hi - f_a, f_a - lo))))
        per_phase.append(entry)
    out = {
        "max_dynamic_error_m": float(np.max(np.abs(err[moving]))) if moving.any() else 0.0,
        "mean_static_error_m": float(np.mean(np.concatenate(static_err))) if static_err else 0.0,
        "slip_events": slips,
        "slip_events_after_switch": [s for s in slips if s["after_switch"]],
        "slip_events_detected": detected,
        "pressure_drift_pa_per_s": drift,
        "pressure_slope_pa_per_s": slope,
        "min_stiction_margin_n": margin if np.isfinite(margin) else None,
        "static_phases": per_phase,
        "settling_time_s": opt.settling_time,
    }
    if "y_meas" in result.signals:
        err_m = result["y_meas"] - result["y_d"]
        out["max_dynamic_error_measured_m"] = (float(np.max(np.abs(err_m[moving])))
                                               if moving.any() else 0.0)
        parts = [np.abs(err_m[min(i0 + settle, i1):i1]) for i0, i1 in phases]
        parts = [p for p in parts if p.size]
        out["mean_static_error_measured_m"] = float(np.mean(np.concatenate(parts))) if parts else 0.0
    return out
