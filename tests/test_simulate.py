"""The sampled-data simulator: accuracy against an independent SciPy solution, order of
the scheme, invariants, errors and the Result."""

import csv

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pneumadrive as pn
from conftest import balanced_pressures
from reference import ReferenceDrive

TS = 1e-3


@pytest.fixture(scope="module")
def open_loop_case(bench):
    """5 s of a 1 V, 0.5 Hz command in push-pull: the carriage breaks away, slips and
    sticks again 20 times each, in both directions."""
    p_p, p_n = balanced_pressures(bench)
    t = np.arange(5000) * TS
    u = np.sin(2 * np.pi * 0.5 * t)
    commands = np.column_stack([u, -u])
    ref = ReferenceDrive(bench, p_p, p_n)
    states, events = ref.run(commands, TS, rtol=1e-11)
    return commands, pn.InitialState(pressure_p=p_p, pressure_n=p_n), states, events


def _errors(result, states):
    ey = np.max(np.abs(result["y"] - states[:, 0]))
    ep = max(np.max(np.abs(result["p_P"] - states[:, 2])), np.max(np.abs(result["p_N"] - states[:, 3])))
    return ey, ep


@pytest.mark.slow
def test_agrees_with_independent_scipy_solution(bench, open_loop_case):
    commands, initial, states, ref_events = open_loop_case
    kinds = {k for _, k in ref_events}
    assert {"breakaway+", "breakaway-", "stick"} <= kinds
    r = pn.simulate(bench, commands, initial=initial)
    ey, ep = _errors(r, states)
    print(f"default step (Ts/{r.info['substeps']}): max |dy| = {ey:.3e} m, max |dp| = {ep:.3e} Pa")
    assert ey <= 1e-6 and ep <= 100.0
    # the same events at the same instants
    assert [e.kind for e in r.events] == [k for _, k in ref_events]
    dt = np.max(np.abs(np.array([e.t for e in r.events]) - [t for t, _ in ref_events]))
    print(f"max event-time difference {dt:.3e} s")
    assert dt < 1e-6
    # stuck samples are exactly still
    stuck = r["mode"] == 0
    assert np.all(r["v"][stuck] == 0.0) and stuck.sum() > 500


def test_error_falls_at_the_order_of_the_scheme(bench, open_loop_case):
    commands, initial, states, _ = open_loop_case
    errors = {}
    for n in (1, 2, 4):
        errors[n] = _errors(pn.simulate(bench, commands, initial=initial, substeps=n), states)
    print("substeps  h [ms]   max|dy| [m]   max|dp| [Pa]")
    for n, (ey, ep) in errors.items():
        print(f"{n:8d}  {1e3 * TS / n:6.3f}   {ey:.3e}     {ep:.3e}")
    order_y = np.log2(errors[1][0] / errors[2][0])
    order_p = np.log2(errors[1][1] / errors[2][1])
    order_p2 = np.log2(errors[2][1] / errors[4][1])
    print(f"measured order (h -> h/2): position {order_y:.2f}, pressure {order_p:.2f}; "
          f"(h/2 -> h/4): pressure {order_p2:.2f} (RK4: 4)")
    assert errors[1][0] <= 1e-6 and errors[1][1] <= 100.0
    assert order_y > 3.0 and order_p > 3.0


@settings(max_examples=25, deadline=None)
@given(amplitude=st.floats(2.0, 10.0), freq=st.floats(0.2, 3.0),
       restitution=st.sampled_from([0.0, 0.3, 0.8]), y0=st.floats(-0.25, 0.25))
def test_stroke_is_never_exceeded(bench, amplitude, freq, restitution, y0):
    b = bench.replace(**{"end_stops.restitution": restitution})
    t = np.arange(1500) * TS
    u = amplitude * np.sign(np.sin(2 * np.pi * freq * t))
    r = pn.simulate(b, np.column_stack([u, -u]),
                    initial=pn.InitialState(position=y0, pressure_p=4e5, pressure_n=4e5))
    half = b.cylinder.stroke / 2
    assert np.all(np.abs(r["y"]) <= half)
    impacts = r.events_of("impact+", "impact-")
    at_stop = np.abs(r["y"]) == half
    at_stop[:int(np.argmax(~at_stop))] = False  # it may start there (y0 = +-l/2)
    if restitution == 0.0 and at_stop.any():
        assert impacts  # it got there by an impact, and rests there with v = 0
        assert np.all(r["v"][at_stop & (r["mode"] == 0)] == 0.0)


def test_end_stop_holds_the_carriage(bench):
    """Driven into the +l/2 stop: the carriage hits it (its air cushion may push it back
    off at first), then rests against it with v = 0 while the force presses it on."""
    u = np.full((3000, 2), [10.0, -10.0])
    r = pn.simulate(bench, u, initial=pn.InitialState(pressure_p=4e5, pressure_n=4e5))
    half = bench.cylinder.stroke / 2
    impacts = r.events_of("impact+")
    assert impacts
    k = int(np.ceil(impacts[-1].t / TS))
    assert np.all(r["y"][k:] == half) and np.all(r["v"][k:] == 0.0)
    assert r["F_a"][-1] > 10 * bench.friction.static_force_pos  # pressed far beyond the band
    assert r["F_f"][-1] == bench.friction.static_force_pos      # friction saturates; the stop holds the rest


def test_commands_from_a_function_equal_the_array(bench):
    p_p, p_n = balanced_pressures(bench)
    ini = pn.InitialState(pressure_p=p_p, pressure_n=p_n)
    f = lambda t: (2 * np.sin(t), -2 * np.sin(t))  # noqa: E731
    a = pn.simulate(bench, f, duration=0.5, initial=ini)
    t = np.arange(500) * TS
    b = pn.simulate(bench, np.column_stack([2 * np.sin(t), -2 * np.sin(t)]), initial=ini)
    np.testing.assert_array_equal(a["y"], b["y"])
    assert a.t[-1] == pytest.approx(0.5)


def test_commands_are_saturated(bench):
    a = pn.simulate(bench, np.full((200, 2), 25.0), initial=pn.InitialState(pressure_p=3e5, pressure_n=3e5))
    b = pn.simulate(bench, np.full((200, 2), 10.0), initial=pn.InitialState(pressure_p=3e5, pressure_n=3e5))
    np.testing.assert_array_equal(a["p_P"], b["p_P"])
    assert np.all(a["u_P"] == 10.0)


def test_non_finite_state_raises_with_time_and_state(bench):
    # a needle-sized chamber on a huge valve, integrated with a 10 ms step: unstable
    wild = bench.replace(**{"cylinder.dead_volume_p": 1e-9, "flow.max_conductance": 1e-5})
    with pytest.raises(pn.SimulationError) as err:
        pn.simulate(wild, np.full((100, 2), [10.0, 0.0]), sample_time=1e-2, substeps=1,
                    initial=pn.InitialState(position=-0.25, pressure_p=2e5, pressure_n=2e5))
    msg = str(err.value)
    assert "at t = " in msg and "p_P=" in msg
    assert err.value.time > 0 and "y" in err.value.state


@pytest.mark.parametrize("kwargs,match", [
    ({"commands": np.zeros((10, 3))}, r"commands: expected an array of shape \(n, 2\)"),
    ({"commands": np.array([[0.0, np.nan]])}, "commands: non-finite value at sample 0"),
    ({"commands": np.zeros((10, 2)), "sample_time": 0.0}, r"sample_time = 0.0 s: allowed range \(0, 0.1\]"),
    ({"commands": np.zeros((10, 2)), "substeps": 0}, r"substeps = 0: expected an integer in \[1, 10000\]"),
    ({"commands": np.zeros((10, 2)), "duration": 2.0}, "duration = 2 s: 2000 samples, but commands has 10 rows"),
    ({"commands": lambda t: (0, 0)}, "duration: required"),
    ({"commands": np.zeros((10, 2)), "initial": pn.InitialState(position=0.3)},
     r"initial.position = 0.3 m: outside the stroke \[-0.25, 0.25\] m"),
    ({"commands": np.zeros((10, 2)), "initial": pn.InitialState(pressure_p=8e5)},
     r"initial.pressure_p = 800000 Pa: outside the allowed range \[100000, 700000\] Pa"),
])
def test_bad_input_is_refused(bench, kwargs, match):
    commands = kwargs.pop("commands")
    with pytest.raises(pn.ParameterError, match=match):
        pn.simulate(bench, commands, **kwargs)


def test_result_series_units_and_csv(bench, tmp_path):
    p_p, p_n = balanced_pressures(bench)
    t = np.arange(1000) * TS
    u = 2 * np.sin(2 * np.pi * t)
    r = pn.simulate(bench, np.column_stack([u, -u]), initial=pn.InitialState(pressure_p=p_p, pressure_n=p_n))
    for name in ("y", "v", "a", "p_P", "p_N", "T_P", "T_N", "x_P", "x_N", "u_P", "u_N",
                 "F_a", "F_f", "mode"):
        assert r[name].shape == r.t.shape and np.all(np.isfinite(r[name]))
    assert r.units["p_P"] == "Pa" and r.units["y"] == "m"
    # friction balances the applied force while stuck; Tustin's law while slipping
    stuck = r["mode"] == 0
    np.testing.assert_array_equal(r["F_f"][stuck], r["F_a"][stuck])
    slip = r["mode"] == 1
    fr = bench.friction
    expected = fr.coulomb_force_pos + (fr.static_force_pos - fr.coulomb_force_pos) * np.exp(
        -fr.stribeck_constant * np.abs(r["v"][slip]))
    np.testing.assert_allclose(r["F_f"][slip], expected, rtol=1e-12)
    path = r.to_csv(tmp_path / "run.csv")
    with path.open() as f:
        rows = list(csv.reader(f))
    assert rows[0][:3] == ["t [s]", "y [m]", "v [m/s]"]
    assert len(rows) == r.t.size + 1
    assert float(rows[-1][1]) == pytest.approx(r["y"][-1], rel=1e-9)
    with pytest.raises(KeyError, match="no signal 'z'"):
        r["z"]


def test_a_run_too_large_for_memory_is_refused_before_allocating(monkeypatch):
    import tracemalloc

    scn = pn.load_scenario("paper-fig10").replace(**{"trajectory.end": 1e6})
    tracemalloc.start()
    try:
        with pytest.raises(pn.ParameterError, match=r"a run of 1e\+06 s at Ts = 0.001 s: "
                           r"1,000,000,001 samples x \d+ recorded rows and a chunk's \d+ "
                           r"MiB of work would hold [\d.]+ GiB, "
                           r"above the limit of 2.0 GiB \(PNEUMADRIVE_MEMORY_LIMIT\)"):
            pn.run_scenario(scn)
        assert tracemalloc.get_traced_memory()[1] < 50 * 2**20  # nothing large allocated
    finally:
        tracemalloc.stop()
    monkeypatch.setenv("PNEUMADRIVE_MEMORY_LIMIT", "20 MB")
    with pytest.raises(pn.ParameterError, match="x 27 recorded rows and a chunk's 35 MiB of "
                       "work would hold 117 MiB, above the limit of 19 MiB"):
        pn.run_scenario(pn.load_scenario("paper-fig10").replace(**{"trajectory.end": 400.0}))
    monkeypatch.setenv("PNEUMADRIVE_MEMORY_LIMIT", "plenty")
    with pytest.raises(pn.ParameterError, match="PNEUMADRIVE_MEMORY_LIMIT = 'plenty': expected"):
        pn.run_scenario(pn.load_scenario("paper-fig10"))
