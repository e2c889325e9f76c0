"""Flow stage of a three-way servodistributor: the static characteristic q_m(u, p).

Two forms, two flow plug-ins (MODEL.md section 2.2): the analytic map, a supply orifice and an exhaust
orifice of ISO 6358 sonic conductance opened by the spool, with leakage; and a measured
map read from a CSV file (u [V] x p [Pa] grid -> q_m [kg/s]) interpolated bilinearly.
q_m > 0 fills the chamber.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np


from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Slot
from pneumadrive.plugins import PlugIn, register


@kernel
def flow_law(b_cr, r_lam):
    """The constants of Phi for a critical ratio b_cr and a laminar width r_lam:
    (b_cr, 1 / (1 - b_cr), 1 - r_lam, Phi(1 - r_lam) / r_lam)."""
    inv_span = 1.0 / (1.0 - b_cr)
    edge = 1.0 - r_lam
    s = (edge - b_cr) * inv_span
    return b_cr, inv_span, edge, math.sqrt(1.0 - s * s) / r_lam


@kernel
def flow_function(r, law):
    """ISO 6358 Phi(r) of the pressure ratio r = p_down / p_up in [0, 1].

    1 when choked (r <= b_cr), the elliptic law above, made linear over the last
    r_lam of the ratio so that its slope stays finite at r -> 1 (``law`` from
    :func:`flow_law`).
    """
    b_cr, inv_span, edge, slope = law
    if r <= b_cr:
        return 1.0
    if r < edge:
        s = (r - b_cr) * inv_span
        return math.sqrt(1.0 - s * s)
    return slope * (1.0 - r)


@kernel
def orifice(conductance, p_a, root_a, p_b, root_b, rho_0, law):
    """Mass flow [kg/s] from side a to side b through an ISO 6358 restriction.

    ``root_X`` = sqrt(T_0 / T_X) is the temperature factor of side X (T_0 the ISO
    reference temperature); the upstream side's applies. Flow reverses when p_b > p_a.
    """
    if p_a >= p_b:
        return conductance * rho_0 * p_a * root_a * flow_function(p_b / p_a, law)
    return -conductance * rho_0 * p_b * root_b * flow_function(p_a / p_b, law)


@kernel
def analytic_flow(u, p, root_t, P):
    """q_m [kg/s] into a chamber at pressure p [Pa], spool at u [V]; root_t = sqrt(T_0 / T)
    of the chamber's air (the supply and the atmosphere are at T_S)."""
    opening = u * P.inv_u_max
    span = P.c_max - P.c_leak
    c_in = P.c_leak + span * min(max(opening, 0.0), 1.0)
    c_out = P.c_leak + span * min(max(-opening, 0.0), 1.0)
    root_s = P.root_supply
    law = (P.b_cr, P.inv_span, P.r_edge, P.lam_slope)
    q_in = orifice(c_in, P.p_supply, root_s, p, root_t, P.rho_0, law)
    q_out = orifice(c_out, p, root_t, P.p_exhaust, root_s, P.rho_0, law)
    return q_in - q_out


@kernel
def _cell(T, start, n, value):
    """Index i of the grid cell [g[i], g[i+1]] holding value, g = T[start:start + n]
    (the edge cells extrapolate)."""
    if value <= T[start]:
        return 0
    if value >= T[start + n - 1]:
        return n - 2
    lo, hi = 0, n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if T[start + mid] <= value:
            lo = mid
        else:
            hi = mid
    return lo


@kernel
def table_flow(u, p, T):
    """Bilinear interpolation of a measured map packed in T (see :func:`pack_table`:
    [n_u, n_p, u grid, p grid, q row-major (u, p)]); u is clamped to the grid, p
    extrapolates linearly."""
    n_u = int(T[0])
    n_p = int(T[1])
    gu = 2
    gp = gu + n_u
    gq = gp + n_p
    u = min(max(u, T[gu]), T[gu + n_u - 1])
    i = _cell(T, gu, n_u, u)
    j = _cell(T, gp, n_p, p)
    su = (u - T[gu + i]) / (T[gu + i + 1] - T[gu + i])
    sp = (p - T[gp + j]) / (T[gp + j + 1] - T[gp + j])
    r0 = gq + i * n_p + j
    r1 = r0 + n_p
    q0 = T[r0] + sp * (T[r0 + 1] - T[r0])
    q1 = T[r1] + sp * (T[r1 + 1] - T[r1])
    return q0 + su * (q1 - q0)


# --- the flow plug-ins' kernels: q_m(u, p) with the chamber's root_t = sqrt(T_0 / T), the
# packed plant P and its table T (empty unless a measured map is used) ----------------

@kernel
def iso6358_rate(u, p, root_t, P, T):
    """The analytic map (two ISO 6358 orifices with leakage)."""
    return analytic_flow(u, p, root_t, P)


@kernel
def table_rate(u, p, root_t, P, T):
    """The measured map, as measured (no temperature correction)."""
    return table_flow(u, p, T)


def pack_table(u: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The packed form of a map that :func:`table_flow` reads."""
    return np.concatenate([[float(u.size), float(p.size)], u, p, q.ravel()])


@dataclass(frozen=True)
class FlowMap:
    """A tabulated static characteristic: ``q[i, j]`` is q_m(u[i], p[j]) [kg/s].

    Grids are strictly increasing; u in volts, p in pascals (absolute).
    """

    u: np.ndarray
    p: np.ndarray
    q: np.ndarray

    def __post_init__(self) -> None:
        for name in ("u", "p"):
            g = getattr(self, name)
            if g.ndim != 1 or g.size < 2 or not np.all(np.diff(g) > 0):
                raise ParameterError(f"flow map {name} grid: needs at least 2 strictly "
                                     f"increasing values, got {g.size}")
        if self.q.shape != (self.u.size, self.p.size):
            raise ParameterError(f"flow map q: shape {self.q.shape}, expected "
                                 f"({self.u.size}, {self.p.size})")
        if not np.all(np.isfinite(self.q)):
            raise ParameterError("flow map q: all values must be finite")

    def check_for(self, bench, where: str = "flow map") -> None:
        """Refuse a map that cannot stand for this bench's valve: one that does not cover
        the commands [-u_max, u_max] and the pressures [P_E, P_S] (outside them it would
        be extrapolated, silently), or whose full openings do not fill with u > 0 and
        empty with u < 0 at mid pressure (a wrong sign, or no flow at all)."""
        lim = bench.valve.command_limit
        p_e, p_s = bench.supply.exhaust_pressure, bench.supply.supply_pressure
        tol = 1e-9
        if self.u[0] > -lim * (1 - tol) or self.u[-1] < lim * (1 - tol):
            raise ParameterError(
                f"{where}: u covers [{self.u[0]:g}, {self.u[-1]:g}] V, the valve's commands "
                f"[{-lim:g}, {lim:g}] V (valve.command_limit): measure the full range")
        if self.p[0] > p_e * (1 + tol) or self.p[-1] < p_s * (1 - tol):
            raise ParameterError(
                f"{where}: p covers [{self.p[0]:g}, {self.p[-1]:g}] Pa, the chambers' "
                f"[{p_e:g}, {p_s:g}] Pa (supply.exhaust_pressure to supply_pressure)")
        mid = 0.5 * (p_e + p_s)
        fill, empty = float(self(lim, mid)), float(self(-lim, mid))
        if not (fill > 0.0 > empty):
            raise ParameterError(
                f"{where}: at p = {mid:g} Pa, q_m = {fill:.3g} kg/s at u = {lim:g} V and "
                f"{empty:.3g} kg/s at u = {-lim:g} V: a full opening must fill the chamber "
                "(q_m > 0, u > 0) and empty it (q_m < 0, u < 0); check the sign convention")

    def __call__(self, u, p):
        """q_m at (u, p), broadcasting; the same interpolation as the compiled plant."""
        packed = pack_table(self.u, self.p, self.q)
        u_b, p_b = np.broadcast_arrays(np.asarray(u, float), np.asarray(p, float))
        out = np.empty(u_b.shape)
        for idx in np.ndindex(u_b.shape):
            out[idx] = table_flow(u_b[idx], p_b[idx], packed)
        return out

    @classmethod
    def from_csv(cls, path: str | Path) -> "FlowMap":
        """Read a map from CSV with the header ``u_V,p_Pa,qm_kg_s``, one row per grid point.

        The rows must cover the full rectangular grid of the distinct u and p values once.
        A malformed file is refused with its line number and the reason.
        """
        from pneumadrive.io.files import MAP_LIMIT, check_file

        path = Path(path)
        check_file(path, "flow map", MAP_LIMIT)
        try:
            handle = path.open(newline="", encoding="utf-8")
        except OSError as exc:
            raise ParameterError(f"{path}: cannot read the flow map ({exc.strerror})") from None
        try:
            with handle:
                return cls._parse_csv(path, csv.reader(handle))
        except UnicodeDecodeError as exc:
            raise ParameterError(f"{path}: not UTF-8 text (at byte {exc.start}); a flow map "
                                 "is a CSV text file") from None
        except csv.Error as exc:
            raise ParameterError(f"{path}: not a CSV text file ({exc})") from None

    @classmethod
    def _parse_csv(cls, path: Path, rows) -> "FlowMap":
        """The map from the CSV rows of ``path`` (see :meth:`from_csv`)."""
        points: dict[tuple[float, float], float] = {}
        header = next(rows, None)
        if header is None or [h.strip() for h in header] != ["u_V", "p_Pa", "qm_kg_s"]:
            raise ParameterError(f"{path}:1: header must be 'u_V,p_Pa,qm_kg_s', got {header}")
        for row in rows:
            line = rows.line_num
            if not row or all(not c.strip() for c in row):
                continue
            if len(row) != 3:
                raise ParameterError(f"{path}:{line}: expected 3 columns, got {len(row)}")
            try:
                u, p, q = (float(c) for c in row)
            except ValueError:
                raise ParameterError(f"{path}:{line}: not a number in {row}") from None
            if not all(math.isfinite(x) for x in (u, p, q)):
                raise ParameterError(f"{path}:{line}: values must be finite, got {row}")
            if p <= 0.0:
                raise ParameterError(f"{path}:{line}: p_Pa = {p:g} must be > 0 (absolute)")
            if (u, p) in points:
                raise ParameterError(f"{path}:{line}: duplicate point u = {u:g} V, p = {p:g} Pa")
            points[(u, p)] = q
        if not points:
            raise ParameterError(f"{path}: the flow map has no data rows")
        u_grid = np.array(sorted({k[0] for k in points}))
        p_grid = np.array(sorted({k[1] for k in points}))
        if len(points) != u_grid.size * p_grid.size:
            raise ParameterError(
                f"{path}: {len(points)} points do not fill the {u_grid.size} x {p_grid.size} "
                "grid of their u and p values")
        q = np.array([[points[(u, p)] for p in p_grid] for u in u_grid])
        return cls(u_grid, p_grid, q)

    def to_csv(self, path: str | Path) -> None:
        """Write the map in the format :meth:`from_csv` reads."""
        with Path(path).open("w", newline="", encoding="utf-8") as handle:
            w = csv.writer(handle)
            w.writerow(["u_V", "p_Pa", "qm_kg_s"])
            for i, u in enumerate(self.u):
                for j, p in enumerate(self.p):
                    w.writerow([repr(float(u)), repr(float(p)), repr(float(self.q[i, j]))])


def _pack_iso6358(bench) -> dict:
    fl, su = bench.flow, bench.supply
    _, inv_span, r_edge, lam_slope = flow_law(fl.critical_ratio, fl.laminar_ratio)
    return {"c_max": fl.max_conductance, "c_leak": fl.leak_fraction * fl.max_conductance,
            "b_cr": fl.critical_ratio, "rho_0": fl.reference_density,
            "root_supply": math.sqrt(fl.reference_temperature / su.supply_temperature),
            "inv_span": inv_span, "r_edge": r_edge, "lam_slope": lam_slope}


ISO6358 = register(PlugIn(
    role="flow", name="iso6358", module=__name__, kernels={"flow_rate": "iso6358_rate"},
    slots=(Slot("c_max", "m^3/(s Pa)", "sonic conductance of a full opening"),
           Slot("c_leak", "m^3/(s Pa)", "sonic conductance of the closed spool's leakage"),
           Slot("b_cr", "1", "critical pressure ratio"),
           Slot("rho_0", "kg/m^3", "ISO 6358 reference density"),
           Slot("root_supply", "1", "sqrt(T_0 / T_S): the supply air's temperature factor"),
           Slot("inv_span", "1", "1 / (1 - b_cr)"),
           Slot("r_edge", "1", "1 - laminar ratio: where Phi turns linear"),
           Slot("lam_slope", "1", "Phi(r_edge) / laminar ratio")),
    pack=_pack_iso6358, doc="supply and exhaust ISO 6358 orifices with leakage"))

TABLE = register(PlugIn(
    role="flow", name="table", module=__name__, kernels={"flow_rate": "table_rate"},
    pack=lambda bench: {}, doc="a measured map q_m(u, p), bilinear"))


def flow_table(bench) -> np.ndarray:
    """The packed measured map of a bench (an empty array for the analytic map)."""
    path = bench.map_path()
    if path is None:
        return np.zeros(0)
    m = FlowMap.from_csv(path)
    m.check_for(bench, str(path))
    return pack_table(m.u, m.p, m.q)
