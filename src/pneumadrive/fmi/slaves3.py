"""The FMI 3.0 co-simulation slaves (pythonfmu3) of the drive and of a controller: the
same cores as FMI 2.0's (``_core.py``), with FMI 3.0's types (Float64, Int32), units
declared through pythonfmu3 and the independent variable ``time``.

FMI 3.0 gives the stop time to ``fmi3EnterInitializationMode``, which pythonfmu3 does not
pass on: a drive FMU then grows its buffers as it goes (the numbers are the same: the
chain's noise at a sample depends only on the seed and the sample's index).
"""

from __future__ import annotations

import sys

from pythonfmu3 import (Boolean, DefaultExperiment, Fmi3Causality, Fmi3Initial, Fmi3Slave,
                        Fmi3Status, Fmi3Variability, Float64, Int32)
from pythonfmu3.unit import Unit

from pneumadrive.fmi._core import Adapter, ControllerCore, DriveCore
from pneumadrive.fmi.variables import base_units

TYPES = {"Real": Float64, "Integer": Int32, "Boolean": Boolean}
CAUSALITY = {"input": Fmi3Causality.input, "output": Fmi3Causality.output,
             "parameter": Fmi3Causality.parameter}
FIXED, CONTINUOUS, DISCRETE = (Fmi3Variability.fixed, Fmi3Variability.continuous,
                               Fmi3Variability.discrete)
EXACT, STATUS = Fmi3Initial.exact, Fmi3Status


class _Slave(Adapter, Fmi3Slave):
    """A core behind pythonfmu3's FMI 3.0 interface."""

    lib = sys.modules[__name__]

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._adapt(DefaultExperiment, unit_attribute=True)

    def _before_variables(self) -> None:
        core = self.core
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous,
                                       getter=lambda: core.t0 + core.k * core.sample_time),
                               nested=False)
        units = sorted({v.unit for v in core.table if v.kind == "Real" and v.unit != "1"})
        self.register_units([Unit(u, **base_units(u)) for u in units])

    def setup_experiment(self, start_time):
        self.core.start(start_time, None)


class DriveSlave(_Slave):
    """The drive FMU (FMI 3.0)."""

    core_class = DriveCore


class ControllerSlave(_Slave):
    """The controller FMU (FMI 3.0)."""

    core_class = ControllerCore
