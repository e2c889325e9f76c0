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
    A slip is visible above slip_travel [m] (the potentiometer's 10 um precision), a
    micro-slip below; a hold whose carriage leaves y_stop by more than runaway_travel [m]
    (the paper's eps1) is a runaway.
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
    slip_travel: float = _q("m", 0.0, 1.0, doc="travel above which a slip is visible",
                            default=1e-5)
    runaway_travel: float = _q("m", 0.0, 1.0, lo_open=True,
                               doc="travel from y_stop while held that makes a runaway",
                               default=0.3e-3)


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


def _slips(result: Result, phases: list[tuple[int, int]], held: np.ndarray,
           opt: MetricOptions) -> tuple[list[dict], list[dict], list[dict]]:
    """Breakaways in static phases, from the plant's events, as (slips, micro-slips,
    settling slips). A slip lasts from its breakaway to the next stick (or the run's
    end); its travel is the largest distance from where it broke away. Held: the
    supervisor held the pressures at some sample of the slip (one that began before the
    switch and went on after it included). Settling: it broke away within the settling
    time under position control (the end of the move), not counted as a static slip."""
    t, ts, y = result.t, result.sample_time, result["y"]
    n = t.size
    events = result.events
    slips, micro, settling = [], [], []
    if not phases:
        return slips, micro, settling
    sticks = np.array([e.t for e in events if e.kind == "stick"])
    for e in events:
        if e.kind not in ("breakaway+", "breakaway-"):
            continue
        phase = next(((i0, i1) for i0, i1 in phases if t[i0] <= e.t < t[i1 - 1]), None)
        if phase is None:
            continue
        later = sticks[np.searchsorted(sticks, e.t, side="right"):]
        t_end = float(later[0]) if later.size else float(t[-1])
        i_b = min(int(e.t / ts), n - 1)
        i_e = min(int(np.ceil(t_end / ts - 1e-9)), n - 1)
        travel = float(np.max(np.abs(y[i_b:i_e + 1] - y[i_b])))
        # held[j]: the pressures held over [t_j, t_j+1), the intervals the slip overlaps
        was_held = bool(held[i_b:max(i_e, i_b + 1)].any())
        entry = {"t": round(e.t, 6), "direction": e.kind[-1], "travel_m": travel,
                 "duration_s": round(t_end - e.t, 6), "after_switch": was_held}
        if travel <= opt.slip_travel:
            micro.append(entry)
        elif not was_held and e.t < t[phase[0]] + opt.settling_time:
            settling.append(entry)
        else:
            slips.append(entry)
    return slips, micro, settling


def _runaways(result: Result, phases: list[tuple[int, int]], held: np.ndarray,
              opt: MetricOptions) -> list[dict]:
    """Holds (runs of samples with the pressures held) that begin in a static phase and
    in which the true position leaves y_stop, where it was at the hold's first sample, by
    more than ``runaway_travel``, up to the sample where the hold ends (a switch back,
    such as eps_back, included): {t (first sample beyond), travel_m (largest)}."""
    if not held.any():
        return []
    t, y = result.t, result["y"]
    edges = np.flatnonzero(np.diff(np.concatenate([[0], held.astype(np.int8), [0]])))
    out = []
    for j0, j1 in zip(edges[::2], edges[1::2]):
        if not any(i0 <= j0 < i1 for i0, i1 in phases):
            continue
        dist = np.abs(y[j0:min(j1 + 1, y.size)] - y[j0])
        far = np.flatnonzero(dist > opt.runaway_travel)
        if far.size:
            out.append({"t": round(float(t[j0 + far[0]]), 6), "travel_m": float(dist.max())})
    return out


def _slope(t: np.ndarray, p: np.ndarray) -> float:
    """Least-squares slope of p(t). Sums, not a BLAS dot product: the same bits in every
    process (a dot product's rounding may depend on where the arrays lie in memory)."""
    tc = t - t.mean()
    return float(np.sum(tc * (p - p.mean())) / np.sum(tc * tc))


def compute_metrics(result: Result, options: MetricOptions | None = None) -> dict:
    """The metrics of a closed-loop Result as a JSON-ready dict (SI units in the keys).

    Errors, on the measured position (``*_measured_m``: what a bench, and the paper,
    report) and on the true one: max_dynamic_error (max |y - y_d| while v_d != 0),
    mean_static_error (mean |y - y_d| over static phases after the settling time).
    Slips, from the plant's friction mode (:func:`_slips`): slip_events (visible slips
    in static phases, each with its time, direction, travel and duration),
    micro_slip_events, settling_slip_events, slip_events_after_switch (the visible slips
    while the pressures were held); runaways (:func:`_runaways`); slip_events_detected
    (from the measured velocity only). pressure_drift_pa_per_s (worst static phase and
    chamber: total variation of the pressure, smoothed over ``smoothing`` s, per
    second), pressure_slope_pa_per_s (worst least-squares slope), min_stiction_margin_n
    (Eq. 13: distance of F_a to the nearest edge of the stiction band over static
    phases; negative means outside).
    """
    opt = options or MetricOptions()
    for name in ("y_d", "v_d"):
        if name not in result.signals:
            raise ParameterError(f"metrics need a closed-loop Result (no signal {name!r})")
    t, ts = result.t, result.sample_time
    y_d = result["y_d"]
    err = np.abs(result["y"] - y_d)
    err_m = np.abs(result.signals.get("y_meas", result["y"]) - y_d)
    moving = result["v_d"] != 0.0
    phases = static_phases(result)
    settle = int(round(opt.settling_time / ts))
    v_meas = result.signals.get("v_meas", result["v"])
    lo, hi = result.info.get("stiction_band", (-np.inf, np.inf))
    # the supervisor's pressure regulation (ctrl_mode 1) holds the pressures
    held = result.signals.get("ctrl_mode", np.zeros(t.size)) == 1
    slips, micro, settling = _slips(result, phases, held, opt)
    smooth_n = max(1, int(round(opt.smoothing / ts)))
    static = np.zeros(t.size, dtype=bool)
    drift, slope, margin = 0.0, 0.0, np.inf
    detected, per_phase = [], []
    f_a_all = result["F_a"]
    for i0, i1 in phases:
        t0, t1 = float(t[i0]), float(t[i1 - 1])
        found = detect_slips(t, v_meas, i0, i1, opt.detect_speed,
                             int(round(opt.detect_still / ts)),
                             max(1, int(round(opt.detect_window / ts))))
        detected += [{"t": round(x, 6)} for x in found]
        j0 = min(i0 + settle, i1)
        entry = {"t_start": round(float(t0), 6), "t_end": round(float(t1), 6),
                 "slip_events": int(sum(t0 <= s["t"] < t1 for s in slips))}
        if i1 - j0 >= 2:
            static[j0:i1] = True
            duration = t[i1 - 1] - t[j0]
            for name in ("p_P", "p_N"):
                p = result[name][j0:i1]
                # total variation of the moving average: its steps are (p[j+n] - p[j]) / n
                m = smooth_n if p.size >= smooth_n else 1
                tv = float(np.sum(np.abs(p[m:] - p[:-m])) / m / duration)
                drift, slope = max(drift, tv), max(slope, abs(_slope(t[j0:i1], p)))
                entry[f"{name}_drift_pa_per_s"] = tv
            entry["mean_error_m"] = float(np.mean(err[j0:i1]))
            entry["mean_error_measured_m"] = float(np.mean(err_m[j0:i1]))
        f_a = f_a_all[i0:i1]
        margin = min(margin, float(np.min(np.minimum(hi - f_a, f_a - lo))))
        per_phase.append(entry)
    return {
        "max_dynamic_error_measured_m": float(np.max(err_m[moving])) if moving.any() else 0.0,
        "mean_static_error_measured_m": float(np.mean(err_m[static])) if static.any() else 0.0,
        "max_dynamic_error_m": float(np.max(err[moving])) if moving.any() else 0.0,
        "mean_static_error_m": float(np.mean(err[static])) if static.any() else 0.0,
        "slip_events": slips,
        "slip_events_after_switch": [s for s in slips if s["after_switch"]],
        "micro_slip_events": micro,
        "settling_slip_events": settling,
        "runaways": _runaways(result, phases, held, opt),
        "slip_events_detected": detected,
        "pressure_drift_pa_per_s": drift,
        "pressure_slope_pa_per_s": slope,
        "min_stiction_margin_n": margin if np.isfinite(margin) else None,
        "static_phases": per_phase,
        "settling_time_s": opt.settling_time,
    }
