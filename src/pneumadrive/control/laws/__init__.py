"""The position laws, one module each; importing this package registers them all.

To add a law: a module here with its gains dataclass, its kernel and its class (see
:mod:`.base`), and its import below.
"""

from pneumadrive.control.laws.backstepping import Backstepping, BacksteppingGains
from pneumadrive.control.laws.base import LawGains, PositionLaw, law_plugin
from pneumadrive.control.laws.linearising import (FeedbackLinearising, LinearisingGains,
                                                  PositionGains, PositionTracking)
from pneumadrive.control.laws.none import NONE
from pneumadrive.control.laws.pid import PIDFeedforward, PIDGains
from pneumadrive.control.laws.sliding import SlidingGains, SlidingMode
from pneumadrive.control.laws.supertwisting import SuperTwisting, SuperTwistingGains

# the laws a scenario names with ``position_law``, by their plug-in name
POSITION_LAWS = {cls.plugin.name: cls for cls in (PositionTracking, Backstepping, SlidingMode,
                                                  SuperTwisting, PIDFeedforward)}

__all__ = ["Backstepping", "BacksteppingGains", "FeedbackLinearising", "LawGains",
           "LinearisingGains", "NONE", "PIDFeedforward",
           "PIDGains", "POSITION_LAWS", "PositionGains", "PositionLaw", "PositionTracking",
           "SlidingGains", "SlidingMode", "SuperTwisting", "SuperTwistingGains", "law_plugin"]
