"""pneumadrive: an electropneumatic servo drive with true stick-slip."""

from .errors import ParameterError, SimulationError
from .params import Bench, default_bench
from .result import Event, Result
from .simulate import InitialState, simulate

__all__ = [
    "Bench", "default_bench", "Event", "InitialState", "ParameterError", "Result",
    "SimulationError", "simulate",
]
__version__ = "0.1.0"
