"""The compiled plant and closed loop for a set of plug-ins (see :mod:`pneumadrive.jit.codegen`).

The plant module is the text of ``_plant_template.py`` with the friction, flow and
chamber plug-ins' kernels imported under their role's names and the state-tuple helpers derived
from :data:`~pneumadrive.plant.state.STATE`; the loop module, ``_loop_template.py``
importing from a plant module and a controller module
(:func:`pneumadrive.control.builtin.control_module`).
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

from pneumadrive.jit.codegen import fill, load, plugin_imports, traced
from pneumadrive.control.builtin import control_module
from pneumadrive.plant.events import compiled_source
from pneumadrive.plant.state import STATE
from pneumadrive.plugins import PlugIn

_HERE = Path(__file__).parent
# spool states are flushed to zero below 1e-150 V (subnormals)
SPOOL_SLOTS = ("x_P", "dx_P", "ddx_P", "x_N", "dx_N", "ddx_N")


def _template(name: str) -> str:
    return (_HERE / name).read_text(encoding="utf-8")


def state_helpers() -> list[str]:
    """Source of the kernels on the state tuple, for the state declared in STATE."""
    n = STATE.size
    idx = range(n)
    flush = {STATE.index[name] for name in SPOOL_SLOTS}
    lines = ["from pneumadrive.jit.dispatcher import kernel as _kernel", "", "",
             "@_kernel", "def _axpy(x, h, k):",
             "    return (" + ", ".join(f"x[{i}] + h * k[{i}]" for i in idx) + ")", "", "",
             "@_kernel", "def _rk4_sum(x, h, a, b, c, d):", "    w = h / 6.0",
             "    return (" + ", ".join(f"x[{i}] + w * (a[{i}] + 2.0 * (b[{i}] + c[{i}]) + d[{i}])"
                                       for i in idx) + ")", "", "",
             "@_kernel", "def _flush(z):",
             "    # Spool states decaying under a constant command reach subnormal floats,",
             "    # which make every operation on them ~100 times slower; below 1e-150 V",
             "    # they are zero.",
             "    return z if abs(z) > 1e-150 else 0.0", "", "",
             "@_kernel", "def _flush_spools(z):",
             "    return (" + ", ".join(f"_flush(z[{i}])" if i in flush else f"z[{i}]"
                                       for i in idx) + ")", "", "",
             "@_kernel", "def _seize_spool(x, first):",
             "    # the state with spool ``first``'s two derivatives zero (a seizure)",
             "    return (" + ", ".join(f"0.0 if {i} == first + 1 or {i} == first + 2 else x[{i}]"
                                       for i in idx) + ")", "", "",
             "@_kernel", "def _as_tuple(a):",
             "    return (" + ", ".join(f"a[{i}]" for i in idx) + ")", ""]
    return lines


@traced
@cache
def plant_module(friction: PlugIn, flow: PlugIn, chamber: PlugIn):
    """The compiled plant (integrator, events, open loop, generic path) for these plug-ins."""
    text = _template("_plant_template.py")
    header = (f'"""Generated for friction={friction.name}, flow={flow.name}, '
              f'chamber={chamber.name}."""\n')
    text = fill(fill(text, "plug-ins", plugin_imports([friction, flow, chamber])),
                "state helpers", state_helpers())
    text = header + fill(text, "event locator", [compiled_source("_step_to", "_value_at")])
    return load("plant", text, [friction, flow, chamber])


@traced
@cache
def loop_module(friction: PlugIn, flow: PlugIn, chamber: PlugIn, law: PlugIn,
                supervisor: PlugIn, hooks: bool = False):
    """The compiled closed loop for this plant and this controller; ``hooks``: the one
    called with faults or a guard (the same text, its own module and cache entry, so that
    whether it is compiled is known apart from the one without: run_closed_loop)."""
    plant = plant_module(friction, flow, chamber)
    control = control_module(law, supervisor)
    lines = [f"from {plant.__name__} import (_as_tuple, acceleration, measure_plant,"
             " plant_faults, record, sample, saturate, store)",
             f"from {control.__name__} import control_step"]
    text = _template("_loop_template.py")
    header = (f'"""Generated for friction={friction.name}, flow={flow.name}, '
              f'chamber={chamber.name}, law={law.name}, supervisor={supervisor.name}'
              f'{", with the fault and guard hooks" if hooks else ""}."""\n')
    text = header + fill(text, "plug-ins", lines)
    return load("loop", text, [friction, flow, chamber, law, supervisor])


#: the plant's kernels a closed loop's compile waits for when another process compiles
#: them ahead (compile_plant_ahead): the integrator's step and the step with events, with
#: everything they call, about half of what the closed loop's compile takes
AHEAD = ("rk4_step", "_advance_with_events")


def compile_rest_mode_ahead(bench) -> None:
    """Compile the plant's ``start_mode`` for ``bench`` into the disk cache, typed as
    :func:`pneumadrive.engine.simulate.initial_vector` calls it from Python (the plant's record,
    the state as a float array, the end stop as an int): a run's first kernel after the
    identification, which the command line's forked copy compiles first on a first run."""
    import numba
    import numpy as np

    from pneumadrive.plant.state import NX

    plant, P, _ = _packed(bench)
    plant.start_mode.compile((numba.typeof(P), numba.typeof(np.zeros(NX)), numba.int64))


def _packed(bench):
    """(the plant module, its record, its flow table) for ``bench``: what the kernels
    compiled ahead are typed by (the values do not matter, the layouts do)."""
    from pneumadrive.plant.drive import pack, plant_plugins

    t_s = bench.supply.supply_temperature
    return (plant_module(*plant_plugins(bench)),) + tuple(pack(bench, t_s, t_s))


def compile_plant_ahead(bench) -> str:
    """Compile the integrator's kernels (:data:`AHEAD`, with their callees) for
    ``bench`` into the disk cache, typed as the closed loop calls them; returns the plant
    module's name.

    The types are those ``advance`` passes in ``run_closed_loop``: the state tuple, the
    friction mode as the discrete record holds it, floats, the plant's record and flow
    table, the event buffer. A record's type depends on the plug-ins' layouts, not on the
    values, so a default state gives it. Another process compiling the closed loop for
    this bench then loads these kernels from the cache instead of compiling them
    (tests/test_kernels.py checks that it does, which checks the types); on a first run
    the command line's forked copy runs this (:mod:`pneumadrive.engine.ahead`).
    """
    import numba
    import numpy as np

    from pneumadrive.plant.state import DISCRETE, NX

    plant, P, T = _packed(bench)
    D = DISCRETE.pack(mode=0, stop=0, u_in_p=0.0, u_in_n=0.0)
    f8 = numba.float64
    x, p, t, d = numba.types.UniTuple(f8, NX), numba.typeof(P), numba.typeof(T), numba.typeof(D)
    events = tuple(numba.typeof(a) for a in (np.empty(1), np.empty(1, dtype=np.int64),
                                             np.zeros(1, dtype=np.int64)))
    plant.rk4_step.callee.compile((x, d.typeof("mode"), f8, f8, f8, p, t))
    plant._advance_with_events.callee.compile((x, d, f8, f8, f8, f8, p, t) + events)
    return plant.__name__
