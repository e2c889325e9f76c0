"""pneumadrive: an electropneumatic servo drive with true stick-slip.

The public API, by step of an experiment:

- parameters: :class:`Bench`, :func:`default_bench`, :class:`FlowMap`
- plant alone: :func:`simulate` (open loop), :class:`InitialState`, :func:`friction_rig`,
  :func:`rest_pressures`
- control model: :func:`identify`, :class:`ControlModel`
- control laws: :class:`PositionTracking`, :class:`PositionGains`,
  :class:`PressureRegulation`, :class:`SwitchingSupervisor`; the other position laws
  :class:`Backstepping`, :class:`SlidingMode`, :class:`SuperTwisting`,
  :class:`PIDFeedforward`; the contract :class:`Controller` with :class:`Measurement`
  and :class:`Reference`
- measurement: :class:`SensorChain`
- trajectories: :class:`Trajectory`, :class:`Move`
- experiments: :func:`load_scenario`, :func:`run_scenario`, :func:`compute_metrics`,
  :class:`Scenario`; campaigns over parameters and seeds: :func:`sweep`
- results and figures: :class:`Result`, :class:`Event`, :func:`plot_drive`,
  :func:`plot_experiment`, :func:`plot_identification`
"""

from .control.base import Controller, Measurement, Reference
from .control.laws import (Backstepping, PIDFeedforward, PositionGains, PositionTracking,
                           SlidingMode, SuperTwisting)
from .control.model import ControlModel, IdentificationError, identify
from .control.supervisors import PressureRegulation, SwitchingSupervisor
from .errors import ParameterError, SimulationError
from .metrics import MetricOptions, compute_metrics
from .params import Bench, default_bench
from .plant.equilibrium import rest_pressures
from .plant.flow import FlowMap
from .result import Event, Result
from .scenario import Experiment, Scenario, load_scenario, run_scenario
from .sensing.sensors import SensorChain
from .simulate import InitialState, simulate
from .trajectory import Move, Trajectory

__all__ = [
    "Backstepping", "Drive", "PIDFeedforward", "SensorChain", "SlidingMode", "SuperTwisting",
    "Bench", "ControlModel", "Controller", "Event", "Experiment", "FlowMap",
    "IdentificationError",
    "InitialState", "Measurement", "MetricOptions", "Move", "ParameterError", "PositionGains",
    "PositionTracking", "PressureRegulation", "Reference", "Result", "Scenario",
    "SimulationError", "SwitchingSupervisor", "Trajectory", "compute_metrics", "default_bench",
    "friction_rig", "identify", "load_scenario", "plot_drive", "plot_experiment",
    "plot_identification", "rest_pressures", "run_scenario", "simulate", "sweep",
]
from ._version import __version__  # noqa: E402

# loaded when first asked for: the figures need matplotlib (0.45 s of import); the
# campaign runner, the steppable drive and the friction rig are not needed for a run
_LAZY = {"plot_drive": "plots", "plot_experiment": "plots", "plot_identification": "plots",
         "sweep": "campaign", "Drive": "steppable", "friction_rig": "plant.rig"}


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module

        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pneumadrive' has no attribute {name!r}")
