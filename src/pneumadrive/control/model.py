"""The control model (Eq. 5-10): q_m(u, p) ~= phi(p) + psi(p, sgn u) u, identified.

phi, psi+ (u > 0) and psi- (u < 0) are degree-5 polynomials in p fitted by least
squares to the static characteristic sampled on a (u, p) grid over the physical domain
(Eq. 6), as a flow test bench measures it: from a measured map or from the analytic
map, never from the plant's formulas. Friction is neglected and T_P = T_N = T_S (the
controller's assumptions). The polynomials are in the normalised pressure
``s = (p - P_E) / (P_S - P_E)`` in [0, 1], for conditioning.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from pneumadrive.errors import ParameterError
from pneumadrive.params import Bench, _q, _Section

DEGREE = 5


class IdentificationError(ParameterError):
    """The static characteristic does not give a usable control model."""


@dataclass(frozen=True)
class ControlModel:
    """The identified flow model and the constants the control laws use.

    Attributes
    ----------
    phi, psi_pos, psi_neg : ndarray, shape (DEGREE + 1,)
        Coefficients in s = (p - p_low) / (p_high - p_low), highest power first;
        phi in kg/s, psi in kg/(s V).
    p_low, p_high : float
        [Pa] the fitted pressure domain (P_E, P_S).
    r2 : dict
        R^2 of each fit: ``{"phi": ..., "psi+": ..., "psi-": ...}``.
    """

    phi: np.ndarray
    psi_pos: np.ndarray
    psi_neg: np.ndarray
    p_low: float
    p_high: float
    r2: dict
    u_limit: float

    def _s(self, p):
        return (np.asarray(p, float) - self.p_low) / (self.p_high - self.p_low)

    def leakage(self, p):
        """phi(p) [kg/s]."""
        return np.polyval(self.phi, self._s(p))

    def gain(self, p, sign):
        """psi(p, sgn u) [kg/(s V)]; sign > 0 selects psi+, else psi-."""
        return np.polyval(self.psi_pos if sign > 0 else self.psi_neg, self._s(p))

    def flow(self, u, p):
        """The model's q_m(u, p) = phi(p) + psi(p, sgn u) u [kg/s]."""
        u = np.asarray(u, float)
        s = self._s(p)
        psi = np.where(u > 0, np.polyval(self.psi_pos, s), np.polyval(self.psi_neg, s))
        return np.polyval(self.phi, s) + psi * u


@dataclass(frozen=True)
class CharacteristicData:
    """A sampled static characteristic: q[i, j] = q_m(u[i], p[j])."""

    u: np.ndarray
    p: np.ndarray
    q: np.ndarray


@dataclass(frozen=True)
class IdentificationGrid(_Section):
    """The (u, p) grid the static characteristic is sampled on: commands from -U to +U in
    steps of u_step [V], ``pressures`` points from P_E to P_S."""

    section: ClassVar[str] = "identification"
    u_step: float = _q("V", 0.0, 100.0, lo_open=True, doc="command step", default=0.5)
    pressures: int = 25
    allow_poor_fit: bool = False   # run on a control model with R^2 below MIN_R2

    def _check(self) -> None:
        if not isinstance(self.allow_poor_fit, bool):
            raise ParameterError(f"identification.allow_poor_fit = {self.allow_poor_fit!r}: "
                                 "expected true or false")
        n = self.pressures
        if isinstance(n, bool) or not isinstance(n, int) or not DEGREE + 2 <= n <= 10_000:
            raise ParameterError(f"identification.pressures = {n!r}: expected an integer in "
                                 f"[{DEGREE + 2}, 10000]")


_GRID = IdentificationGrid()
#: the most points an identification grid may have (a sampled characteristic is a few
#: kernel calls a point: 1e6 points take seconds and 8 MB a table)
MAX_GRID = 1_000_000


def sample_characteristic(bench: Bench, *, u_step: float = _GRID.u_step,
                          n_p: int = _GRID.pressures,
                          characteristic: Callable | None = None) -> CharacteristicData:
    """Sample the valve's static characteristic on a grid over the physical domain.

    u from -U to +U in steps of ``u_step`` [V], p on ``n_p`` points from P_E to P_S.
    ``characteristic`` (q_m(u, p) in kg/s) defaults to the bench's flow stage (its
    measured map if it has one) at T_S.
    """
    from pneumadrive.plant.drive import characteristic as plant_characteristic

    lim = bench.valve.command_limit
    if not 0 < u_step <= lim:
        raise ParameterError(f"u_step = {u_step:g} V: allowed range (0, {lim:g}] V")
    if n_p < DEGREE + 2:
        raise ParameterError(f"n_p = {n_p}: at least {DEGREE + 2} pressures are needed")
    n_u = int(round(lim / u_step))
    points = (2 * n_u + 1) * n_p
    if points > MAX_GRID:
        raise ParameterError(f"identification grid: u_step = {u_step:g} V and {n_p} pressures "
                             f"give {points:,} points, more than {MAX_GRID:,}; a larger u_step "
                             f"or fewer pressures (the default {_GRID.u_step:g} V and "
                             f"{_GRID.pressures} give {(2 * round(lim / _GRID.u_step) + 1) * _GRID.pressures})")
    q_m = characteristic or plant_characteristic(bench)
    u = np.linspace(-lim, lim, 2 * n_u + 1)
    p = np.linspace(bench.supply.exhaust_pressure, bench.supply.supply_pressure, n_p)
    return CharacteristicData(u, p, q_m(u[:, None], p[None, :]))


def _r2(y, fit):
    ss_res = float(np.sum((y - fit) ** 2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0


def fit_control_model(data: CharacteristicData, *, p_low: float, p_high: float,
                      u_limit: float) -> ControlModel:
    """Least-squares fit of phi, psi+, psi- (degree 5) to a sampled characteristic.

    phi is fitted to the leakage q_m(0, p); psi+ and psi- to the slopes
    (q_m(u, p) - q_m(0, p)) / u of the positive and negative openings, which is what
    Fig. 5 of the paper shows. Refuses (IdentificationError) a model whose psi+ or psi-
    is not positive over the whole domain [p_low, p_high].
    """
    u, p, q = data.u, data.p, data.q
    zero = np.flatnonzero(u == 0.0)
    if zero.size != 1:
        raise IdentificationError("the characteristic must be sampled at u = 0 V (leakage)")
    s = (p - p_low) / (p_high - p_low)
    leak = q[zero[0]]
    phi = np.polyfit(s, leak, DEGREE)
    r2 = {"phi": _r2(leak, np.polyval(phi, s))}
    coefs = {}
    for name, mask in (("psi+", u > 0), ("psi-", u < 0)):
        if not mask.any():
            raise IdentificationError(f"{name}: the characteristic has no sample with that sign of u")
        slopes = (q[mask] - leak[None, :]) / u[mask][:, None]
        ss = np.broadcast_to(s, slopes.shape).ravel()
        c = np.polyfit(ss, slopes.ravel(), DEGREE)
        coefs[name] = c
        r2[name] = _r2(slopes.ravel(), np.polyval(c, ss))
    fine = np.linspace(0.0, 1.0, 2001)
    for name, c in coefs.items():
        low = float(np.min(np.polyval(c, fine)))
        if low <= 0.0:
            at = p_low + (p_high - p_low) * fine[int(np.argmin(np.polyval(c, fine)))]
            raise IdentificationError(
                f"{name}(p) = {low:.3g} kg/(s V) at p = {at:.4g} Pa: must be > 0 over "
                f"[{p_low:g}, {p_high:g}] Pa for the control laws to be defined")
    return ControlModel(phi=phi, psi_pos=coefs["psi+"], psi_neg=coefs["psi-"], p_low=p_low,
                        p_high=p_high, r2=r2, u_limit=u_limit)


def as_control_model(model, *, name: str = "model") -> "ControlModel":
    """``model`` as a :class:`ControlModel`: one, or what :func:`identify` returns.

    Raises a TypeError naming ``name`` for anything else."""
    if isinstance(model, tuple) and len(model) == 2 and isinstance(model[0], ControlModel):
        return model[0]  # (model, data), as identify() returns them
    from pneumadrive.errors import expect

    return expect(model, ControlModel, name,
                  "a ControlModel (or what pneumadrive.identify() returns)")


#: the least R^2 of a fit of the control model (the paper's Fig. 5 fits reach 0.96)
MIN_R2 = 0.96


def identify(bench: Bench, *, allow_poor_fit: bool = False,
             **sampling) -> tuple[ControlModel, CharacteristicData]:
    """Sample the bench's static characteristic and fit the control model to it.

    A fit with R^2 below :data:`MIN_R2` (phi, psi+ or psi-) is refused with its figures,
    unless ``allow_poor_fit``: the laws would run on a model that is not the valve's (a
    spool with a lap, a measured map that is not q = phi(p) + psi(p) u)."""
    from pneumadrive.errors import expect

    expect(bench, Bench, "bench")
    data = sample_characteristic(bench, **sampling)
    model = fit_control_model(data, p_low=bench.supply.exhaust_pressure,
                              p_high=bench.supply.supply_pressure,
                              u_limit=bench.valve.command_limit)
    poor = {k: v for k, v in model.r2.items() if v < MIN_R2}
    if poor and not allow_poor_fit:
        figures = ", ".join(f"{k} {v:.3f}" for k, v in poor.items())
        hint = (f" (valve.overlap = {bench.valve.overlap:g} V: a lapped spool is not "
                "q = phi(p) + psi(p) u)" if bench.valve.overlap else "")
        raise IdentificationError(
            f"the control model fits the bench's flow stage poorly: R^2 {figures}, below "
            f"{MIN_R2}{hint}; give identification.allow_poor_fit = true "
            "(--allow-poor-fit) to run on it anyway")
    return model, data
