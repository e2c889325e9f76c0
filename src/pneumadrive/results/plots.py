"""Figures of a Result. Functions return a matplotlib Figure and never show it."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure

from pneumadrive.results.result import bucket_extremes

if TYPE_CHECKING:  # Result.plot() calls these: a type here, no import at run time
    from pneumadrive.params import Bench
    from pneumadrive.results.result import Result

# a line of more samples than this is drawn through its envelope (see _thin): about
# one bucket per pixel column of a figure 10 inches wide at 100 dpi
MAX_POINTS = 1000


def _thin(t: np.ndarray, y: np.ndarray, points: int = MAX_POINTS):
    """(t, y) of at most about 2 ``points`` samples that draw like the full line: in each
    of ``points`` buckets of consecutive samples, its lowest and its highest, in time
    order, so that a spike of one sample still shows. Short lines are returned as they
    are."""
    y = np.asarray(y)
    n = y.size
    if n <= 2 * points:
        return t, y
    idx = bucket_extremes(y, points)
    return t[idx], y[idx]


# The per-run figures use plain signal names (no mathtext: its parser costs 0.15 s of a
# run's first figure) and fixed margins (constrained layout measures every text twice:
# 0.35 s of a figure of seven panels)
def _margins(fig: Figure, title: str) -> None:
    height = fig.get_figheight()
    fig.subplots_adjust(left=0.085, right=0.985, bottom=0.5 / height, hspace=0.12,
                        top=1.0 - (0.45 if title else 0.2) / height)
    if title:
        fig.suptitle(title, y=1.0 - 0.12 / height, va="top")


def _time_grid(axes) -> None:
    """Panels over one time axis: all take the lowest panel's time limits; the lowest
    keeps its ticks and labels, the others draw its vertical grid lines as one collection
    each and have no x ticks of their own (a panel's unseen tick objects cost 15 ms of
    drawing; with matplotlib's sharex the panels would share one tick locator)."""
    from matplotlib import rcParams
    from matplotlib.ticker import NullLocator

    for a in axes:
        a.grid(True, lw=0.3)
    lo = min(a.get_xlim()[0] for a in axes)
    hi = max(a.get_xlim()[1] for a in axes)
    for a in axes:
        a.set_xlim(lo, hi)
    xs = axes[-1].get_xticks()
    xs = xs[(xs >= lo) & (xs <= hi)]
    for a in axes[:-1]:
        a.xaxis.set_major_locator(NullLocator())
        a.vlines(xs, 0.0, 1.0, transform=a.get_xaxis_transform(), lw=0.3,
                 color=rcParams["grid.color"], alpha=rcParams["grid.alpha"], zorder=0.5)


def plot_drive(result: Result, bench: Bench, *, title: str = "") -> Figure:
    """Six panels of a drive run: position, velocity, pressures, valve commands and spools,
    the applied force against the stiction band of Eq. 13, and the friction mode."""
    from pneumadrive.errors import expect
    from pneumadrive.params import Bench as _Bench
    from pneumadrive.results.result import Result as _Result

    expect(result, _Result, "result")
    expect(bench, _Bench, "bench")
    t = result.t
    fig = Figure(figsize=(10, 11))
    axes = fig.subplots(6, 1)  # one time axis: see _time_grid
    ax = axes[0]
    ax.plot(*_thin(t, 1e3 * result["y"]), color="C0")
    half = 1e3 * bench.cylinder.stroke / 2
    ax.axhline(half, color="0.5", lw=0.8, ls=":")
    ax.axhline(-half, color="0.5", lw=0.8, ls=":")
    ax.set_ylabel("y [mm]")
    axes[1].plot(*_thin(t, 1e3 * result["v"]), color="C0")
    axes[1].set_ylabel("v [mm/s]")
    ax = axes[2]
    ax.plot(*_thin(t, result["p_P"] / 1e5), label="p_P")
    ax.plot(*_thin(t, result["p_N"] / 1e5), label="p_N")
    ax.set_ylabel("p [bar]")
    ax.legend(loc="upper right", ncol=2, fontsize="small")
    ax = axes[3]
    ax.plot(*_thin(t, result["u_P"]), lw=0.8, label="u_P command")
    ax.plot(*_thin(t, result["u_N"]), lw=0.8, label="u_N command")
    ax.plot(*_thin(t, result["x_P"]), lw=0.8, ls="--", label="u_P spool")
    ax.plot(*_thin(t, result["x_N"]), lw=0.8, ls="--", label="u_N spool")
    ax.set_ylabel("u [V]")
    ax.legend(loc="upper right", ncol=4, fontsize="small")
    ax = axes[4]
    fr = bench.friction
    ax.axhspan(-fr.static_force_neg, fr.static_force_pos, color="C2", alpha=0.15,
               label="stiction band (Eq. 13)")
    ax.plot(*_thin(t, result["F_a"]), color="C3", lw=0.9, label="applied force F_a")
    ax.plot(*_thin(t, result["F_f"]), color="k", lw=0.8, ls="--", label="dry friction F_f")
    lim = 3 * max(fr.static_force_pos, fr.static_force_neg)
    lo, hi = np.min(result["F_a"]), np.max(result["F_a"])
    ax.set_ylim(max(lo, -lim) - 10, min(hi, lim) + 10)
    ax.set_ylabel("force [N]")
    ax.legend(loc="upper right", ncol=3, fontsize="small")
    ax = axes[5]
    ax.step(*_thin(t, result["mode"]), where="post", color="C4")
    ax.set_yticks([-1, 0, 1], ["slip -", "stick", "slip +"])
    ax.set_ylim(-1.4, 1.4)
    ax.set_xlabel("t [s]")
    for e in result.events_of("breakaway+", "breakaway-"):
        axes[5].axvline(e.t, color="C3", lw=0.4, alpha=0.5)
    _time_grid(axes)
    _margins(fig, title)
    return fig


def _experiment_canvas():
    """The empty figure and panels of :func:`plot_experiment` (45 ms to build: the
    drawing process builds the next one while it waits for data)."""
    fig = Figure(figsize=(10, 13))
    return fig, fig.subplots(7, 1)  # one time axis: see _time_grid


def plot_experiment(result: Result, *, title: str = "", metrics: dict | None = None,
                    _canvas=None) -> Figure:
    """The panels of the paper's Fig. 9/10: position and desired position, position
    error, p_P and p_N with their desired values (while regulated), u_P and u_N, the
    friction force against the stiction band (Eq. 13), and the controller's mode.

    Visible slips in static phases are red lines; with ``metrics`` (of
    :func:`pneumadrive.compute_metrics`), runaways are marked on the error panel."""
    from pneumadrive.errors import expect
    from pneumadrive.results.result import Result as _Result

    expect(result, _Result, "result")
    t = result.t
    if metrics is None:
        from pneumadrive.results.metrics import compute_metrics

        metrics = compute_metrics(result)
    fig, axes = _canvas if _canvas is not None else _experiment_canvas()
    ax = axes[0]
    ax.plot(*_thin(t, 1e3 * result["y_d"]), color="0.4", lw=1.2, ls="--", label="y_d")
    ax.plot(*_thin(t, 1e3 * result["y"]), color="C0", lw=1.0, label="y")
    ax.set_ylabel("position [mm]")
    ax.legend(loc="upper right", ncol=2, fontsize="small")
    ax = axes[1]
    if "y_meas" in result.signals and result.info.get("sensors", "ideal") != "ideal":
        ax.plot(*_thin(t, 1e3 * (result["y_meas"] - result["y_d"])), color="0.6", lw=0.5,
                label="measured y_meas - y_d")
    ax.plot(*_thin(t, 1e3 * (result["y"] - result["y_d"])), color="C0", lw=0.8,
            label="true y - y_d")
    ax.axhline(0.0, color="0.5", lw=0.6)
    for i, run in enumerate(metrics.get("runaways", [])):
        ax.axvline(run["t"], color="C1", lw=1.5,
                   label="runaway while held" if i == 0 else None)
        ax.annotate(f"runaway {1e3 * run['travel_m']:.1f} mm", (run["t"], 0.0),
                    xytext=(4, 12), textcoords="offset points", color="C1", fontsize="small")
    ax.set_ylabel("error [mm]")
    ax.legend(loc="upper right", ncol=2, fontsize="small")
    regulated = result["ctrl_mode"] == 1
    for ax, name in ((axes[2], "p_P"), (axes[3], "p_N")):
        ax.plot(*_thin(t, result[name] / 1e5), color="C0" if name == "p_P" else "C1", lw=0.9,
                label=name)
        ref = np.where(regulated, result[f"{name}_d"], np.nan) / 1e5  # drawn where regulated
        ax.plot(*_thin(t, ref), color="k", lw=1.0, ls="--",
                label=f"{name}_d (held)")
        ax.set_ylabel(f"{name} [bar]")
        ax.legend(loc="upper right", ncol=2, fontsize="small")
    ax = axes[4]
    ax.plot(*_thin(t, result["u_P"]), lw=0.7, label="u_P")
    ax.plot(*_thin(t, result["u_N"]), lw=0.7, label="u_N")
    ax.set_ylabel("u [V]")
    ax.legend(loc="upper right", ncol=2, fontsize="small")
    ax = axes[5]
    lo, hi = result.info["stiction_band"]
    ax.axhspan(lo, hi, color="C2", alpha=0.15, label="stiction band (Eq. 13)")
    ax.plot(*_thin(t, result["F_a"]), color="C3", lw=0.8, label="applied force F_a")
    ax.plot(*_thin(t, result["F_f"]), color="k", lw=0.7, ls="--", label="dry friction F_f")
    lim = 3 * max(abs(lo), abs(hi))
    ax.set_ylim(max(np.min(result["F_a"]), -lim) - 10, min(np.max(result["F_a"]), lim) + 10)
    ax.set_ylabel("force [N]")
    ax.legend(loc="upper right", ncol=3, fontsize="small")
    ax = axes[6]
    mode = result["ctrl_mode"]
    guarded = bool(np.any(mode == -1.0))  # the guard's safe state (faults.guard)
    ax.step(*_thin(t, np.where(mode == -1.0, -0.55, mode)), where="post", color="C4",
            label="controller")
    ax.step(*_thin(t, 0.5 * result["mode"] - 1.6), where="post", color="C3", lw=0.8,
            label="friction (stick at -1.6)")
    ticks = [(-2.1, "slip -"), (-1.6, "stick"), (-1.1, "slip +"), (0, "position"),
             (1, "pressure"), (2, "correcting")] + ([(-0.55, "guard")] if guarded else [])
    ax.set_yticks([v for v, _ in ticks], [n for _, n in ticks])
    ax.set_ylim(-2.4, 2.4 if np.any(result["ctrl_mode"] == 2) else 1.4)
    ax.legend(loc="upper right", ncol=2, fontsize="small")
    ax.set_xlabel("t [s]")
    for a in axes:
        for slip in metrics.get("slip_events", []):
            a.axvline(slip["t"], color="C3", lw=0.5, alpha=0.35)
    # injected faults and the guard's trip (pneumadrive.faults), on every panel
    faults = result.info.get("faults") or []
    trip = result.info.get("guard")
    for a in axes:
        for f in faults:
            a.axvline(f["start"], color="k", lw=1.0, ls=":")
        if trip:
            a.axvline(trip["time_s"], color="C4", lw=1.0, ls="--")
    for f in faults:
        axes[0].annotate(f"{f['target']} {f['shape']}", (f["start"], 1.0),
                         xycoords=("data", "axes fraction"), xytext=(3, -12),
                         textcoords="offset points", fontsize="small")
    if trip:
        axes[1].annotate(f"guard: {trip['reason']}", (trip["time_s"], 0.0),
                         xycoords=("data", "axes fraction"), xytext=(3, 4),
                         textcoords="offset points", fontsize="small", color="C4")
    _time_grid(axes)
    _margins(fig, title)
    return fig


def plot_identification(model, data) -> Figure:
    """Like the paper's Fig. 5: leakage phi(p) and the gains psi+(p), psi-(p), measured
    (points) and fitted (degree-5 polynomials, with R^2)."""
    p = data.p
    fine = np.linspace(model.p_low, model.p_high, 400)
    zero = int(np.flatnonzero(data.u == 0.0)[0])
    fig = Figure(figsize=(12, 4), layout="constrained")
    axes = fig.subplots(1, 3)
    ax = axes[0]
    ax.plot(p / 1e5, 1e3 * data.q[zero], "o", ms=3, label="characteristic, u = 0")
    ax.plot(fine / 1e5, 1e3 * model.leakage(fine), "-", label=f"fit, $R^2$ = {model.r2['phi']:.4f}")
    ax.set_title(r"(a) leakage $\varphi(p)$")
    ax.set_ylabel("[g/s]")
    for ax, sign, key, label in ((axes[1], 1, "psi+", r"(b) $\psi(p, u > 0)$"),
                                 (axes[2], -1, "psi-", r"(c) $\psi(p, u < 0)$")):
        mask = data.u > 0 if sign > 0 else data.u < 0
        slopes = (data.q[mask] - data.q[zero]) / data.u[mask][:, None]
        for row in slopes:
            ax.plot(p / 1e5, 1e3 * row, ".", ms=2, color="C0", alpha=0.5)
        ax.plot(fine / 1e5, 1e3 * model.gain(fine, sign), "-", color="C1",
                label=f"fit, $R^2$ = {model.r2[key]:.4f}")
        ax.set_title(label)
        ax.set_ylabel("[g/(s V)]")
    for ax in axes:
        ax.set_xlabel("p [bar]")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize="small")
    fig.suptitle("Control model identified from the static characteristic (degree 5)")
    return fig


def plot_result(result: Result, *, title: str = "") -> Figure:
    """Position, velocity, pressures, commands and friction mode of any Result."""
    t = result.t
    panels = [("y", 1e3, "y [mm]"), ("v", 1e3, "v [mm/s]"), (("p_P", "p_N"), 1e-5, "p [bar]"),
              (("u_P", "u_N"), 1.0, "u [V]"), ("mode", 1.0, "friction mode")]
    fig = Figure(figsize=(10, 8))
    axes = fig.subplots(len(panels), 1)  # one time axis: see _time_grid
    for ax, (names, scale, label) in zip(axes, panels):
        for name in (names,) if isinstance(names, str) else names:
            ax.plot(*_thin(t, scale * result[name]), lw=0.8, label=name)
        ax.set_ylabel(label)
        if not isinstance(names, str):
            ax.legend(loc="upper right", fontsize="small", ncol=2)
    axes[-1].set_xlabel("t [s]")
    _time_grid(axes)
    _margins(fig, title)
    return fig
