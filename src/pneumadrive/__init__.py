"""pneumadrive: an electropneumatic servo drive with true stick-slip.

The public API, by step of an experiment:

- parameters: :class:`Bench`, :func:`default_bench`, :class:`FlowMap`
- plant alone: :func:`simulate` (open loop), :class:`InitialState`, :func:`friction_rig`,
  :func:`rest_pressures`; the drive stepped from your own loop: :class:`Drive`, and
  linearised at an :class:`OperatingPoint` (``Drive.trim``, ``Drive.linearize``)
- control model: :func:`identify`, :class:`ControlModel`, :class:`IdentificationError`
- position laws, each with its gains: :class:`FeedbackLinearising` (Eq. 19, also named
  :class:`PositionTracking`) with :class:`LinearisingGains` (:class:`PositionGains`),
  :class:`Backstepping` with :class:`BacksteppingGains`, :class:`SlidingMode` with
  :class:`SlidingGains`, :class:`SuperTwisting` with :class:`SuperTwistingGains`,
  :class:`PIDFeedforward` with :class:`PIDGains`
- pressure regulation and supervisors: :class:`PressureRegulation`;
  :class:`SwitchingSupervisor` (the paper's) with :class:`SwitchingParams`,
  :class:`RobustSwitching` with :class:`RobustParams`, :class:`SettleSwitching` with
  :class:`SettleParams`; the contract :class:`Controller` with :class:`Measurement`
  and :class:`Reference`
- measurement: :class:`SensorChain`
- faults and the guard: :class:`Fault`, :class:`Guard`, :func:`fault_case` (the named
  cases of ``pneumadrive.faults.CASES``)
- trajectories: :class:`Trajectory`, :class:`Move` (a move, or with a blend a
  constant-speed ramp), :class:`Wave` (a sine or a chirp), :class:`RecordedReference` (a
  reference read from a CSV file)
- experiments: :func:`load_scenario`, :func:`run_scenario`, :class:`Scenario`,
  :class:`Experiment`; campaigns over parameters and seeds: :func:`sweep`
- results and figures: :class:`Result`, :class:`Event`, :func:`compute_metrics` with
  :class:`MetricOptions`, :func:`plot_drive`, :func:`plot_experiment`,
  :func:`plot_identification`
- calibration to recordings of one's own drive: :func:`calibrate` (giving a
  :class:`Calibration`), :func:`read_recording` (a drive recording or a friction test), :func:`fit_friction_tests` (seal friction, its static
  and Coulomb forces growing with the chambers' pressures: :class:`SealFriction`) and
  :func:`leave_one_pressure_out`
- errors: :class:`ParameterError` (a ``ValueError``), :class:`SimulationError`
"""

# Every public name is loaded when first used (PEP 562): ``import pneumadrive`` costs
# nothing, a figure process never loads numba, and a run loads what it runs.
_LAZY = {
    "Controller": "control.base", "Measurement": "control.base", "Reference": "control.base",
    **dict.fromkeys(("Backstepping", "BacksteppingGains", "FeedbackLinearising",
                     "LinearisingGains", "PIDFeedforward", "PIDGains", "PositionGains",
                     "PositionTracking", "SlidingGains", "SlidingMode", "SuperTwisting",
                     "SuperTwistingGains"), "control.laws"),
    "ControlModel": "control.model", "IdentificationError": "control.model",
    "identify": "control.model",
    **dict.fromkeys(("PressureRegulation", "RobustParams", "RobustSwitching",
                     "SettleParams", "SettleSwitching", "SwitchingParams",
                     "SwitchingSupervisor"), "control.supervisors"),
    "ParameterError": "errors", "SimulationError": "errors",
    "Bench": "params", "default_bench": "params",
    "rest_pressures": "plant.equilibrium", "FlowMap": "plant.flow",
    "friction_rig": "plant.rig",
    "SensorChain": "sensing.sensors",
    "Fault": "faults", "Guard": "faults", "fault_case": "faults",
    "Move": "trajectory", "Trajectory": "trajectory", "Wave": "trajectory",
    "RecordedReference": "trajectory",
    "InitialState": "engine.simulate", "simulate": "engine.simulate",
    "Drive": "engine.steppable", "OperatingPoint": "engine.linearize",
    "Event": "results.result", "Result": "results.result",
    "MetricOptions": "results.metrics", "compute_metrics": "results.metrics",
    "plot_drive": "results.plots", "plot_experiment": "results.plots",
    "plot_identification": "results.plots",
    "Experiment": "experiments.scenario", "Scenario": "experiments.scenario",
    "load_scenario": "experiments.scenario", "run_scenario": "experiments.scenario",
    "sweep": "experiments.campaign",
    "read_recording": "calibration.recording",
    "calibrate": "calibration.calibrate", "Calibration": "calibration.calibrate",
    **dict.fromkeys(("SealFriction", "fit_friction_tests", "leave_one_pressure_out"),
                    "calibration.friction_tests"),
}

__all__ = sorted(_LAZY)
from pneumadrive._version import __version__  # noqa: E402


def __getattr__(name: str):
    if name in _LAZY:
        from importlib import import_module

        value = getattr(import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pneumadrive' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
