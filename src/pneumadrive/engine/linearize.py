"""The drive linearised about an operating point, for linear design (python-control).

An operating point (:func:`trim`) is a steady state of the plant's right-hand side: the
carriage sliding at a constant velocity, or stuck, with both chambers' pressures
constant and the spools at rest at the commands that hold them there. Sliding, the
applied force balances the friction and the viscous force (one pressure given, the other
solved; the position changes, slowly, through the volumes, and the linear model is
about that motion); stuck, the pressures are any whose applied force stays inside the
stiction band, and the carriage does not move at all for small inputs: the linear model
says so (its position and velocity do not respond).

:func:`linearize` differentiates the compiled right-hand side (the plant module's
``rates``, the plug-ins' kernels as the loop runs them) by central differences with one
Richardson extrapolation, at the point, in the friction mode of the point. In polytropic
chambers the temperature follows the pressure (Eq. 2), so the temperature states are not
states of the linear model: a pressure's perturbation carries its temperature's. The
valves' hysteresis (a play) and the end stops are not smooth and are left out; so is the
measurement chain (the outputs are the true states).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.plant.state import (PN, PP, SLIP_NEG, SLIP_POS, STATE, STICK, TH_N, TH_P, V,
                                     XN, XP, Y)


@dataclass(frozen=True)
class OperatingPoint:
    """A steady state of the drive (:func:`trim`): the plant state ``x`` (by
    :data:`~pneumadrive.plant.state.STATE`), the commands ``u`` = (u_P, u_N) [V] that hold
    it and the friction ``mode`` (+1 or -1 sliding, 0 stuck). ``applied_force`` [N] is
    S_P p_P - S_N p_N - F_ext there."""

    x: np.ndarray
    u: tuple[float, float]
    mode: int
    applied_force: float

    @property
    def velocity(self) -> float:
        return float(self.x[V])

    def initial_state(self):
        """The point as an :class:`~pneumadrive.InitialState` (to start a Drive or a
        simulation there)."""
        from pneumadrive.engine.simulate import InitialState

        return InitialState(position=float(self.x[Y]), velocity=float(self.x[V]),
                            pressure_p=float(self.x[PP]), pressure_n=float(self.x[PN]),
                            spool_p=(self.u[0], 0.0, 0.0), spool_n=(self.u[1], 0.0, 0.0))


class _Plant:
    """The compiled right-hand side at a bench's point (the records packed at the
    operating pressures: their temperatures T_S, theta = 1 there)."""

    def __init__(self, bench, position, velocity, p_p, p_n):
        from pneumadrive.engine.simulate import InitialState, initial_vector
        from pneumadrive.plant.chamber import POLYTROPIC, chamber_plugin
        from pneumadrive.plant.drive import plant_plugins

        self.bench = bench
        x, D, P, T, plant = initial_vector(bench, InitialState(
            position=position, velocity=velocity, pressure_p=p_p, pressure_n=p_n))
        self.x0, self.P, self.T, self.plant = x, P, T, plant
        self.mode = int(D["mode"])   # at rest: stuck, or sliding off (the start's mode)
        self.polytropic = chamber_plugin(bench) is POLYTROPIC
        self.k = bench.air.polytropic_index
        self.p0 = (float(p_p), float(p_n))
        friction = plant_plugins(bench)[0].name
        if friction not in ("stick", "seal"):
            raise ParameterError(f"linearize: friction.model = {friction!r} is not handled "
                                 "(its state's operating point is not found here); the stick "
                                 "and seal models are")

    def theta(self, chamber: int, p: float) -> float:
        """A polytropic chamber's theta at pressure p (Eq. 2, from the packed point)."""
        return (p / self.p0[chamber]) ** ((self.k - 1.0) / (2.0 * self.k))

    def rates(self, x, mode, u_p, u_n) -> np.ndarray:
        x = np.array(x, dtype=float)
        if self.polytropic:
            x[TH_P], x[TH_N] = self.theta(0, x[PP]), self.theta(1, x[PN])
        return np.array(self.plant.rates(tuple(float(c) for c in x), int(mode), float(u_p),
                                         float(u_n), self.P, self.T))


def trim(bench, *, velocity: float = 0.0, position: float = 0.0, pressure_p=None,
         pressure_n=None) -> OperatingPoint:
    """The operating point of ``bench`` at ``velocity`` [m/s] and ``position`` [m] (see the
    module's docstring). Stuck (velocity 0): the pressures default to the rest pressures
    (:func:`~pneumadrive.plant.equilibrium.rest_pressures`) and their applied force must
    be inside the stiction band. Sliding: give at most one pressure (default p_N at its
    rest value); the other balances the friction. The commands are those where each
    chamber's pressure stands still."""
    from pneumadrive._roots import brentq
    from pneumadrive.errors import expect
    from pneumadrive.params import Bench
    from pneumadrive.plant.equilibrium import rest_pressures
    from pneumadrive.units import parse_quantity

    expect(bench, Bench, "bench")
    velocity = parse_quantity("velocity", velocity, "m/s")
    position = parse_quantity("position", position, "m")
    half = bench.cylinder.stroke / 2
    if not -half < position < half:
        raise ParameterError(f"position = {position:g} m: allowed range ({-half:g}, {half:g}) m "
                             "(the end stops are not smooth)")
    if not abs(velocity) <= 10.0:
        raise ParameterError(f"velocity = {velocity:g} m/s: allowed range [-10, 10] m/s")
    su, c = bench.supply, bench.cylinder
    lo, hi = su.exhaust_pressure, su.supply_pressure
    given = {}
    for name, p in (("pressure_p", pressure_p), ("pressure_n", pressure_n)):
        if p is not None:
            p = parse_quantity(name, p, "Pa")
            if not lo < p < hi:
                raise ParameterError(f"{name} = {p:g} Pa: allowed range ({lo:g}, {hi:g}) Pa "
                                     "(absolute; a chamber at the supply or the exhaust "
                                     "passes no flow to hold it)")
            given[name] = p
    rest = rest_pressures(bench)
    mode = STICK if velocity == 0.0 else (SLIP_POS if velocity > 0 else SLIP_NEG)
    lim = bench.valve.command_limit
    if mode == STICK:
        p_p = given.get("pressure_p", rest[0])
        p_n = given.get("pressure_n", rest[1])
        plant = _Plant(bench, position, 0.0, p_p, p_n)
    else:
        if len(given) == 2:
            raise ParameterError("trim: sliding, give pressure_p or pressure_n, not both "
                                 "(the other balances the friction)")
        known = "pressure_n" if "pressure_n" in given or not given else "pressure_p"
        p_known = given.get(known, rest[1] if known == "pressure_n" else rest[0])

        def net(p):   # dv/dt with the unknown pressure p
            pp, pn = (p, p_known) if known == "pressure_n" else (p_known, p)
            at = _Plant(bench, position, velocity, pp, pn)
            return at.rates(at.x0, mode, 0.0, 0.0)[V]

        f_lo, f_hi = net(lo * (1 + 1e-9)), net(hi * (1 - 1e-9))
        if f_lo * f_hi > 0:
            other = "pressure_p" if known == "pressure_n" else "pressure_n"
            raise ParameterError(f"trim: no {other} within ({lo:g}, {hi:g}) Pa balances the "
                                 f"friction at {velocity:g} m/s with {known} = {p_known:g} Pa")
        p = brentq(net, lo * (1 + 1e-9), hi * (1 - 1e-9), xtol=1e-9)
        p_p, p_n = (p, p_known) if known == "pressure_n" else (p_known, p)
        plant = _Plant(bench, position, velocity, p_p, p_n)
    x = plant.x0.copy()
    force = c.area_p * p_p - c.area_n * p_n - bench.external_force
    if mode == STICK and plant.mode != STICK:
        raise ParameterError(f"trim: the applied force {force:.4g} N at p_P = {p_p:g} Pa, "
                             f"p_N = {p_n:g} Pa is outside the stiction band: the carriage "
                             "would slide")
    commands = []
    for side, (slot, spool, label) in enumerate(((PP, XP, "u_P"), (PN, XN, "u_N"))):
        def dp(u):
            y = x.copy()
            y[spool] = u
            return plant.rates(y, mode, *((u, x[XN]) if side == 0 else (x[XP], u)))[slot]

        if dp(-lim) * dp(lim) > 0:
            raise ParameterError(f"trim: no {label} within +-{lim:g} V holds "
                                 f"{'p_P' if side == 0 else 'p_N'} = {x[slot]:.6g} Pa at "
                                 f"{velocity:g} m/s (the valve cannot pass that flow)")
        u = brentq(dp, -lim, lim, xtol=1e-13)
        x[spool] = u
        commands.append(float(u))
    return OperatingPoint(x=x, u=(commands[0], commands[1]), mode=int(mode),
                          applied_force=float(force))


#: the central-difference steps, in each state's unit (the inputs: 1e-6 V)
_STEPS = {"y": 1e-6, "v": 1e-6, "p_P": 1.0, "p_N": 1.0, "x_P": 1e-6, "dx_P": 1e-3,
          "ddx_P": 1.0, "x_N": 1e-6, "dx_N": 1e-3, "ddx_N": 1.0, "theta_P": 1e-7,
          "theta_N": 1e-7}


def linearize(bench, point: OperatingPoint, *, name: str = "drive"):
    """The drive's linearisation at ``point``: a continuous-time python-control
    ``StateSpace`` dx/dt = A dx + B du, dy = C dx, with named states (y, v, p_P, p_N and
    the spools' x, x', x''; theta_P, theta_N in chambers with an energy balance),
    inputs u_P, u_N and outputs y, v, p_P, p_N, about
    ``point.x`` and ``point.u`` (see the module's docstring)."""
    try:
        import control as ct
    except ImportError:
        raise ImportError("linearize: needs python-control (pip install "
                          "'pneumadrive[interop]')") from None
    if not isinstance(point, OperatingPoint):
        raise ParameterError(f"linearize: point must be an OperatingPoint (from trim), got "
                             f"{type(point).__name__}")
    x0 = point.x
    plant = _Plant(bench, float(x0[Y]), float(x0[V]), float(x0[PP]), float(x0[PN]))
    names = [s.name for s in STATE.slots]
    keep = [i for i, n in enumerate(names)
            if not (n.startswith("theta") and plant.polytropic) and n != "z"]
    u0 = np.array(point.u, dtype=float)

    def f(x, u):
        return plant.rates(x, point.mode, u[0], u[1])

    def derivative(shift, h):
        # central differences, Richardson-extrapolated once: O(h^4)
        def central(step):
            return (shift(step) - shift(-step)) / (2.0 * step)
        return (4.0 * central(h / 2) - central(h)) / 3.0

    A = np.empty((len(keep), len(keep)))
    for j, i in enumerate(keep):
        def shift(step, i=i):
            x = x0.copy()
            x[i] += step
            return f(x, u0)[keep]
        A[:, j] = derivative(shift, _STEPS[names[i]])
    B = np.zeros((len(keep), 2))   # u enters only the spools' rows
    for j in range(2):
        def shift(step, j=j):
            u = u0.copy()
            u[j] += step
            return f(x0, u)[keep]
        B[:, j] = derivative(shift, 1e-6)
    outputs = ["y", "v", "p_P", "p_N"]
    C = np.zeros((4, len(keep)))
    for r, out in enumerate(outputs):
        C[r, keep.index(names.index(out))] = 1.0
    if not (np.isfinite(A).all() and np.isfinite(B).all()):
        raise ParameterError("linearize: the right-hand side is not finite near the point")
    return ct.ss(A, B, C, np.zeros((4, 2)), states=[names[i] for i in keep],
                 inputs=["u_P", "u_N"], outputs=outputs, name=name)


__all__ = ["OperatingPoint", "linearize", "trim"]
