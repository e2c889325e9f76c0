"""How pneumadrive measures an experiment (docs/MODEL.md section 8). Takes a Result only.

Static phases are the runs of samples with v_d = 0 that follow a move (the rest before
the first move is not a static phase of the experiment). Errors and drifts are taken
after a settling time from the phase's start.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.params import _q, _Section
from pneumadrive.results.result import Result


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


def _bursts(v, i0, i1, speed, still_samples, window):
    """Indices (from i0) of the samples of v[i0:i1] where |v|, averaged over ``window``
    samples (trailing; partial means at the start), rises above ``speed`` after at least
    ``still_samples`` samples below it. The running sums are sequential (a cumulative
    sum), so the means have the same bits in every process."""
    seg = v[i0:i1]
    if window > 1:
        c = np.cumsum(np.concatenate([[0.0], seg]))
        level = np.empty(seg.size)
        level[window - 1:] = (c[window:] - c[:-window]) / window
        head = min(window - 1, seg.size)  # a phase shorter than the window: partial means
        level[:head] = c[1:head + 1] / np.arange(1, head + 1)
    else:
        level = seg
    fast = np.flatnonzero(np.abs(level) > speed)
    # the samples below the speed just before each fast one
    still = np.diff(fast, prepend=-1) - 1
    return fast[still >= still_samples]


def detect_slips(t: np.ndarray, v: np.ndarray, i0: int, i1: int, speed: float,
                 still_samples: int, window: int = 1) -> list[float]:
    """Times where |v|, averaged over ``window`` samples (trailing), rises above ``speed``
    after ``still_samples`` samples below it: a velocity burst after a standstill, as
    found in measured signals."""
    return [float(x) for x in t[i0 + _bursts(v, i0, i1, float(speed), int(still_samples),
                                           int(window))]]


def _slips(result: Result, phases: list[tuple[int, int]], held: np.ndarray,
           correcting: np.ndarray, opt: MetricOptions):
    """Breakaways in static phases, from the plant's events, as (slips, micro-slips,
    settling slips, corrections). A slip lasts from its breakaway to the next stick (or
    the run's end); its travel is the largest distance from where it broke away. Held:
    the supervisor held the pressures at some sample of the slip (one that began before
    the switch and went on after it included). Settling: it broke away within the
    settling time under position control (the end of the move), not counted as a static
    slip. Corrections: it broke away while the supervisor was correcting the position on
    purpose (ctrl_mode 2, a knock): a controlled move, not a slip."""
    t, ts, y = result.t, result.sample_time, result["y"]
    n = t.size
    events = result.events
    slips, micro, settling, corrections = [], [], [], []
    if not phases:
        return slips, micro, settling, corrections
    sticks = np.array([e.t for e in events if e.kind == "stick"])
    # the phases are disjoint and in order: the one an event may fall in is the last
    # that starts at or before it (a search, not a scan: linear in a long run's events)
    starts = np.array([t[i0] for i0, _ in phases])
    ends = np.array([t[i1 - 1] for _, i1 in phases])
    for e in events:
        if e.kind not in ("breakaway+", "breakaway-"):
            continue
        q = int(np.searchsorted(starts, e.t, side="right")) - 1
        if q < 0 or not e.t < ends[q]:
            continue
        phase = phases[q]
        later = sticks[np.searchsorted(sticks, e.t, side="right"):]
        t_end = float(later[0]) if later.size else float(t[-1])
        i_b = min(int(e.t / ts), n - 1)
        i_e = min(int(np.ceil(t_end / ts - 1e-9)), n - 1)
        travel = float(np.max(np.abs(y[i_b:i_e + 1] - y[i_b])))
        # held[j]: the pressures held over [t_j, t_j+1), the intervals the slip overlaps
        was_held = bool(held[i_b:max(i_e, i_b + 1)].any())
        entry = {"t": round(e.t, 6), "direction": e.kind[-1], "travel_m": travel,
                 "duration_s": round(t_end - e.t, 6), "after_switch": was_held}
        if correcting[i_b]:
            corrections.append(entry)
        elif travel <= opt.slip_travel:
            micro.append(entry)
        elif not was_held and e.t < t[phase[0]] + opt.settling_time:
            settling.append(entry)
        else:
            slips.append(entry)
    return slips, micro, settling, corrections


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
    starts = np.array([i0 for i0, _ in phases], dtype=np.int64)
    out = []
    for j0, j1 in zip(edges[::2], edges[1::2]):
        q = int(np.searchsorted(starts, j0, side="right")) - 1  # disjoint, in order
        if q < 0 or not j0 < phases[q][1]:
            continue
        dist = np.abs(y[j0:min(j1 + 1, y.size)] - y[j0])
        far = np.flatnonzero(dist > opt.runaway_travel)
        if far.size:
            out.append({"t": round(float(t[j0 + far[0]]), 6), "travel_m": float(dist.max())})
    return out


def _statistics(t, y, y_m, y_d, v_d, p_p, p_n, f_a, phases, settle, m, lo, hi):
    """The max |y - y_d| and |y_m - y_d| while v_d != 0 (0 if it never is) and, per static
    phase [i0, i1) (statistics from j0 = i0 + settle): samples, sum |y - y_d|, sum
    |y_m - y_d|, the total variation per second of p_P and p_N averaged over m samples
    (its steps are (p[j+m] - p[j]) / m), their least-squares slopes, and the least
    distance of F_a to the band [lo, hi] (over the whole phase).

    NumPy passes over each phase's own samples: about 0.5 ms more a run than the compiled
    pass they replaced, which cost a first run 1.3 s to compile. The sums are NumPy's
    pairwise ones, whose grouping follows only the length: the same bits wherever the
    signals lie (a test), not the sequential ones' (round-off of 1e-13 relative)."""
    err, err_m = np.abs(y - y_d), np.abs(y_m - y_d)
    moving = v_d != 0.0
    dyn = float(np.max(err, where=moving, initial=0.0))
    dyn_m = float(np.max(err_m, where=moving, initial=0.0))
    stats = np.zeros((len(phases), 8))
    for q, (i0, i1) in enumerate(phases):
        f = f_a[i0:i1]  # min(hi - f) is hi - max(f) exactly: rounding is monotonic
        stats[q, 7] = min(hi - f.max(), f.min() - lo)
        j0 = min(i0 + settle, i1)
        n = i1 - j0
        if n < 2:
            continue
        stats[q, 0] = n
        stats[q, 1] = err[j0:i1].sum()
        stats[q, 2] = err_m[j0:i1].sum()
        tc = t[j0:i1] - t[j0:i1].sum() / n
        den = (tc * tc).sum()
        duration = t[i1 - 1] - t[j0]
        w = m if n >= m else 1
        for c, p in ((0, p_p), (1, p_n)):
            stats[q, 3 + c] = np.abs(p[j0 + w:i1] - p[j0:i1 - w]).sum() / w / duration
            ph = p[j0:i1]
            stats[q, 5 + c] = (tc * (ph - ph.sum() / n)).sum() / den
    return dyn, dyn_m, stats


def compute_metrics(result: Result, options: MetricOptions | None = None) -> dict:
    """The metrics of a closed-loop Result as a JSON-ready dict (SI units in the keys).

    Errors, on the measured position (``*_measured_m``: what a bench, and the paper,
    report) and on the true one: max_dynamic_error (max ``|y - y_d|`` while ``v_d != 0``),
    mean_static_error (mean ``|y - y_d|`` over static phases after the settling time).
    Slips, from the plant's friction mode (:func:`_slips`): slip_events (visible slips
    in static phases, each with its time, direction, travel and duration),
    micro_slip_events, settling_slip_events, correction_moves (the supervisor's knocks),
    slip_events_after_switch (the visible slips while the pressures were held); runaways
    (:func:`_runaways`); static_phases_without_slip and first_slip_after_stop_s (the
    run's first visible slip in a static phase, timed from that phase's stop; each
    phase's own in static_phases: how the paper describes Fig. 9); slip_events_detected
    (from the measured velocity only). pressure_drift_pa_per_s (worst static phase and
    chamber: total variation of the pressure, smoothed over ``smoothing`` s, per
    second), pressure_slope_pa_per_s (worst least-squares slope), min_stiction_margin_n
    (Eq. 13: distance of F_a to the nearest edge of the stiction band over static
    phases; negative means outside).

    A metric with no sample to take it from is null, never 0: the dynamic errors when
    the trajectory never moves, the static ones and the drifts when no static phase is
    longer than the settling time; ``static_metrics_missing`` then says why.
    """
    from pneumadrive.errors import expect

    expect(result, Result, "result")
    if options is not None:
        expect(options, MetricOptions, "options")
    opt = options or MetricOptions()
    for name in ("y_d", "v_d"):
        if name not in result.signals:
            raise ParameterError(f"metrics need a closed-loop Result (no signal {name!r})")
    t, ts = result.t, result.sample_time
    y_d = result["y_d"]
    y_m = result.signals.get("y_meas", result["y"])
    phases = static_phases(result)
    settle = int(round(opt.settling_time / ts))
    v_meas = result.signals.get("v_meas", result["v"])
    lo, hi = result.info.get("stiction_band", (-np.inf, np.inf))
    # the supervisor's pressure regulation (ctrl_mode 1) holds the pressures
    mode = result.signals.get("ctrl_mode", np.zeros(t.size))
    held = mode == 1
    slips, micro, settling, corrections = _slips(result, phases, held, mode == 2, opt)
    smooth_n = max(1, int(round(opt.smoothing / ts)))
    dyn, dyn_m, stats = _statistics(
        t, result["y"], y_m, y_d, result["v_d"], result["p_P"], result["p_N"],
        result["F_a"], phases, settle, smooth_n, float(lo), float(hi))
    detected, per_phase = [], []
    for (i0, i1), row in zip(phases, stats):
        t0, t1 = float(t[i0]), float(t[i1 - 1])
        found = detect_slips(t, v_meas, i0, i1, opt.detect_speed,
                             int(round(opt.detect_still / ts)),
                             max(1, int(round(opt.detect_window / ts))))
        detected += [{"t": round(x, 6)} for x in found]
        inside = [s["t"] for s in slips if t0 <= s["t"] < t1]
        entry = {"t_start": round(t0, 6), "t_end": round(t1, 6),
                 "slip_events": len(inside),
                 "first_slip_after_stop_s": round(min(inside) - t0, 6) if inside else None}
        if row[0]:
            entry["p_P_drift_pa_per_s"] = float(row[3])
            entry["p_N_drift_pa_per_s"] = float(row[4])
            entry["mean_error_m"] = float(row[1] / row[0])
            entry["mean_error_measured_m"] = float(row[2] / row[0])
        per_phase.append(entry)
    static = stats[:, 0].sum()
    margin = float(stats[:, 7].min()) if phases else np.inf
    # no sample to average: null with the reason, never a 0 that reads as a perfect hold
    why = None
    if not phases:
        why = "no static phase: the trajectory has no move followed by a rest"
    elif not static:
        longest = max(float(t[i1 - 1] - t[i0]) for i0, i1 in phases)
        why = (f"every static phase (the longest {longest:g} s) is shorter than "
               f"metrics.settling_time = {opt.settling_time:g} s plus two samples")
    moving = bool(np.any(result["v_d"] != 0.0))  # else there is no dynamic error to take
    out = {
        "max_dynamic_error_measured_m": float(dyn_m) if moving else None,
        "mean_static_error_measured_m": float(stats[:, 2].sum() / static) if static else None,
        "max_dynamic_error_m": float(dyn) if moving else None,
        "mean_static_error_m": float(stats[:, 1].sum() / static) if static else None,
        "static_metrics_missing": why,
        "slip_events": slips,
        "slip_events_after_switch": [s for s in slips if s["after_switch"]],
        "micro_slip_events": micro,
        "settling_slip_events": settling,
        "correction_moves": corrections,
        "runaways": _runaways(result, phases, held, opt),
        "slip_events_detected": detected,
        "pressure_drift_pa_per_s": float(stats[:, 3:5].max()) if static else None,
        "pressure_slope_pa_per_s": float(np.abs(stats[:, 5:7]).max()) if static else None,
        "min_stiction_margin_n": margin if np.isfinite(margin) else None,
        "static_phases": per_phase,
        "static_phases_without_slip": sum(e["slip_events"] == 0 for e in per_phase),
        # the run's first visible slip in a static phase, from that phase's stop
        "first_slip_after_stop_s": next((e["first_slip_after_stop_s"] for e in per_phase
                                         if e["first_slip_after_stop_s"] is not None), None),
        "settling_time_s": opt.settling_time,
    }
    out.update(_fault_metrics(result, y_d))
    return out


def _fault_metrics(result: Result, y_d: np.ndarray) -> dict:
    """What the faults did and what the guard saw (only in a run with faults or a guard):
    the faults, the largest true error after the first fault's start and at the end, and
    the guard's trip (its time and reason, or None)."""
    out = {}
    faults = result.info.get("faults")
    if faults:
        t = result.t
        first = min(f["start"] for f in faults)
        after = t >= first - 1e-9
        error = np.abs(result["y"] - y_d)
        out["faults"] = list(faults)
        out["max_error_after_fault_m"] = float(error[after].max()) if after.any() else None
        if not after.any():  # null with the reason, as the static metrics
            out["faults_missing"] = (f"the first fault starts at {first:g} s, after the "
                                     f"run's end at {float(t[-1]):g} s")
        out["final_error_m"] = float(error[-1])
        out["end_stop_impacts_after_fault"] = sum(
            e.t >= first for e in result.events_of("impact+", "impact-"))
    if "guard" in result.info:
        trip = result.info["guard"]
        if trip is not None:
            # how far the carriage went, and how fast, once the valves were in the safe state
            after = result.t >= trip["time_s"] - 1e-9
            y = result["y"][after]
            trip = {**trip, "travel_after_trip_m": float(np.abs(y - y[0]).max()),
                    "max_speed_after_trip_m_per_s": float(np.abs(result["v"][after]).max())}
        out["guard_trip"] = trip
    return out
