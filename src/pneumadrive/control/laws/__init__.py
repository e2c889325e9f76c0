"""The position laws, one module each; importing this package registers them all.

To add a law: a module with its gains dataclass, its kernel and its class (see
:mod:`.base`); here, with its import below; outside the package, imported by an entry
point or a scenario's ``plugins`` (:mod:`pneumadrive.plugins`). A scenario names any
registered law with ``position_law`` (:func:`position_laws`).
"""

from pneumadrive.errors import ParameterError
from pneumadrive.control.laws.backstepping import Backstepping, BacksteppingGains
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin
from pneumadrive.control.laws.linearising import (FeedbackLinearising, LinearisingGains,
                                                  PositionGains, PositionTracking)
from pneumadrive.control.laws.none import NONE
from pneumadrive.control.laws.pid import PIDFeedforward, PIDGains
from pneumadrive.control.laws.sliding import SlidingGains, SlidingMode
from pneumadrive.control.laws.supertwisting import SuperTwisting, SuperTwistingGains

_CHECKED: set = set()


def position_laws() -> dict[str, type]:
    """The laws a scenario names with ``position_law``, by their plug-in name: every
    registered law with a class (built in, from an entry point or a scenario's
    ``plugins``). A law's gain named like a supervisor's key (``k_p``, ``eps1`` ...) must
    have an alias, the scenario's key for it (PID's ``k_pid_p``): else the two would
    clash in ``[controller]``; that is refused here, naming the law."""
    from dataclasses import fields

    from pneumadrive.control.supervisors import RobustParams, SettleParams, SwitchingParams
    from pneumadrive.plugins import _REGISTRY, _load_builtins

    _load_builtins()
    keys = {f.name for c in (SwitchingParams, RobustParams, SettleParams) for f in fields(c)}
    out = {}
    for name, plugin in sorted(_REGISTRY["law"].items()):
        cls = plugin.extra.get("cls")
        if cls is None:
            continue
        if plugin not in _CHECKED:
            gains = plugin.extra["gains"]
            aliased = set(gains.aliases.values())
            clash = sorted(f.name for f in fields(gains) if "unit" in f.metadata
                           and f.name in keys and f.name not in aliased)
            if clash:
                raise ParameterError(
                    f"law {name!r} ({plugin.module}): its gain {clash[0]!r} is also a "
                    f"supervisor's key in [controller]; give it another name, or an alias: "
                    f"{gains.__name__}.aliases = {{'{name.replace('-', '_')}_{clash[0]}': "
                    f"'{clash[0]}'}}")
            _CHECKED.add(plugin)
        out[name] = cls
    return out

__all__ = ["Backstepping", "BacksteppingGains", "FeedbackLinearising", "LawGains",
           "LinearisingGains", "NONE", "PIDFeedforward",
           "PIDGains", "PositionGains", "PositionLaw", "PositionTracking",
           "SlidingGains", "SlidingMode", "SuperTwisting", "SuperTwistingGains", "law_plugin",
           "position_laws"]
