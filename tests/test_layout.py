"""The declared structures: packers, index constants, records and plug-ins agree."""

import dataclasses

import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

import pneumadrive as pn
from pneumadrive import plugins
from pneumadrive.control.base import MODEL, SUPERVISOR_MEMORY, pack_model, supervisor_record
from pneumadrive.control.laws import position_laws
from pneumadrive.layout import Record, Slot
from pneumadrive.engine.loop.build import plant_module
from pneumadrive.engine.loop.signals import CONTROL_SIGNALS, SIGNALS
from pneumadrive.plant import state
from pneumadrive.plant.drive import CORE, pack, plant_plugins
from pneumadrive.sensing.sensors import SENSORS, SensorChain, pack_sensors


def test_state_constants_are_the_declarations_order():
    names = {"y": state.Y, "v": state.V, "p_P": state.PP, "p_N": state.PN, "x_P": state.XP,
             "dx_P": state.XP1, "ddx_P": state.XP2, "x_N": state.XN, "dx_N": state.XN1,
             "ddx_N": state.XN2, "theta_P": state.TH_P, "theta_N": state.TH_N, "z": state.Z}
    assert set(names) == set(state.STATE.names)
    for name, index in names.items():
        assert state.STATE.index[name] == index, name
    assert state.NX == len(state.STATE.names)


def test_a_record_refuses_a_missing_or_an_unknown_slot():
    rec = Record("r", (Slot("a", "m"), Slot("b", "s"), Slot("flag", kind="?")))
    with pytest.raises(TypeError, match=r"missing slots \['b', 'flag'\]"):
        rec.pack(a=1.0)
    with pytest.raises(TypeError, match=r"unknown slots \['c'\]"):
        rec.pack(a=1.0, b=2.0, flag=True, c=3.0)
    r = rec.pack(a=1.0, b=2.0, flag=True)
    assert rec.as_dict(r) == {"a": 1.0, "b": 2.0, "flag": True}
    with pytest.raises(ValueError, match="declared twice"):
        Record("r", (Slot("a"), Slot("a")))


def test_the_plant_record_is_filled_slot_by_slot_from_the_bench(bench):
    P, T = pack(bench, 293.15, 293.15)
    friction, flow, chamber = plant_plugins(bench)
    declared = [s.name for s in CORE + friction.slots + flow.slots + chamber.slots]
    assert list(P.dtype.names) == declared
    for plugin in (friction, flow, chamber):
        assert set(plugin.pack(bench)) == {s.name for s in plugin.slots}, plugin.name
    assert P["mass"] == bench.load.mass and P["fs_pos"] == bench.friction.static_force_pos
    assert P["c_leak"] == bench.flow.leak_fraction * bench.flow.max_conductance
    assert T.size == 0  # the analytic map has no table


def test_each_law_record_is_its_gains_dataclass(bench):
    model, _ = pn.identify(bench)
    for name, cls in position_laws().items():
        gains_cls = cls.plugin.extra["gains"]
        fields = [f.name for f in dataclasses.fields(gains_cls) if "unit" in f.metadata]
        slots = [s.name for s in cls.plugin.slots]
        assert slots == fields + (["ts"] if cls.plugin.extra["sampled"] else []), name
        law = cls(bench, model)
        spec = law.compiled()
        for f in fields:
            assert spec.gains[f] == getattr(law.gains, f), (name, f)
    M = pack_model(bench, model)
    assert list(M.dtype.names) == list(MODEL.names)
    np.testing.assert_array_equal(M["psi_pos"], model.psi_pos)


def test_a_slot_of_another_structure_cannot_be_read(bench):
    """The trap of the old flat vectors (MASS at slot 0 of one, 6 of another): a kernel
    reading a controller slot from the plant's record does not compile."""
    P, _ = pack(bench, 293.15, 293.15)

    @njit
    def wrong(P):
        return P.eps1

    @njit
    def right(P):
        return P.mass

    assert right(P) == bench.load.mass
    with pytest.raises((TypingError, KeyError), match="eps1"):
        wrong(P)


def test_signals_of_a_result_are_the_declared_ones(bench):
    traj = pn.load_scenario("paper-fig9").trajectory
    model, _ = pn.identify(bench)
    r = pn.simulate(bench, pn.PositionTracking(bench, model), trajectory=traj, duration=0.5)
    expected = [n for n in SIGNALS.names if n != "z"] + list(CONTROL_SIGNALS.names)
    assert r.names == expected
    assert all(r.units[n] == (SIGNALS.units | CONTROL_SIGNALS.units)[n] for n in expected)


def test_the_simulation_error_names_the_declared_state(bench):
    with pytest.raises(pn.SimulationError) as info:
        # an absurd viscous coefficient on a tiny mass makes the explicit step blow up
        stiff = bench.replace(**{"load.mass": 1e-4, "load.viscous_friction": 1e6})
        t = np.arange(200) * 1e-3
        pn.simulate(stiff, np.column_stack([np.sin(40 * t), -np.sin(40 * t)]) * 10,
                    initial=pn.InitialState(velocity=0.1))
    assert list(info.value.state) == list(state.STATE.names)


def test_generated_state_helpers_follow_the_declared_size(bench):
    mod = plant_module(*plant_plugins(bench))
    x = tuple(float(i) for i in range(state.NX))
    assert mod._axpy(x, 2.0, x) == tuple(3.0 * v for v in x)
    assert mod._as_tuple(np.arange(state.NX, dtype=float)) == x


def test_every_registered_plugin_provides_its_roles_kernels():
    for role, names in plugins.ROLES.items():
        for name in plugins.available(role):
            plugin = plugins.get(role, name)
            for kernel_name in names:
                assert callable(plugin.kernel(kernel_name)), (role, name, kernel_name)
    with pytest.raises(pn.ParameterError, match=r"friction.model = 'dahl': must be one of"):
        plugins.get("friction", "dahl", field_name="friction.model")


def test_sensor_and_supervisor_records_are_declared(bench):
    S = pack_sensors(SensorChain(acceleration="levant2"), 0.5, 1e-3, 2)
    assert list(S.dtype.names) == list(SENSORS.names)
    assert bool(S["second_order"]) and not bool(S["ideal"])
    paper = plugins.get("supervisor", "paper")
    assert supervisor_record(paper).names == ("k_p", "k_n", "eps1", "eps2", "eps_back")
    assert SUPERVISOR_MEMORY.dtype["mode"] == np.int64


def test_a_table_records_each_signal_as_a_contiguous_row():
    from pneumadrive.layout import Table

    table = Table("demo", (Slot("a", "m"), Slot("b", "V")))
    assert table.index.a == 0 and table.index.b == 1
    data = table.empty(5)
    data[table.index.b] = np.arange(5.0)
    cols = table.columns(data)
    assert cols["b"].flags.c_contiguous and np.shares_memory(cols["b"], data)
    assert list(cols["b"]) == [0.0, 1.0, 2.0, 3.0, 4.0]
    with pytest.raises(TypeError, match="demo"):
        table.columns(data.T)
    with pytest.raises(ValueError, match="scalar floats"):
        Table("bad", (Slot("n", kind="i8"),))
    assert [n for n in SIGNALS.names] == list(SIGNALS.index._fields)
