"""What every position law shares: its gains as a parameter dataclass, its plug-in.

A position law is one module in this folder with

- a frozen dataclass of its gains (a :class:`LawGains`: fields with units, ranges and
  defaults, the one place they are written);
- a kernel ``command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d) -> u`` [V] (before
  saturation; u_P = u, u_N = -u), with M the control model's record
  (:data:`~pneumadrive.control.base.MODEL`), G its gains' record, L its memory's record,
  the measurement and the reference;
- a :class:`PositionLaw` subclass (the Python object a user builds) whose ``plugin``
  is registered with :func:`law_plugin`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

from pneumadrive.errors import ParameterError
from pneumadrive.layout import Record, Slot
from pneumadrive.params import _Section
from pneumadrive.plugins import PlugIn, register
from pneumadrive.control.builtin import BuiltinController


@dataclass(frozen=True)
class LawGains(_Section):
    """The gains of a position law (fields made with ``params._q``: unit, range, default).

    ``aliases`` maps a scenario file's key to a field (PID's k_pid_p is its k_p, since
    k_p is also the pressure law's gain).
    """

    section: ClassVar[str] = "controller"
    aliases: ClassVar[dict[str, str]] = {}


def gain_slots(gains: type[LawGains], *, sampled: bool = False) -> tuple[Slot, ...]:
    """The record slots of a gains dataclass (plus the sample time of a law with
    integrators)."""
    slots = tuple(Slot(f.name, f.metadata.get("unit", "1"), f.metadata.get("doc", ""))
                  for f in fields(gains) if "unit" in f.metadata)
    if sampled:
        slots += (Slot("ts", "s", "the sample time the law is discretised for"),)
    return slots


def law_plugin(name: str, module: str, kernel: str, gains: type[LawGains], *,
               memory: tuple[Slot, ...] = (), sampled: bool = False, doc: str = "") -> PlugIn:
    """Register a position law."""
    return register(PlugIn(role="law", name=name, module=module,
                           kernels={"law_command": kernel},
                           slots=gain_slots(gains, sampled=sampled), memory=memory, doc=doc,
                           extra={"gains": gains, "sampled": sampled}))


class PositionLaw(BuiltinController):
    """A built-in position law alone (no supervisor): u_P = u, u_N = -u.

    Subclasses set ``plugin`` (from :func:`law_plugin`); ``gains`` is its gains
    dataclass, or keyword arguments of it.
    """

    plugin: ClassVar[PlugIn]

    def __init_subclass__(cls, **kwargs):
        # the class a scenario's position_law builds: found from the registry
        super().__init_subclass__(**kwargs)
        if "plugin" in cls.__dict__:
            cls.plugin.extra.setdefault("cls", cls)

    def __init__(self, bench, model, gains: LawGains | None = None, *,
                 sample_time: float = 1e-3, **kwargs):
        cls = self.plugin.extra["gains"]
        if gains is None:
            gains = cls(**kwargs)
        elif kwargs:
            raise ParameterError(f"controller: give either gains or {sorted(kwargs)[0]}=..., "
                                 "not both")
        if not isinstance(gains, cls):
            raise ParameterError(f"gains: expected {cls.__name__}, got {type(gains).__name__}")
        self.gains = gains
        values = {f.name: getattr(gains, f.name) for f in fields(gains) if "unit" in f.metadata}
        sampled = self.plugin.extra["sampled"]
        if sampled:
            if not (isinstance(sample_time, (int, float)) and 0 < sample_time <= 0.1):
                raise ParameterError(f"controller.sample_time = {sample_time!r} s: allowed "
                                     "range (0, 0.1] s")
            values["ts"] = float(sample_time)
        G = Record(f"gains[{self.plugin.name}]", self.plugin.slots).pack(**values)
        super().__init__(bench, model, law=self.plugin, gains=G,
                         sample_time=float(sample_time) if sampled else None)
