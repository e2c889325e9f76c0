"""Fuzzing (issue 13): hypothesis-generated bench and scenario TOML and flow-map CSV, valid
and corrupted. Every case ends in a valid result or a one-line error of pneumadrive's
(ParameterError, SimulationError), never another exception, never a NaN in an output.

Derandomised: the same cases every run (CI must not be flaky). Mutations leave the
fields that choose compiled plug-ins alone when a case goes on to simulate, so that the
cases run on the kernels the rest of the suite compiles."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import pneumadrive as pn
from pneumadrive.params import Bench
from pneumadrive.plant.drive import characteristic
from pneumadrive.experiments.scenario import _toml
from pneumadrive.faults import CASES

pytestmark = pytest.mark.fuzz

FUZZ = settings(max_examples=80, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
ERRORS = (pn.ParameterError, pn.SimulationError)
# fields whose value picks a plug-in (a new compilation): mutated only where nothing runs
PLUG_IN_FIELDS = {("friction", "model"), ("valve", "overlap"), ("chamber", "heat_transfer"),
                  ("flow", "map_file")}

values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.integers(min_value=-10**12, max_value=10**12),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["80 mm", "3.15 in", "7 barg", "90 psi", "17kg", "1 W", "-5 N", "nan N",
                     "1e999 Pa", "", " ", "0.5", "abc", "100 s/m", "20 degC"]),
    st.lists(st.integers(), max_size=3),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


def _one_line(exc: BaseException) -> None:
    text = str(exc)
    assert text and "\n" not in text, repr(text)
    assert "Traceback" not in text


def _finite(result) -> None:
    for name, signal in result.signals.items():
        assert np.all(np.isfinite(signal)), name


@st.composite
def mutated(draw, data: dict, runnable: bool):
    """``data`` (a dict of tables) with one to three changes: a value replaced, a key
    removed, an unknown key added, a table replaced."""
    data = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        table = draw(st.sampled_from(sorted(data)))
        kind = draw(st.sampled_from(["scale", "scale", "scale", "value", "value", "remove",
                                     "add", "table"]))
        if not isinstance(data[table], dict) or kind == "table":
            data[table] = draw(values)
            continue
        keys = sorted(k for k in data[table] if not (runnable and (table, k) in PLUG_IN_FIELDS))
        if kind == "add" or not keys:
            data[table][draw(st.text(min_size=1, max_size=8))] = draw(values)
        elif kind == "remove":
            del data[table][draw(st.sampled_from(keys))]
        elif kind == "scale":  # a plausible-looking value: the number scaled, its unit kept
            key = draw(st.sampled_from(keys))
            number, _, unit = str(data[table][key]).partition(" ")
            try:
                x = float(number) * draw(st.sampled_from([0.0, 1e-3, 0.1, 0.5, 2.0, 10.0,
                                                          1e3, -1.0]))
            except ValueError:
                x = draw(values)
            data[table][key] = f"{x!r} {unit}".strip() if isinstance(x, float) else x
        else:
            data[table][draw(st.sampled_from(keys))] = draw(values)
    return data


BENCH = pn.default_bench().to_dict()


def _write(path, data) -> bool:
    """Write ``data`` as TOML; False when TOML cannot hold it (a NaN key, a mixed list)."""
    try:
        path.write_text(_toml(data), encoding="utf-8")
    except (TypeError, ValueError):
        return False
    return True


@FUZZ
@given(data=mutated(BENCH, runnable=True))
def test_a_fuzzed_bench_file_is_a_bench_or_one_line(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("bench") / "bench.toml"
    if not _write(path, data):
        return
    try:
        bench = Bench.from_toml(path)
    except ERRORS as exc:
        _one_line(exc)
        return
    # a bench that loads runs: 0.2 s of open loop, a result without NaN or one line
    u = np.full((200, 2), 1.0) * np.array([1.0, -1.0])
    try:
        _finite(pn.simulate(bench, u, substeps=2))
    except ERRORS as exc:
        _one_line(exc)


@FUZZ
@given(blob=st.one_of(st.binary(max_size=300), st.text(max_size=300)))
def test_garbage_is_not_a_bench(tmp_path_factory, blob):
    path = tmp_path_factory.mktemp("garbage") / "bench.toml"
    if isinstance(blob, bytes):
        path.write_bytes(blob)
    else:
        path.write_text(blob, encoding="utf-8")
    with pytest.raises(ERRORS) as info:
        Bench.from_toml(path)
    _one_line(info.value)


SCENARIO = pn.load_scenario("paper-fig10").to_dict()
SCENARIO["trajectory"]["moves"] = SCENARIO["trajectory"]["moves"][:1]
SCENARIO["trajectory"]["end"] = "4 s"  # short runs: the first move and its stop
SCENARIO["sensors"] = {"chain": "ideal"}


def test_the_unfuzzed_cases_are_valid(tmp_path):
    """The fuzzers start from valid files: a case that loads is the common one."""
    assert _write(tmp_path / "s.toml", SCENARIO) and _write(tmp_path / "b.toml", BENCH)
    exp = pn.run_scenario(pn.load_scenario(tmp_path / "s.toml"))
    _finite(exp.result)
    assert exp.metrics["max_dynamic_error_m"] < 2e-3
    assert Bench.from_toml(tmp_path / "b.toml") == pn.default_bench()


@settings(FUZZ, max_examples=40)
@given(data=mutated({k: v for k, v in SCENARIO.items() if k != "bench"}, runnable=True))
def test_a_fuzzed_scenario_runs_or_says_why_in_one_line(tmp_path_factory, data):
    data = {**data, "bench": SCENARIO["bench"]}
    path = tmp_path_factory.mktemp("scenario") / "s.toml"
    if not _write(path, data):
        return
    try:
        scn = pn.load_scenario(path)
    except ERRORS as exc:
        _one_line(exc)
        return
    if scn.trajectory.end / scn.sample_time > 2e5:  # a long run: valid, but not for here
        return
    try:
        exp = pn.run_scenario(scn)
    except ERRORS as exc:
        _one_line(exc)
        return
    _finite(exp.result)
    for key, value in exp.metrics.items():
        if isinstance(value, float):
            assert not math.isnan(value), key


GOOD_MAP = characteristic(pn.default_bench())
U = np.linspace(-10, 10, 21)
P = np.linspace(1e5, 7e5, 13)


@st.composite
def flow_maps(draw):
    """A measured map's CSV: the good one, or corrupted (a cell, a row, the header, a
    scale, a sign)."""
    q = GOOD_MAP(U[:, None], P[None, :]) * draw(st.sampled_from([1.0, 1.0, -1.0, 0.0, 1e6]))
    rows = [[repr(float(u)), repr(float(p)), repr(float(q[i, j]))]
            for i, u in enumerate(U) for j, p in enumerate(P)]
    header = ["u_V", "p_Pa", "qm_kg_s"]
    for _ in range(draw(st.integers(min_value=0, max_value=3))):
        kind = draw(st.sampled_from(["cell", "drop", "dup", "header", "extra"]))
        i = draw(st.integers(min_value=0, max_value=len(rows) - 1))
        if kind == "cell":
            rows[i][draw(st.integers(0, 2))] = draw(st.sampled_from(
                ["nan", "inf", "-1", "", "x", "1e400", "0", "-7e5"]))
        elif kind == "drop":
            rows.pop(i)
        elif kind == "dup":
            rows.append(list(rows[i]))
        elif kind == "header":
            header = draw(st.lists(st.text(max_size=5), min_size=0, max_size=4))
        else:
            rows[i].append("0")
    return "\n".join(",".join(r) for r in [header] + rows) + "\n"


@settings(FUZZ, max_examples=40)
@given(text=flow_maps())
def test_a_fuzzed_flow_map_identifies_or_says_why_in_one_line(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("map") / "map.csv"
    path.write_text(text, encoding="utf-8")
    bench = pn.default_bench().replace(**{"flow.map_file": str(path)})
    try:
        model, _ = pn.identify(bench)
    except ERRORS as exc:
        _one_line(exc)
        return
    for coefs in (model.phi, model.psi_pos, model.psi_neg):
        assert np.all(np.isfinite(coefs))


FAULT_KEYS = ("target", "shape", "start", "end", "level", "rate", "duration", "period", "seed")
fault_values = st.one_of(
    values,
    st.sampled_from(["supply", "position", "velocity", "pressure_p", "pressure_n", "valve_p",
                     "valve_n", "load", "stuck", "dropout", "spike", "drift", "noise",
                     "blocked", "drop", "ramp", "loss", "step", "1 s", "2 s", "3 bar",
                     "200 N", "1 mm/s", "0.1 m/s^2", "10 kPa/s", "5 mm"]))


@st.composite
def fault_tables(draw):
    """A [[faults]] array of one or two tables: a valid case mutated (a value replaced, a
    key removed or added), or keys and values drawn at random."""
    from pneumadrive.faults import CASES

    out = []
    for _ in range(draw(st.integers(min_value=1, max_value=2))):
        if draw(st.integers(min_value=0, max_value=3)) > 0:
            table = {**CASES[draw(st.sampled_from(sorted(CASES)))], "start": "1 s"}
            for _ in range(draw(st.integers(min_value=0, max_value=1))):
                key = draw(st.sampled_from(FAULT_KEYS + ("colour",)))
                if draw(st.booleans()) and key in table:
                    del table[key]
                else:
                    table[key] = draw(fault_values)
        else:
            table = draw(st.dictionaries(st.sampled_from(FAULT_KEYS), fault_values,
                                         max_size=6))
        out.append(table)
    return out


@settings(FUZZ, max_examples=150)
@given(faults=fault_tables(),
       guard=st.one_of(
           st.just({}), st.just({"enabled": True}),
           st.just({"enabled": True, "safe_state": "exhaust", "window": "20 ms"}),
           st.dictionaries(st.sampled_from(["enabled", "safe_state", "window", "tolerance",
                                            "following_error", "frozen_time", "speed"]),
                           st.one_of(st.booleans(), fault_values), max_size=3)))
def test_fuzzed_faults_and_guard_run_or_say_why_in_one_line(tmp_path_factory, faults, guard):
    data = {**SCENARIO, "faults": faults, "guard": guard}
    path = tmp_path_factory.mktemp("faults") / "s.toml"
    if not _write(path, data):
        return
    try:
        exp = pn.run_scenario(pn.load_scenario(path))
    except ERRORS as exc:
        _one_line(exc)
        event("refused")
        return
    event("ran")
    _finite(exp.result)
    assert np.abs(exp.result["u_P"]).max() <= 10.0
    for key, value in exp.metrics.items():
        if isinstance(value, float):
            assert not math.isnan(value), key


# --- campaign specs, --set, the steppable drive -----------------------------------------

SWEEPABLE = ("load.mass", "friction.static_force_pos", "supply.supply_pressure",
             "controller.eps1", "sensors.seed", "simulation.substeps", "trajectory.end",
             "faults.case", "faults.start", "guard.enabled", "no.such.key")
spec_tokens = st.sampled_from(["17", "17 kg", "-5 kg", "1e999", "nan", "inf N", "6 barg",
                               "101.5 psi", "0.3 mm", "abc", "", "true", "lugre", "13 s",
                               "position stuck", "1 parsec", "3", "0", "-1", "1e-300"])


@st.composite
def sweep_specs(draw):
    kind = draw(st.sampled_from(["value", "list", "range", "dist", "text"]))
    if kind == "value":
        return draw(spec_tokens)
    if kind == "list":
        return ",".join(draw(st.lists(spec_tokens, min_size=1, max_size=3)))
    if kind == "range":
        count = draw(st.sampled_from(["0", "1", "3", "x", "-2", "100000000"]))
        return f"{draw(spec_tokens)}:{draw(spec_tokens)}:{count}"
    if kind == "dist":
        name = draw(st.sampled_from(["uniform", "normal", "lognormal", "gamma"]))
        args = draw(st.lists(spec_tokens, min_size=1, max_size=5))
        return f"{name}({','.join(args)})"
    return draw(st.text(max_size=20))


@settings(FUZZ, max_examples=150)
@given(specs=st.dictionaries(st.sampled_from(SWEEPABLE), sweep_specs(), max_size=3),
       design=st.sampled_from(["grid", "random", "lhs", "bogus"]),
       samples=st.one_of(st.none(), st.integers(min_value=-2, max_value=5)),
       seeds=st.one_of(st.none(), st.integers(min_value=-1, max_value=4),
                       st.lists(st.integers(min_value=-2, max_value=9), max_size=3)))
def test_a_fuzzed_campaign_plans_or_says_why_in_one_line(specs, design, samples, seeds):
    """A sweep's specs, design and seeds are checked before anything runs: a plan, or
    one line. (Nothing is run: each value of each parameter is checked on the scenario.)"""
    from pneumadrive.experiments.campaign.runner import plan

    try:
        campaign = plan("paper-fig10", specs, seeds=seeds, design=design, samples=samples)
    except ERRORS as exc:
        _one_line(exc)
        event("refused")
        return
    event("planned")
    assert campaign.tasks and all(t.run == i for i, t in enumerate(campaign.tasks))


@settings(FUZZ, max_examples=100)
@given(items=st.lists(st.one_of(
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(SWEEPABLE), sweep_specs()),
    st.text(max_size=15)), max_size=3))
def test_fuzzed_set_options_load_or_say_why_in_one_line(items):
    """--set NAME=VALUE as the command line reads it: a scenario, or one line."""
    from pneumadrive.cli.commands import _load, _settings

    try:
        scn = _load("paper-fig10", _settings(items))
    except ERRORS as exc:
        _one_line(exc)
        event("refused")
        return
    event("loaded")
    assert scn.sample_time > 0


drive_values = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                         st.floats(min_value=-20, max_value=20), st.integers(-20, 20),
                         st.none(), st.text(max_size=3), st.booleans())


@settings(FUZZ, max_examples=60)
@given(ops=st.lists(st.one_of(
    st.tuples(st.just("step"), drive_values, drive_values),
    st.tuples(st.just("steps"), st.integers(1, 200), st.floats(-10, 10)),
    st.tuples(st.just("snapshot")), st.tuples(st.just("restore")),
    st.tuples(st.just("foreign")), st.tuples(st.just("result"))), max_size=12),
       faults=st.lists(st.tuples(st.sampled_from(sorted(CASES)), st.floats(0.0, 0.5)),
                       max_size=2))
def test_a_fuzzed_drive_session_steps_or_says_why_in_one_line(ops, faults):
    """Any sequence of steps (any values), snapshots, restores and results on a Drive with
    any fault cases: finite measurements, or one line; never another exception."""
    bench = pn.default_bench()
    drive = pn.Drive(bench, samples=400, sensors=pn.SensorChain(seed=3),
                     faults=[pn.fault_case(name, start) for name, start in faults])
    m = drive.reset()
    snapshots = []
    for op in ops:
        try:
            if op[0] == "step":
                m = drive.step(op[1], op[2])
            elif op[0] == "steps":
                for _ in range(op[1]):
                    m = drive.step(op[2], -op[2])
            elif op[0] == "snapshot":
                snapshots.append(drive.get_state())
            elif op[0] == "restore" and snapshots:
                drive.set_state(snapshots[-1])
                m = drive.measurement
            elif op[0] == "foreign":
                other = pn.Drive(bench, samples=10)
                other.reset()
                drive.set_state(other.get_state())
            elif op[0] == "result":
                _finite(drive.result())
        except ERRORS as exc:
            _one_line(exc)
            event(f"refused {op[0]}")
            continue
        assert all(math.isfinite(x) for x in m)
