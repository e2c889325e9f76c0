"""The FMI 2.0 co-simulation slaves (pythonfmu) of the drive and of a controller.

An exported FMU holds a two-line script deriving its class from one of these, the
scenario it was exported from (``scenario.toml``) and ``export.json``; the FMU's binary
runs the host's Python, which imports this module from the installed pneumadrive. What
the slaves do is in ``_core.py`` (shared with FMI 3.0's, ``slaves3.py``); this module
gives pythonfmu's types and enumerations. pythonfmu writes no units: the exporter adds
them to modelDescription.xml.
"""

from __future__ import annotations

import sys

from pythonfmu import (Boolean, DefaultExperiment, Fmi2Causality, Fmi2Initial, Fmi2Slave,
                       Fmi2Variability, Integer, Real)
from pythonfmu.enums import Fmi2Status

from pneumadrive.fmi._core import Adapter, ControllerCore, DriveCore, LoopCore

TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean}
CAUSALITY = {"input": Fmi2Causality.input, "output": Fmi2Causality.output,
             "parameter": Fmi2Causality.parameter}
FIXED, CONTINUOUS, DISCRETE = (Fmi2Variability.fixed, Fmi2Variability.continuous,
                               Fmi2Variability.discrete)
EXACT, STATUS = Fmi2Initial.exact, Fmi2Status

#: the FMU scripts' namespaces, one reference each time a script's text runs (pin)
_PINNED: list[dict] = []


def pin(namespace: dict) -> None:
    """Hold one more reference to an FMU script's module namespace.

    pythonfmu 0.7's findClass (PySlaveInstance.cpp) runs the script's text in its
    module's namespace at each instantiation, then calls Py_DECREF on that namespace,
    which PyModule_GetDict lent it: one release too many per instantiation, and the
    second instantiation in a process found the namespace freed ("module has no
    attribute 'PneumadriveDrive'"). The script calls this each time its text runs, so
    every such release is of a reference held here. With a pythonfmu that does not
    release it, one reference an instantiation stays here: the namespace is the
    module's, alive as long as the module anyway.
    """
    _PINNED.append(namespace)


class _Slave(Adapter, Fmi2Slave):
    """A core behind pythonfmu's FMI 2.0 interface."""

    lib = sys.modules[__name__]

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._adapt(DefaultExperiment, unit_attribute=False)

    def setup_experiment(self, start_time, stop_time, tolerance):
        self.core.start(start_time, stop_time)


class DriveSlave(_Slave):
    """The drive FMU (FMI 2.0)."""

    core_class = DriveCore


class ControllerSlave(_Slave):
    """The controller FMU (FMI 2.0)."""

    core_class = ControllerCore


class LoopSlave(_Slave):
    """The closed-loop FMU (FMI 2.0): drive, chain and controller in one."""

    core_class = LoopCore
