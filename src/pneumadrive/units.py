"""Physical units of parameters: parsing ``"80 mm"`` into SI, and naming the SI unit.

A quantity in a parameter file is either a bare number, taken in the field's SI unit,
or a string ``"<number> <unit>"`` with a unit of the field's dimension.
"""

from __future__ import annotations

import math
import re

from pneumadrive.errors import ParameterError

# SI unit of a dimension -> {accepted spelling: factor to SI}
_UNITS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6},
    "m^2": {"m^2": 1.0, "cm^2": 1e-4, "mm^2": 1e-6},
    "m^3": {"m^3": 1.0, "L": 1e-3, "cm^3": 1e-6, "mm^3": 1e-9},
    "kg": {"kg": 1.0, "g": 1e-3},
    "kg/m^3": {"kg/m^3": 1.0},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "bar": 1e5},
    "N": {"N": 1.0, "kN": 1e3},
    "N/s": {"N/s": 1.0, "N/ms": 1e3, "kN/s": 1e3},
    "Pa/s": {"Pa/s": 1.0, "kPa/s": 1e3, "bar/s": 1e5, "mbar/s": 1e2, "MPa/s": 1e6},
    "N/m": {"N/m": 1.0, "N/mm": 1e3, "N/um": 1e6},
    "N s/m": {"N s/m": 1.0, "N/(m/s)": 1.0},
    "N/Pa": {"N/Pa": 1.0, "N/bar": 1e-5, "N/kPa": 1e-3, "N/MPa": 1e-6},
    "s/m": {"s/m": 1.0},
    "K": {"K": 1.0},
    "J/(kg K)": {"J/(kg K)": 1.0},
    "W/(m^2 K)": {"W/(m^2 K)": 1.0, "W/(m2 K)": 1.0},
    "Hz": {"Hz": 1.0, "kHz": 1e3},
    "V": {"V": 1.0, "mV": 1e-3},
    "s": {"s": 1.0, "ms": 1e-3},
    "m/s": {"m/s": 1.0, "mm/s": 1e-3},
    "m/s^2": {"m/s^2": 1.0},
    "1/s": {"1/s": 1.0, "rad/s": 1.0},
    "1/s^2": {"1/s^2": 1.0},
    "1/s^3": {"1/s^3": 1.0},
    "m/s^3": {"m/s^3": 1.0},
    "V/m": {"V/m": 1.0, "V/mm": 1e3},
    "V/(m s)": {"V/(m s)": 1.0},
    "V s/m": {"V s/m": 1.0},
    "V s^2/m": {"V s^2/m": 1.0},
    "m^3/(s Pa)": {"m^3/(s Pa)": 1.0, "L/(min bar)": 1e-3 / 60.0 / 1e5},
    "1": {"": 1.0, "1": 1.0, "%": 1e-2},
}


_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
# gauge pressures: "7 barg", "7 bar(g)", "90 psig", "90 psi(g)" -> relative to the atmosphere
_GAUGE = re.compile(r"^(.*?)(?:g|\(g\))$")


def parse_quantity(field: str, value: object, unit: str, *,
                   atmosphere: float | None = None) -> float:
    """Return ``value`` in the SI unit ``unit``.

    Parameters
    ----------
    field : str
        Dotted name of the parameter, for error messages.
    value : float or str
        A number (already in ``unit``) or a string ``"<number> <unit>"`` (the space may
        be left out: ``"17kg"``). Units of the built-in table are read at once; any other
        unit of the right dimension (``"101.5 psi"``, ``"3.15 in"``, ``"20 degC"``,
        ``"1.2 dm^3/(s bar)"``) through pint, if installed (the ``units`` extra).
        A pressure may be a gauge pressure (``"6 barg"``, ``"6 bar(g)"``, ``"87 psig"``)
        where the bench's ``atmosphere`` [Pa] is known.
    unit : str
        The field's SI unit, a key of the unit table.
    """
    if isinstance(value, bool):
        raise ParameterError(f"{field} = {value!r}: expected a number in {unit}, not a boolean")
    import numbers

    if isinstance(value, numbers.Real):  # int, float and NumPy's scalars (np.float32 ...)
        number = float(value)
    elif isinstance(value, str):
        m = _NUMBER.match(value)
        if m is None and re.match(r"^\s*[-+]?(nan|inf|infinity)\b", value, re.I):
            raise ParameterError(f"{field} = {value!r}: must be finite")
        if m is None:
            raise ParameterError(
                f"{field} = {value!r}: expected '<number> <unit>' with unit one of "
                f"{_allowed(unit)}"
            )
        number, spelled = float(m.group(1)), m.group(2)
        factors = _UNITS[unit]
        if spelled in factors:
            number *= factors[spelled]
        else:
            gauge = _GAUGE.match(spelled) if unit == "Pa" else None
            if gauge and gauge.group(1) and (gauge.group(1) in factors
                                             or _pint_factor(gauge.group(1), unit) is not None):
                if atmosphere is None:
                    raise ParameterError(f"{field} = {value!r}: a gauge pressure needs the "
                                         "bench's atmosphere here; give it absolute")
                base = gauge.group(1)
                f = factors.get(base) or _pint_factor(base, unit)
                number = number * f + atmosphere
            else:
                number = _pint_convert(field, value, number, spelled, unit)
    else:
        raise ParameterError(
            f"{field} = {value!r}: expected a number in {unit} or a string '<number> <unit>'"
        )
    if not math.isfinite(number):
        raise ParameterError(f"{field} = {value!r}: must be finite")
    return number


_REGISTRY = None


def _pint_unit(text: str) -> str:
    return text.replace("^", "**").replace(" ", "*")


def _registry():
    global _REGISTRY
    if _REGISTRY is None:
        import pint

        _REGISTRY = pint.UnitRegistry()
    return _REGISTRY


def _pint_factor(spelled: str, unit: str) -> float | None:
    """The factor from ``spelled`` to ``unit`` (a unit without an offset), or None."""
    try:
        ureg = _registry()
        return float(ureg.Quantity(1.0, _pint_unit(spelled)).to(_pint_unit(unit)).magnitude)
    except Exception:
        return None


def _pint_convert(field: str, value: str, number: float, spelled: str, unit: str) -> float:
    try:
        ureg = _registry()
    except ImportError:
        raise ParameterError(f"{field} = {value!r}: unit {spelled or '(none)'!r} is not one of "
                             f"{_allowed(unit)} (pip install 'pneumadrive[units]' for any other "
                             "unit, through pint)") from None
    try:
        target = "K" if unit == "K" else _pint_unit(unit)
        return float(ureg.Quantity(number, _pint_unit(spelled)).to(target).magnitude)
    except Exception as exc:
        raise ParameterError(f"{field} = {value!r}: cannot read {spelled!r} as a unit of "
                             f"{unit} ({type(exc).__name__})") from None


def format_quantity(value: float, unit: str) -> str:
    """Format an SI value with its unit so that :func:`parse_quantity` reads it back exactly."""
    return repr(float(value)) if unit == "1" else f"{float(value)!r} {unit}"


def _allowed(unit: str) -> str:
    names = [u for u in _UNITS[unit] if u]
    return "{" + ", ".join(names) + "}"
