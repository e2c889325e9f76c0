"""Figures of a Result. Functions return a matplotlib Figure and never show it."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .params import Bench
from .result import Result


def plot_drive(result: Result, bench: Bench, *, title: str = "") -> Figure:
    """Six panels of a drive run: position, velocity, pressures, valve commands and spools,
    the applied force against the stiction band of Eq. 13, and the friction mode."""
    t = result.t
    fig = Figure(figsize=(10, 11), layout="constrained")
    axes = fig.subplots(6, 1, sharex=True)
    ax = axes[0]
    ax.plot(t, 1e3 * result["y"], color="C0")
    half = 1e3 * bench.cylinder.stroke / 2
    ax.axhline(half, color="0.5", lw=0.8, ls=":")
    ax.axhline(-half, color="0.5", lw=0.8, ls=":")
    ax.set_ylabel("y [mm]")
    axes[1].plot(t, 1e3 * result["v"], color="C0")
    axes[1].set_ylabel("v [mm/s]")
    ax = axes[2]
    ax.plot(t, result["p_P"] / 1e5, label="$p_P$")
    ax.plot(t, result["p_N"] / 1e5, label="$p_N$")
    ax.set_ylabel("p [bar]")
    ax.legend(loc="upper right", ncol=2, fontsize="small")
    ax = axes[3]
    ax.plot(t, result["u_P"], lw=0.8, label="$u_P$ command")
    ax.plot(t, result["u_N"], lw=0.8, label="$u_N$ command")
    ax.plot(t, result["x_P"], lw=0.8, ls="--", label="$u_P$ spool")
    ax.plot(t, result["x_N"], lw=0.8, ls="--", label="$u_N$ spool")
    ax.set_ylabel("u [V]")
    ax.legend(loc="upper right", ncol=4, fontsize="small")
    ax = axes[4]
    fr = bench.friction
    ax.axhspan(-fr.static_force_neg, fr.static_force_pos, color="C2", alpha=0.15,
               label="stiction band (Eq. 13)")
    ax.plot(t, result["F_a"], color="C3", lw=0.9, label="applied force $F_a$")
    ax.plot(t, result["F_f"], color="k", lw=0.8, ls="--", label="dry friction $F_f$")
    lim = 3 * max(fr.static_force_pos, fr.static_force_neg)
    lo, hi = np.min(result["F_a"]), np.max(result["F_a"])
    ax.set_ylim(max(lo, -lim) - 10, min(hi, lim) + 10)
    ax.set_ylabel("force [N]")
    ax.legend(loc="upper right", ncol=3, fontsize="small")
    ax = axes[5]
    ax.step(t, result["mode"], where="post", color="C4")
    ax.set_yticks([-1, 0, 1], ["slip -", "stick", "slip +"])
    ax.set_ylim(-1.4, 1.4)
    ax.set_xlabel("t [s]")
    for a in axes:
        a.grid(True, lw=0.3)
    for e in result.events_of("breakaway+", "breakaway-"):
        axes[5].axvline(e.t, color="C3", lw=0.4, alpha=0.5)
    if title:
        fig.suptitle(title)
    return fig
