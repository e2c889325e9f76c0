"""The position laws, one module each; importing this package registers them all.

To add a law: a module here with its gains dataclass, its kernel and its class (see
:mod:`.base`), and its import below.
"""

from .backstepping import Backstepping, BacksteppingGains
from .base import LawGains, PositionLaw, law_plugin
from .linearising import PositionGains, PositionTracking
from .none import NONE
from .pid import PIDFeedforward, PIDGains
from .sliding import SlidingGains, SlidingMode
from .supertwisting import SuperTwisting, SuperTwistingGains

# the laws a scenario names with ``position_law``, by their plug-in name
POSITION_LAWS = {cls.plugin.name: cls for cls in (PositionTracking, Backstepping, SlidingMode,
                                                  SuperTwisting, PIDFeedforward)}

__all__ = ["Backstepping", "BacksteppingGains", "LawGains", "NONE", "PIDFeedforward",
           "PIDGains", "POSITION_LAWS", "PositionGains", "PositionLaw", "PositionTracking",
           "SlidingGains", "SlidingMode", "SuperTwisting", "SuperTwistingGains", "law_plugin"]
