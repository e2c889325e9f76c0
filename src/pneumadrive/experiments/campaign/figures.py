"""Figures of a campaign's table: each metric against each swept parameter, with its
spread, and histograms over the noise seeds. Functions return Figures, never show them."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

METRICS = (("max_dynamic_error_measured_m", 1e3, "max dynamic error, measured [mm]"),
           ("mean_static_error_measured_m", 1e3, "mean static error, measured [mm]"),
           ("slip_events", 1.0, "slips in static phases"),
           ("slip_events_after_switch", 1.0, "slips while held"),
           ("runaways", 1.0, "runaways while held"),
           ("pressure_drift_pa_per_s", 1e-3, "pressure drift [kPa/s]"))


def _shown(table):
    return [(k, s, label) for k, s, label in METRICS if k in table.columns]


def plot_against(table, parameter: str, *, title: str = "") -> Figure:
    """Each metric against ``parameter``: every run, the median and the 2.5-97.5 % band."""
    ok = table[table["status"] == "ok"]
    shown = _shown(ok)
    fig = Figure(figsize=(7, 2.1 * len(shown) + 0.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(len(shown), 1, sharex=True))
    x = ok[parameter].astype(float)
    values = np.sort(x.unique())
    for ax, (key, scale, label) in zip(axes, shown):
        y = ok[key].astype(float) * scale
        ax.plot(x, y, ".", color="0.6", ms=3, label="runs")
        grouped = [y[x == v] for v in values]
        ax.plot(values, [g.median() for g in grouped], "-o", color="C0", ms=3, label="median")
        ax.fill_between(values, [g.quantile(0.025) for g in grouped],
                        [g.quantile(0.975) for g in grouped], color="C0", alpha=0.2,
                        label="2.5-97.5 %")
        ax.set_ylabel(label, fontsize="small")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize="x-small", ncol=3)
    axes[-1].set_xlabel(parameter)
    fig.suptitle(title or f"{len(ok)} runs against {parameter}", fontsize="medium")
    return fig


def plot_histograms(table, *, title: str = "") -> Figure:
    """Histograms of each metric over the runs (the spread over noise seeds)."""
    ok = table[table["status"] == "ok"]
    shown = _shown(ok)
    fig = Figure(figsize=(3.2 * len(shown), 2.8), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(shown)))
    for ax, (key, scale, label) in zip(axes, shown):
        y = ok[key].astype(float) * scale
        discrete = key.startswith("slip_events") or key == "runaways"
        bins = np.arange(y.min() - 0.5, y.max() + 1.5) if discrete else 20
        ax.hist(y, bins=bins, color="C0", alpha=0.8)
        ax.axvline(y.median(), color="k", lw=1, ls="--")
        ax.set_xlabel(label, fontsize="small")
    axes[0].set_ylabel("runs")
    fig.suptitle(title or f"{len(ok)} runs", fontsize="medium")
    return fig
