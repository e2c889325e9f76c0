"""The paper's switching supervisor (section 3.2).

Position control while the trajectory moves; when v_d = 0, |y - y_stop| <= eps1 and
|v| <= eps2 all hold, switch to pressure regulation with the references captured at that
instant (p_P^d, p_N^d := p_P, p_N, then held); back to position control as soon as the
trajectory moves again (v_d != 0). At the start (at rest on a static trajectory) the
same test captures the rest pressures.

One addition to the paper: if the carriage drifts more than ``eps_back`` from y_stop
while its pressures are held (possible when the pressures were captured during a slip,
with a wide eps2: the held force then lies outside the stiction band), the supervisor
returns to position control instead of letting the carriage run to an end stop.

It wraps any position law: a built-in one runs inside the compiled loop; any other
controller (see :mod:`pneumadrive.control.base`) runs on the generic path, with the
same compiled decision and pressure law called from Python.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.errors import ParameterError
from pneumadrive.layout import Slot, fresh
from pneumadrive.params import _q, _Section
from pneumadrive.plugins import PlugIn, register
from pneumadrive.control.base import MODE_POSITION, MODE_PRESSURE, pack_model, start_memory, supervisor_record
from pneumadrive.control.builtin import BuiltinController
from pneumadrive.control.pressure import pressure_command


@kernel
def paper_decide(M, K, H, y, v, p_p, p_n, y_d, v_d):
    """The switching rule; H (mode, held pressures) is updated in place."""
    if H.mode == MODE_POSITION:
        if v_d == 0.0 and abs(y - y_d) <= K.eps1 and abs(v) <= K.eps2:
            H.mode = MODE_PRESSURE
            H.p_p_d = p_p
            H.p_n_d = p_n
    elif v_d != 0.0 or abs(y - y_d) > K.eps_back:
        H.mode = MODE_POSITION


PAPER = register(PlugIn(
    role="supervisor", name="paper", module=__name__,
    kernels={"supervisor_decide": "paper_decide"},
    slots=(Slot("eps1", "m", "position threshold of the switch"),
           Slot("eps2", "m/s", "velocity threshold of the switch"),
           Slot("eps_back", "m", "drift from y_stop that ends the hold")),
    doc="the paper's switching law (section 3.2)"))


@dataclass(frozen=True)
class SwitchTest(_Section):
    """What every switching supervisor takes: the pressure law's gains and the paper's
    switch thresholds."""

    section: ClassVar[str] = "controller"
    k_p: float = _q("1/s", 0.0, 1e6, lo_open=True, doc="pressure law's gain, chamber P",
                    default=300.0)
    k_n: float = _q("1/s", 0.0, 1e6, lo_open=True, doc="pressure law's gain, chamber N",
                    default=300.0)
    eps1: float = _q("m", 0.0, 1.0, lo_open=True, doc="position threshold", default=0.3e-3)
    eps2: float = _q("m/s", 0.0, 10.0, lo_open=True, doc="velocity threshold", default=3e-3)


@dataclass(frozen=True)
class SwitchingParams(SwitchTest):
    """The switching supervisor's gains and thresholds; eps_back defaults to 10 eps1."""

    eps_back: float | None = _q("m", 0.0, 10.0, lo_open=True,
                                doc="drift that ends the hold (default 10 eps1)", default=None)

    def _check(self) -> None:
        if self.eps_back is None:
            object.__setattr__(self, "eps_back", 10.0 * self.eps1)
        if not self.eps_back > self.eps1:
            raise ParameterError(f"controller.eps_back = {self.eps_back!r} m: must be > eps1 = "
                                 f"{self.eps1:g} m")

    def record(self):
        return supervisor_record(PAPER).pack(
            **{f.name: getattr(self, f.name) for f in fields(self)})


class SwitchingSupervisor(BuiltinController):
    """The paper's switching law over a position law (section 3.2).

    ``position`` is a built-in position law alone (compiled path) or any controller
    (generic path; then ``bench`` and ``model`` give the pressure law its model).
    Keyword arguments are :class:`SwitchingParams`: k_p, k_n [1/s], eps1 [m],
    eps2 [m/s], eps_back [m] (default 10 eps1).

    A subclass names another supervisor plug-in and its parameters (``plugin``,
    ``params_class``) and the name a scenario's ``law`` gives it (``name``): the rest is
    the same, and registering its plug-in makes it a scenario's law.
    """

    name = "switching"
    plugin = PAPER
    params_class = SwitchingParams

    def __init_subclass__(cls, **kwargs):
        # the class a scenario's law = name builds: found from the registry
        super().__init_subclass__(**kwargs)
        if "plugin" in cls.__dict__:
            cls.plugin.extra.setdefault("cls", cls)

    def __init__(self, position, *, bench=None, model=None, **params):
        self.params = self.params_class(**params)
        self.position = position
        K = self._constants()
        if isinstance(position, BuiltinController):
            if position._supervisor.name != "none":
                raise ParameterError("position: a law already under a supervisor")
            self._python = None
            super().__init__(position.bench, position.model, law=position._law,
                             gains=position._G, supervisor=self.plugin, constants=K,
                             sample_time=position._sample_time or self._own_sample_time())
            return
        if not (hasattr(position, "step") and hasattr(position, "reset")):
            raise ParameterError(f"position: expected a controller, got {type(position).__name__}")
        if bench is None or model is None:
            raise ParameterError("bench, model: needed to supervise a controller that is not "
                                 "built in (the pressure law uses the control model)")
        from pneumadrive.control.model import as_control_model

        self._python = position
        self.bench, self.model = bench, as_control_model(model)
        self._supervisor = self.plugin
        self._decide = self.plugin.kernel("supervisor_decide")
        self._M = pack_model(bench, model)
        self._K = K
        self._H0 = start_memory(self.plugin, MODE_POSITION)
        self._sample_time = None
        self.reset(None, None)

    def _constants(self):
        return self.params.record()

    def _own_sample_time(self):
        return None  # the paper's rule does not depend on the sample time

    def compiled(self):
        if self._python is not None:
            return None  # a Python law: the generic path
        return super().compiled()

    def reset(self, measurement, reference) -> None:
        if getattr(self, "_python", None) is None:
            super().reset(measurement, reference)
            return
        self._H = fresh(self._H0)
        if measurement is not None:
            self._python.reset(measurement, reference)

    def step(self, t, m, r):
        if self._python is None:
            return super().step(t, m, r)
        self._decide(self._M, self._K, self._H, m.y, m.v, m.p_P, m.p_N, r.y_d, r.v_d)
        if self._H["mode"] >= MODE_PRESSURE:
            return pressure_command(self._M, self._K, m.y, m.v, m.p_P, m.p_N,
                                    float(self._H["p_p_d"]), float(self._H["p_n_d"]))
        return self._python.step(t, m, r)


PAPER.extra.setdefault("cls", SwitchingSupervisor)
