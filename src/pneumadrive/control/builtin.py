"""The built-in controllers: a position-law plug-in under a supervisor plug-in, compiled.

The Python object packs its records once. Its ``step`` calls the same compiled kernel
as the loop (:func:`control_module`), so both paths give the same
commands to the bit; ``compiled()`` hands the plug-ins and records to the compiled loop.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pneumadrive.jit.codegen import fill, load, plugin_imports, traced
from pneumadrive.layout import Record, cell, fresh
from pneumadrive.plugins import PlugIn, get
from pneumadrive.control.base import MODE_POSITION, Measurement, Reference, pack_model, start_memory, supervisor_record


@traced
@cache
def control_module(law: PlugIn, supervisor: PlugIn):
    """The compiled controller step (``_step_template.py``) for a position law under a
    supervisor."""
    text = (Path(__file__).parent / "_step_template.py").read_text(encoding="utf-8")
    header = f'"""Generated for law={law.name}, supervisor={supervisor.name}."""\n'
    return load("control", header + fill(text, "plug-ins", plugin_imports([law, supervisor])),
                [law, supervisor])


class CompiledControl(NamedTuple):
    """What the compiled loop needs of a built-in controller (fresh memories)."""

    law: PlugIn
    supervisor: PlugIn
    model: np.void        # MODEL
    gains: np.void        # the law's gains
    memory: np.void       # the law's memory
    constants: np.void    # the supervisor's constants
    state: np.void        # the supervisor's memory (SUPERVISOR_MEMORY first)
    sample_time: float | None  # the sample time the law is discretised for, if any


class BuiltinController:
    """A position law (``law``, its gains record ``gains``) under a supervisor.

    ``supervisor`` defaults to ``"none"`` (position control only); its record holds the
    pressure law's gains and its thresholds; ``mode`` and the pressure references start
    as given.
    """

    name = "builtin"

    def __init__(self, bench, model, *, law: PlugIn, gains: np.void,
                 supervisor: PlugIn | None = None, constants: np.void | None = None,
                 mode: int = MODE_POSITION, p_p_d: float = 0.0, p_n_d: float = 0.0,
                 sample_time: float | None = None):
        from pneumadrive.control.model import as_control_model

        self.bench = bench
        self.model = model = as_control_model(model)
        self._law = law
        self._supervisor = supervisor or get("supervisor", "none")
        self._M = pack_model(bench, model)
        self._G = gains
        self._memory = Record(f"memory[{law.name}]", law.memory)
        if constants is None:
            record = supervisor_record(self._supervisor)
            constants = record.pack(**{n: 0.0 for n in record.names})
        self._K = constants
        self._H0 = start_memory(self._supervisor, mode, p_p_d, p_n_d)
        self._sample_time = sample_time
        self._kernel = None
        self.reset(None, None)

    def compiled(self) -> CompiledControl:
        """(plug-ins, records with fresh memories) for the compiled loop."""
        return CompiledControl(self._law, self._supervisor, self._M, self._G,
                               self._memory.zeros(), self._K,
                               fresh(self._H0), self._sample_time)

    def reset(self, measurement: Measurement | None, reference: Reference | None) -> None:
        self._L = self._memory.zeros()
        self._H = fresh(self._H0)
        self._cells = tuple(cell(r) for r in (self._M, self._G, self._L, self._K, self._H))

    def step(self, t: float, m: Measurement, r: Reference) -> tuple[float, float]:
        if self._kernel is None:
            self._kernel = control_module(self._law, self._supervisor).controller_sample
        return self._kernel(*self._cells, m.y, m.v, m.a, m.p_P, m.p_N, r.y_d, r.v_d, r.a_d,
                            r.j_d)

    def monitor(self) -> tuple[int, float, float]:
        H = self._H
        return int(H["mode"]), float(H["p_p_d"]), float(H["p_n_d"])
