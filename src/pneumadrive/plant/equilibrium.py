"""Rest states of the drive from its static characteristic (at T_S)."""

from __future__ import annotations

from pneumadrive._roots import brentq
from pneumadrive.errors import ParameterError
from pneumadrive.params import Bench
from pneumadrive.plant.drive import characteristic


def _zero_flow_pressure(q, u, lo, hi):
    """The pressure where q_m(u, p) = 0 (q_m falls with p), within [lo, hi]."""
    f = lambda p: float(q(u, p))  # noqa: E731
    if f(lo) <= 0.0:
        return lo
    if f(hi) >= 0.0:
        return hi
    return brentq(f, lo, hi, xtol=1e-6)


def leakage_equilibrium(bench: Bench) -> float:
    """The pressure [Pa] where a centred valve's leakage phi(p) = q_m(0, p) is zero."""
    q = characteristic(bench)
    return _zero_flow_pressure(q, 0.0, bench.supply.exhaust_pressure, bench.supply.supply_pressure)


def rest_pressures(bench: Bench) -> tuple[float, float, float]:
    """(p_P, p_N, u): the rest of the drive under a push-pull command u = u_P = -u_N [V].

    Both chambers are at zero flow, q_m(u, p_P) = q_m(-u, p_N) = 0, and the applied
    force vanishes, S_P p_P - S_N p_N - F_ext = 0: the state a position loop settles
    to at rest, and the "rest pressures" the switching law starts from.
    """
    from pneumadrive.errors import expect

    expect(bench, Bench, "bench")
    q = characteristic(bench)
    lo, hi = bench.supply.exhaust_pressure, bench.supply.supply_pressure
    c = bench.cylinder

    def pressures(u):
        return _zero_flow_pressure(q, u, lo, hi), _zero_flow_pressure(q, -u, lo, hi)

    def force(u):
        p_p, p_n = pressures(u)
        return c.area_p * p_p - c.area_n * p_n - bench.external_force

    lim = bench.valve.command_limit
    if force(-lim) * force(lim) > 0:
        raise ParameterError("the drive has no rest state with zero applied force within "
                             f"+-{lim:g} V (check the external load and the pressures)")
    u = brentq(force, -lim, lim, xtol=1e-12)
    p_p, p_n = pressures(u)
    return p_p, p_n, u
