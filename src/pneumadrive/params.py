"""The bench's parameters: frozen, typed, validated, with units; TOML in and out.

All values are stored in SI units (metres, kilograms, seconds, pascals, kelvins, volts).
A parameter file is TOML with one table per section; each value is a number in the
field's SI unit or a string such as ``"80 mm"`` (see :mod:`pneumadrive.units`).
Unknown keys, missing values, wrong types, wrong units and non-physical values raise
:class:`~pneumadrive.errors.ParameterError` naming the field, the value and the range.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import tomllib
from dataclasses import dataclass, field, fields
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

from pneumadrive.errors import ParameterError
from pneumadrive.units import format_quantity, parse_quantity


def _q(unit: str, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False,
       doc: str = "", default: Any = dataclasses.MISSING):
    """A quantity field with its SI unit and its allowed range."""
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc}
    return field(default=default, metadata=meta)


def _range_text(m: dict) -> str:
    lo = "(" if m["lo_open"] else "["
    hi = ")" if m["hi_open"] else "]"
    return f"{lo}{m['lo']:g}, {m['hi']:g}{hi} {m['unit']}"


class _Section:
    """Common validation of a parameter section (a frozen dataclass of quantities)."""

    section: ClassVar[str]
    # the field a gauge pressure ("6 barg") of this section is relative to, if any
    gauge_reference: ClassVar[str | None] = None

    def __post_init__(self) -> None:
        # a field a file names otherwise (PID's k_pid_p is its k_p) is named as the file does
        spelled = {field: key for key, field in getattr(self, "aliases", {}).items()}
        for f in fields(self):
            m = f.metadata
            name = f"{self.section}.{spelled.get(f.name, f.name)}"
            value = getattr(self, f.name)
            if "unit" not in m or (value is None and f.default is None):
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ParameterError(f"{name} = {value!r}: expected a number in {m['unit']}")
            value = float(value)
            object.__setattr__(self, f.name, value)
            if not math.isfinite(value):
                raise ParameterError(f"{name} = {value!r}: must be finite")
            below = value <= m["lo"] if m["lo_open"] else value < m["lo"]
            above = value >= m["hi"] if m["hi_open"] else value > m["hi"]
            if below or above:
                raise ParameterError(
                    f"{name} = {value:g} {m['unit']}: outside the allowed range {_range_text(m)}"
                )
        self._check()

    def _check(self) -> None:
        """Checks between fields of the section (overridden)."""

    @classmethod
    def from_dict(cls, data: dict) -> "_Section":
        if not isinstance(data, dict):
            raise ParameterError(f"[{cls.section}]: expected a table, got {data!r}")
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(data) - set(known))
        if unknown:
            raise ParameterError(
                f"{cls.section}.{unknown[0]}: unknown parameter; allowed: {', '.join(known)}"
            )
        values = {}
        atmosphere = None
        ref = cls.gauge_reference
        if ref is not None and ref in data:
            atmosphere = parse_quantity(f"{cls.section}.{ref}", data[ref], "Pa")
        for name, f in known.items():
            dotted = f"{cls.section}.{name}"
            if name not in data:
                if f.default is dataclasses.MISSING:
                    unit = f.metadata.get("unit", "")
                    raise ParameterError(f"{dotted}: missing value (a quantity in {unit})")
                continue
            if "unit" in f.metadata:
                values[name] = parse_quantity(dotted, data[name], f.metadata["unit"],
                                              atmosphere=atmosphere)
            else:
                values[name] = data[name]
        return cls(**values)

    def to_dict(self) -> dict[str, str]:
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, _Section):
                out.update(value.to_dict())
            elif "unit" in f.metadata and value is not None:
                out[f.name] = format_quantity(value, f.metadata["unit"])
            elif value is not None:
                out[f.name] = value
        return out

    def with_changes(self, **changes) -> "_Section":
        """A copy with fields changed; values may carry units (``"160 N"``)."""
        known = {f.name: f for f in fields(self)}
        values = {}
        ref = self.gauge_reference
        atmosphere = getattr(self, ref) if ref else None
        if ref and ref in changes:
            atmosphere = parse_quantity(f"{self.section}.{ref}", changes[ref], "Pa")
        for key, value in changes.items():
            if key not in known:
                raise ParameterError(f"{self.section}.{key}: unknown parameter; allowed: "
                                     f"{', '.join(known)}")
            unit = known[key].metadata.get("unit")
            values[key] = (parse_quantity(f"{self.section}.{key}", value, unit,
                                          atmosphere=atmosphere)
                           if unit is not None and value is not None else value)
        return dataclasses.replace(self, **values)


@dataclass(frozen=True)
class Cylinder(_Section):
    """Double-acting single-rod cylinder (docs/MODEL.md section 1)."""

    section: ClassVar[str] = "cylinder"
    stroke: float = _q("m", 0.0, 10.0, lo_open=True, doc="stroke l; y in [-l/2, l/2]")
    bore: float = _q("m", 0.0, 1.0, lo_open=True, doc="piston diameter")
    rod_diameter: float = _q("m", 0.0, 1.0, doc="rod diameter (chamber N side)")
    dead_volume_p: float = _q("m^3", 0.0, 1.0, lo_open=True, doc="V_DP, chamber P at y = -l/2")
    dead_volume_n: float = _q("m^3", 0.0, 1.0, lo_open=True, doc="V_DN, chamber N at y = +l/2")

    def _check(self) -> None:
        if self.rod_diameter >= self.bore:
            raise ParameterError(
                f"cylinder.rod_diameter = {self.rod_diameter:g} m: must be below "
                f"cylinder.bore = {self.bore:g} m"
            )

    @property
    def area_p(self) -> float:
        """S_P [m^2], piston side."""
        return math.pi * self.bore**2 / 4.0

    @property
    def area_n(self) -> float:
        """S_N [m^2], rod side."""
        return self.area_p - math.pi * self.rod_diameter**2 / 4.0


@dataclass(frozen=True)
class Load(_Section):
    """Moving mass and the forces on it other than dry friction."""

    section: ClassVar[str] = "load"
    mass: float = _q("kg", 0.0, 1e5, lo_open=True, doc="moving mass M")
    viscous_friction: float = _q("N s/m", 0.0, 1e6, doc="viscous coefficient b")
    external_load: float = _q("N", -1e6, 1e6, doc="constant load opposing y > 0, added to "
                              "the atmospheric force on the rod section", default=0.0)


@dataclass(frozen=True)
class Friction(_Section):
    """Tustin/Stribeck dry friction with stiction (Eq. 3-4), possibly asymmetric.

    Forces are magnitudes: the stiction band of Eq. 13 is
    ``-static_force_neg <= F_a <= static_force_pos``.
    """

    section: ClassVar[str] = "friction"
    static_force_pos: float = _q("N", 0.0, 1e6, doc="F_s+ (breakaway towards y > 0)")
    static_force_neg: float = _q("N", 0.0, 1e6, doc="F_s- magnitude (breakaway towards y < 0)")
    coulomb_force_pos: float = _q("N", 0.0, 1e6, doc="F_c+ (sliding with v > 0)")
    coulomb_force_neg: float = _q("N", 0.0, 1e6, doc="F_c- magnitude (sliding with v < 0)")
    stribeck_constant: float = _q("s/m", 0.0, 1e5, doc="c in exp(-c |v|)")
    model: str = "stick"
    options: Any = None

    def _check(self) -> None:
        from pneumadrive.plugins import get

        plugin = get("friction", self.model, field_name="friction.model")
        params = plugin.extra.get("params")
        if params is None and self.options is not None:
            raise ParameterError(f"friction.model = {self.model!r} has no parameters of its own")
        if params is not None:
            if self.options is None:
                object.__setattr__(self, "options", params())
            elif not isinstance(self.options, params):
                raise ParameterError(f"friction.options: expected {params.__name__} for "
                                     f"friction.model = {self.model!r}")
        for side in ("pos", "neg"):
            fs = getattr(self, f"static_force_{side}")
            fc = getattr(self, f"coulomb_force_{side}")
            if fs < fc:
                raise ParameterError(
                    f"friction.static_force_{side} = {fs:g} N: must be >= "
                    f"friction.coulomb_force_{side} = {fc:g} N (allowed range [{fc:g}, 1e+06] N)"
                )


    @classmethod
    def from_dict(cls, data: dict) -> "Friction":
        """The friction section: its own keys, and those of its model's parameters."""
        if not isinstance(data, dict):
            raise ParameterError(f"[{cls.section}]: expected a table, got {data!r}")
        from pneumadrive.plugins import get

        model = data.get("model", "stick")
        params = get("friction", model, field_name="friction.model").extra.get("params")
        own = {f.name for f in fields(cls)} - {"options"}
        rest = {k: v for k, v in data.items() if k not in own}
        base = super(Friction, cls).from_dict({k: v for k, v in data.items() if k in own})
        if params is None:
            if rest:
                raise ParameterError(f"friction.{sorted(rest)[0]}: unknown parameter (not one "
                                     f"of friction.model = {model!r})")
            return base
        return dataclasses.replace(base, options=params.from_dict(rest))

    def with_changes(self, **changes) -> "Friction":
        own = {f.name for f in fields(self)}
        mine = {k: v for k, v in changes.items() if k in own}
        rest = {k: v for k, v in changes.items() if k not in own}
        if "model" in mine and mine["model"] != self.model and "options" not in mine:
            mine["options"] = None  # the new model's defaults
        new = super().with_changes(**mine) if mine else self
        if rest:
            if new.options is None:
                raise ParameterError(f"friction.{sorted(rest)[0]}: unknown parameter; allowed: "
                                     f"{', '.join(sorted(own - {'options'}))}")
            new = dataclasses.replace(new, options=new.options.with_changes(**rest))
        return new


@dataclass(frozen=True)
class EndStops(_Section):
    """End stops at y = -l/2 and y = +l/2."""

    section: ClassVar[str] = "end_stops"
    restitution: float = _q("1", 0.0, 1.0, hi_open=True,
                            doc="coefficient of restitution; 0 is an inelastic impact",
                            default=0.0)


@dataclass(frozen=True)
class Valve(_Section):
    """Servodistributor spool dynamics (Eq. 1): a real pole and a damped pair at w."""

    section: ClassVar[str] = "valve"
    bandwidth: float = _q("Hz", 0.0, 1e4, lo_open=True, doc="w / (2 pi)")
    damping: float = _q("1", 0.0, 10.0, lo_open=True, doc="damping ratio of the pair")
    command_limit: float = _q("V", 0.0, 100.0, lo_open=True, doc="saturation of u_cmd and u")
    overlap: float = _q("V", -100.0, 100.0, doc="spool lap: > 0 an overlap (a dead band of "
                        "that half-width around null), < 0 an underlap (both ports open "
                        "over that half-width); 0 a critical centre", default=0.0)
    hysteresis: float = _q("V", 0.0, 100.0, doc="width of the spool's hysteresis: a play "
                           "between the command and the spool's input (0: none)",
                           default=0.0)

    def _check(self) -> None:
        if not abs(self.overlap) < self.command_limit:
            raise ParameterError(f"valve.overlap = {self.overlap:g} V: outside the allowed range "
                                 f"({-self.command_limit:g}, {self.command_limit:g}) V")
        if not self.hysteresis < self.command_limit:
            raise ParameterError(f"valve.hysteresis = {self.hysteresis:g} V: must be below "
                                 f"valve.command_limit = {self.command_limit:g} V")

    def coefficients(self) -> tuple[float, float, float]:
        """(a11, a12, a13) of Eq. 1 for (s + w)(s^2 + 2 zeta w s + w^2); k1 = a13."""
        w = 2.0 * math.pi * self.bandwidth
        z = self.damping
        return w * (1.0 + 2.0 * z), w * w * (1.0 + 2.0 * z), w**3


@dataclass(frozen=True)
class FlowStage(_Section):
    """Static characteristic q_m(u, p) of each valve's flow stage.

    The analytic map is a supply and an exhaust ISO 6358 orifice (docs/MODEL.md section 2.2);
    ``map_file`` (a CSV of a measured map, path relative to the parameter file) replaces
    it when given. A measured map is used as measured (at its bench's temperature): the
    plant applies no temperature correction to it, unlike the analytic map, whose
    exhaust flow follows the chamber's temperature.
    """

    section: ClassVar[str] = "flow"
    max_conductance: float = _q("m^3/(s Pa)", 0.0, 1e-5, lo_open=True, doc="C_max")
    leak_fraction: float = _q("1", 0.0, 1.0, hi_open=True, doc="C_leak / C_max")
    critical_ratio: float = _q("1", 0.0, 1.0, lo_open=True, hi_open=True, doc="b_cr")
    laminar_ratio: float = _q("1", 0.0, 0.1, lo_open=True,
                              doc="pressure-difference ratio below which Phi is linear",
                              default=1e-3)
    reference_density: float = _q("kg/m^3", 0.0, 100.0, lo_open=True, doc="rho_0",
                                  default=1.185)
    reference_temperature: float = _q("K", 0.0, 1000.0, lo_open=True, doc="T_0",
                                      default=293.15)
    map_file: str | None = None

    def _check(self) -> None:
        if self.critical_ratio >= 1.0 - self.laminar_ratio:
            raise ParameterError(
                f"flow.critical_ratio = {self.critical_ratio:g}: must be below "
                f"1 - flow.laminar_ratio = {1.0 - self.laminar_ratio:g}"
            )
        if self.map_file is not None and not isinstance(self.map_file, str):
            raise ParameterError(f"flow.map_file = {self.map_file!r}: expected a file path string")


@dataclass(frozen=True)
class Supply(_Section):
    """Supply, exhaust and atmosphere (absolute pressures)."""

    section: ClassVar[str] = "supply"
    gauge_reference: ClassVar[str | None] = "atmospheric_pressure"
    supply_pressure: float = _q("Pa", 0.0, 1e8, lo_open=True, doc="P_S")
    exhaust_pressure: float = _q("Pa", 0.0, 1e8, lo_open=True, doc="P_E")
    atmospheric_pressure: float = _q("Pa", 0.0, 1e8, lo_open=True, doc="P_atm, on the rod")
    supply_temperature: float = _q("K", 0.0, 1000.0, lo_open=True, doc="T_S")

    def _check(self) -> None:
        if self.supply_pressure <= self.exhaust_pressure:
            raise ParameterError(
                f"supply.supply_pressure = {self.supply_pressure:g} Pa: must be above "
                f"supply.exhaust_pressure = {self.exhaust_pressure:g} Pa"
            )
        if self.atmospheric_pressure >= self.supply_pressure:
            raise ParameterError(
                f"supply.atmospheric_pressure = {self.atmospheric_pressure:g} Pa: must be "
                f"below supply.supply_pressure = {self.supply_pressure:g} Pa (the air around "
                "the cylinder at the supply's pressure or above leaves it no force)")


@dataclass(frozen=True)
class Air(_Section):
    """The gas: polytropic index and specific gas constant."""

    section: ClassVar[str] = "air"
    polytropic_index: float = _q("1", 1.0, 1.4, doc="k, between isothermal 1 and isentropic 1.4")
    gas_constant: float = _q("J/(kg K)", 0.0, 1e4, lo_open=True, doc="r")
    heat_capacity_ratio: float = _q("1", 1.0, 5.0 / 3.0, lo_open=True,
                                    doc="gamma = c_p / c_v (1.4 for air): the chambers' "
                                    "energy balance, with chamber.heat_transfer",
                                    default=1.4)


@dataclass(frozen=True)
class Chamber(_Section):
    """Heat exchange between the chambers' air and the cylinder's walls (MODEL.md 2.3.1).

    Without ``heat_transfer`` the chambers are the paper's polytropic ones (Eq. 2); with
    it each chamber's energy balance is integrated, with Newton's law through its wetted
    area (0: adiabatic chambers).
    """

    section: ClassVar[str] = "chamber"
    heat_transfer: float | None = _q("W/(m^2 K)", 0.0, 1e4,
                                     doc="h, the air-to-wall heat transfer coefficient; "
                                     "unset: polytropic chambers", default=None)
    wall_temperature: float | None = _q("K", 0.0, 1000.0, lo_open=True,
                                        doc="T_w; unset: the supply's temperature",
                                        default=None)


_SECTIONS = {cls.section: cls for cls in (Cylinder, Load, Friction, EndStops, Valve,
                                          FlowStage, Supply, Air, Chamber)}
# the sections a parameter file may leave out (their defaults)
_OPTIONAL = ("end_stops", "chamber")


@dataclass(frozen=True)
class Bench:
    """The whole bench: every physical parameter of the drive."""

    cylinder: Cylinder
    load: Load
    friction: Friction
    valve: Valve
    flow: FlowStage
    supply: Supply
    air: Air
    end_stops: EndStops = field(default_factory=EndStops)
    chamber: Chamber = field(default_factory=Chamber)
    base_dir: Path | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for name, cls in _SECTIONS.items():
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f"{name}: expected a {cls.__name__}")

    @property
    def external_force(self) -> float:
        """F_ext [N] = P_atm (S_P - S_N) + external load (Eq. 2)."""
        c = self.cylinder
        return self.supply.atmospheric_pressure * (c.area_p - c.area_n) + self.load.external_load

    def map_path(self) -> Path | None:
        """The measured flow map's path, resolved against the parameter file's folder."""
        if self.flow.map_file is None:
            return None
        path = Path(self.flow.map_file)
        if not path.is_absolute() and self.base_dir is not None:
            path = self.base_dir / path
        return path

    def replace(self, **changes) -> "Bench":
        """A copy with dotted fields changed, values with or without units:
        ``bench.replace(**{"friction.static_force_pos": "160 N"})``."""
        sections = {name: getattr(self, name) for name in _SECTIONS}
        grouped: dict[str, dict] = {}
        for dotted, value in changes.items():
            sec, _, key = dotted.partition(".")
            if sec not in _SECTIONS or not key:
                raise ParameterError(f"{dotted}: unknown parameter; sections: "
                                     f"{', '.join(_SECTIONS)}")
            grouped.setdefault(sec, {})[key] = value
        for sec, kw in grouped.items():
            sections[sec] = sections[sec].with_changes(**kw)
        return Bench(**sections, base_dir=self.base_dir)

    def to_dict(self) -> dict[str, dict]:
        """The bench as plain data, section by section (values with units)."""
        return {name: getattr(self, name).to_dict() for name in _SECTIONS}

    @classmethod
    def from_dict(cls, data: dict, *, base_dir: Path | None = None) -> "Bench":
        unknown = sorted(set(data) - set(_SECTIONS))
        if unknown:
            raise ParameterError(
                f"[{unknown[0]}]: unknown section; allowed: {', '.join(_SECTIONS)}"
            )
        sections = {}
        for name, sec_cls in _SECTIONS.items():
            if name not in data:
                if name in _OPTIONAL:
                    continue
                raise ParameterError(f"[{name}]: missing section")
            sections[name] = sec_cls.from_dict(data[name])
        return cls(**sections, base_dir=base_dir)

    @classmethod
    def from_toml(cls, path: str | Path) -> "Bench":
        """Read a bench from a TOML file; errors name the file and the field."""
        from pneumadrive.io.files import read_text

        path = Path(path)
        text = read_text(path, "bench parameter file")
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: not valid TOML ({exc})") from None
        try:
            return cls.from_dict(data, base_dir=path.resolve().parent)
        except ParameterError as exc:
            raise ParameterError(f"{path}: {exc}") from None

    def to_toml(self, path: str | Path | None = None) -> str:
        """The bench as TOML text (SI values with units); written to ``path`` if given."""
        lines = ["# pneumadrive bench parameters (SI values with units)"]
        for name in _SECTIONS:
            values = getattr(self, name).to_dict()
            if not values and name in _OPTIONAL:
                continue
            lines.append(f"\n[{name}]")
            for key, value in values.items():
                if isinstance(value, bool):
                    lines.append(f"{key} = {'true' if value else 'false'}")
                elif isinstance(value, (int, float)) or _is_number(value):
                    lines.append(f"{key} = {value}")
                else:
                    lines.append(f'{key} = "{value}"')
        text = "\n".join(lines) + "\n"
        if path is not None:
            Path(path).write_text(text, encoding="utf-8")
        return text


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def default_bench() -> Bench:
    """The default bench: the paper's values and a documented reconstruction of the rest."""
    ref = resources.files("pneumadrive") / "data" / "bench.toml"
    with resources.as_file(ref) as path:
        return Bench.from_toml(path)
