"""Injected faults and the guard (pneumadrive.faults): what each fault does, checked
against closed forms; the guard's detection of each implausible reading; every fault case
under every shipped law and supervisor: it completes, no NaN, bounded commands, and the
metrics say what happened."""

import dataclasses
import importlib
import math

import numpy as np
import pytest

from pneumadrive.errors import ParameterError
from pneumadrive.faults import (CASES, Fault, Guard, case, check_faults, pack_faults,
                                parse_faults)
from pneumadrive.faults.kernels import (T_POSITION, T_PRESSURE_P, T_VELOCITY, normal_draw,
                                        sensor_reading)
from pneumadrive.params import default_bench
from pneumadrive.experiments.scenario import Scenario, builtin_scenarios, load_scenario, run_scenario

simulate = importlib.import_module("pneumadrive.engine.simulate")
TS = 1e-3


def table(*faults):
    return pack_faults(faults, default_bench(), TS)


def readings(F, target, values):
    return np.array([sensor_reading(F, target, k, TS, float(v)) for k, v in enumerate(values)])


# --- the readings: closed forms -----------------------------------------------------

def test_a_stuck_sensor_holds_its_reading_at_the_start_and_lets_go_at_the_end():
    F = table(Fault("position", "stuck", start=0.005, end=0.010))
    values = np.arange(15) * 1e-3
    out = readings(F, T_POSITION, values)
    assert np.array_equal(out[:5], values[:5])
    assert np.all(out[5:10] == values[5])
    assert np.array_equal(out[10:], values[10:])


def test_a_dropout_reads_zero_volts_and_spikes_come_every_period():
    F = table(Fault("position", "dropout", start=0.002),
              Fault("pressure_p", "spike", start=0.003, level=1e5, period=0.004))
    assert np.all(readings(F, T_POSITION, np.full(6, 0.1))[2:] == -0.25)  # the low end
    p = readings(F, T_PRESSURE_P, np.full(15, 3e5))
    assert np.flatnonzero(p != 3e5).tolist() == [3, 7, 11]
    assert np.all(p[[3, 7, 11]] == 4e5)


def test_a_drift_grows_at_its_rate_from_the_start():
    F = table(Fault("velocity", "drift", start=0.010, rate=0.5))
    v = readings(F, T_VELOCITY, np.zeros(30))
    k = np.arange(30)
    assert np.allclose(v, np.where(k >= 10, 0.5 * (k - 10) * TS, 0.0), rtol=0, atol=1e-15)


def test_the_noise_fault_is_standard_normal_and_depends_only_on_seed_and_sample():
    n = 40_000
    draws = np.array([normal_draw(7, k) for k in range(n)])
    assert abs(draws.mean()) < 4.0 / math.sqrt(n)
    assert abs(draws.std() - 1.0) < 0.02
    assert abs(np.mean(draws[:-1] * draws[1:])) < 4.0 / math.sqrt(n)  # uncorrelated
    assert np.mean(np.abs(draws) > 3.0) == pytest.approx(0.0027, abs=0.0012)
    assert normal_draw(7, 123) == draws[123] and normal_draw(8, 123) != draws[123]
    F = table(Fault("pressure_p", "noise", start=0.0, level=1e4, seed=7))
    p = readings(F, T_PRESSURE_P, np.full(100, 3e5))
    assert np.array_equal(p, 3e5 + 1e4 * draws[:100])


# --- the plant: closed forms ------------------------------------------------------------

def short(scn: Scenario, **changes) -> Scenario:
    """The scenario to t = 16 s: at most its first two moves, and its waves, that end by
    then (a fault at 13 s hits paper-fig10's second move), with the dotted changes."""
    from pneumadrive.units import parse_quantity

    def ends(item) -> float:
        return (parse_quantity("start", item["start"], "s")
                + parse_quantity("duration", item["duration"], "s"))

    data = scn.replace(**changes).to_dict()
    traj = data["trajectory"]
    traj["moves"] = [m for m in traj["moves"] if ends(m) <= 16.0][:2]
    traj["waves"] = [w for w in traj.get("waves", []) if ends(w) <= 16.0]
    traj["end"] = "16 s"
    return Scenario.from_dict(data)


@pytest.fixture(scope="module")
def fig10():
    return short(load_scenario("paper-fig10"), **{"sensors.chain": "ideal"})


def run(scn, *faults, guard=None):
    scn = dataclasses.replace(scn, faults=tuple(faults), guard=guard or Guard())
    return run_scenario(scn)


@pytest.mark.parametrize("chain", ["ideal", "bench"])
def test_without_a_fault_acting_the_run_is_bitwise_the_run_without_faults(fig10, chain):
    """A fault that never acts and a guard that never trips change no bit; the run
    without either runs the loop compiled without their hooks (F, GD, GM None: numba
    prunes the hooks), the others the loop with them, so this also checks that pruning."""
    import sys

    scn = fig10.replace(**{"sensors.chain": chain})
    plain = run(scn).result
    late = run(scn, Fault("supply", "loss", start=100.0), Fault("position", "stuck",
                                                                  start=20.0)).result
    guarded = run(scn, guard=Guard(enabled=True)).result
    for other in (late, guarded):
        for name in plain.names:
            assert np.array_equal(plain[name], other[name]), name
    loops = {name: m.run_closed_loop for name, m in sys.modules.items()
             if name.startswith("pneumadrive_loop_")}
    hooks = [str(sig[-3:]) for d in loops.values() for sig in d.signatures]
    assert "(none, none, none)" in hooks and any("Record" in h for h in hooks)
    for d in loops.values():   # a module's loop: either always with hooks or never
        assert len({"none" in str(sig[-3:]) for sig in d.signatures}) <= 1


def test_a_blocked_line_seals_the_chamber_p_v_to_the_k_is_constant(fig10):
    res = run(fig10, Fault("valve_p", "blocked", start=12.5)).result
    bench = fig10.bench
    c = bench.cylinder
    k = bench.air.polytropic_index
    after = res.t >= 12.5 - 1e-9
    volume = c.dead_volume_p + c.area_p * (c.stroke / 2 + res["y"][after])
    invariant = res["p_P"][after] * volume ** k
    assert np.ptp(res["y"][after]) > 0.02  # the carriage moved: the volume changed
    assert np.ptp(invariant) / invariant[0] < 1e-6


def test_a_seized_spool_stays_where_it_was_whatever_the_command(fig10):
    res = run(fig10, Fault("valve_n", "stuck", start=12.5)).result
    after = res.t >= 12.5 - 1e-9
    assert np.ptp(res["x_N"][after]) == 0.0
    assert np.ptp(res["u_N"][after]) == 0.0  # the spool obeys nothing else
    assert np.ptp(res["u_P"][after]) > 1.0  # the law still commands valve P


def test_a_supply_loss_empties_both_chambers_to_the_exhaust(fig10):
    res = run(fig10, Fault("supply", "loss", start=2.0)).result
    p_e = fig10.bench.supply.exhaust_pressure
    end = res.t > 15.0
    assert np.all(np.abs(res["p_P"][end] - p_e) < 0.02 * p_e)
    assert np.all(np.abs(res["p_N"][end] - p_e) < 0.02 * p_e)


def test_a_supply_ramp_bounds_the_pressures_by_the_falling_supply(fig10):
    res = run(fig10, Fault("supply", "ramp", start=4.0, level=3e5, duration=2.0)).result
    p_s = 7e5 + (3e5 - 7e5) * np.clip((res.t - 4.0) / 2.0, 0.0, 1.0)
    # a chamber is filled from the supply only: above it only by compression, briefly
    assert np.all(res["p_P"][res.t > 8.0] < 3e5 * 1.02)
    assert np.mean(res["p_P"] <= p_s * 1.001) > 0.99


def test_a_load_step_adds_its_force_to_the_applied_force_at_its_sample(fig10):
    level = 200.0
    res = run(fig10, Fault("load", "step", start=8.0, level=level)).result
    c = fig10.bench.cylinder
    pressure_force = c.area_p * res["p_P"] - c.area_n * res["p_N"] - fig10.bench.external_force
    k = int(round(8.0 / TS))
    assert np.allclose(res["F_a"][:k], pressure_force[:k], rtol=0, atol=1e-9)
    assert np.allclose(res["F_a"][k:], pressure_force[k:] + level, rtol=0, atol=1e-9)
    # 200 N from rest (the band is +-126 N) breaks the carriage away at that very sample
    kinds = [e.kind for e in res.events if abs(e.t - 8.0) < 1e-9]
    assert "breakaway+" in kinds


# --- the guard ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def bench_fig10():
    return short(load_scenario("paper-fig10"), **{"sensors.seed": 1})


@pytest.mark.parametrize("name, reason, within", [
    # the reading jumps to the potentiometer's low end, 250 mm from y_d: at once
    ("position dropout", "following error beyond the limit", 0.0),
    # two 50 ms windows of a frozen reading while the velocity says it moves, or the
    # 20 mm following error the misled law runs up, whichever comes first
    ("position stuck", "position and velocity inconsistent|following error", 0.15),
    ("velocity dropout", "position and velocity inconsistent|following error", 0.15),
    ("velocity stuck", "position and velocity inconsistent|following error", 0.35),
    ("pressure p dropout", "pressure_p out of range", 0.0),
    ("pressure n dropout", "pressure_n out of range", 0.0),
])
def test_the_guard_detects_a_failed_sensor_during_a_move(bench_fig10, name, reason, within):
    exp = run(bench_fig10, case(name, 13.0), guard=Guard(enabled=True))
    trip = exp.metrics["guard_trip"]
    assert any(trip["reason"].startswith(r) for r in reason.split("|")), trip
    assert 13.0 - 1e-9 <= trip["time_s"] <= 13.0 + within + 1e-9
    res = exp.result
    after = res.t >= trip["time_s"] - 1e-9
    # the safe state: both spools centred, the supervisor's mode says the guard holds
    assert np.all(res["u_P"][after] == 0.0) and np.all(res["u_N"][after] == 0.0)
    assert np.all(res["ctrl_mode"][after] == -1.0)
    # held by its air springs, the carriage stops within centimetres, no impact
    assert trip["travel_after_trip_m"] < 0.1
    assert exp.metrics["end_stop_impacts_after_fault"] == 0


# what the guard does with each case on paper-fig10 (bench chain, seed 1, fault at 13 s):
# (trips, its reason's start, at most this long after the fault [s])
_FOLLOW, _INCONSISTENT = "following error", "position and velocity inconsistent"
GUARD_EXPECTED = {
    "supply drop to 4 bar": (True, _FOLLOW, 0.2),  # the error grows past 20 mm
    "supply ramp to 3 bar in 2 s": (False, None, None),  # the law keeps up (6 mm)
    "supply loss": (True, _FOLLOW, 0.2),
    # a valve fault: seen in its move or at the next (24 s to 26 s)
    "valve P stuck": (True, _FOLLOW, 13.0),
    "valve P blocked": (True, _FOLLOW, 0.5),
    "valve N stuck": (True, "pressure_n frozen", 13.0),
    "valve N blocked": (True, _FOLLOW, 13.0),
    "load step 200 N": (False, None, None),  # the law holds it within 3 mm
    "position stuck": (True, _FOLLOW + "|" + _INCONSISTENT, 0.15),
    "position dropout": (True, _FOLLOW, 0.0),
    "position spike": (False, None, None),  # a glitch and its return: let through
    "position drift": (False, None, None),  # the velocity agrees with it: undetectable
    "position noise": (False, None, None),
    "velocity stuck": (True, _FOLLOW + "|" + _INCONSISTENT, 0.45),
    "velocity dropout": (True, _FOLLOW + "|" + _INCONSISTENT, 0.15),
    "velocity spike": (False, None, None),
    "velocity drift": (True, _INCONSISTENT, 1.0),
    "velocity noise": (False, None, None),
    "pressure p stuck": (False, None, None),  # switching loses 1 mm
    "pressure p dropout": (True, "pressure_p out of range", 0.0),
    "pressure p spike": (False, None, None),
    "pressure p drift": (False, None, None),
    "pressure p noise": (False, None, None),
    "pressure n stuck": (False, None, None),
    "pressure n dropout": (True, "pressure_n out of range", 0.0),
    "pressure n spike": (False, None, None),
    "pressure n drift": (False, None, None),
    "pressure n noise": (False, None, None),
}


def test_the_guard_expectations_name_every_case():
    assert set(GUARD_EXPECTED) == set(CASES)


@pytest.fixture(scope="module")
def fig10_bench_full():
    return load_scenario("paper-fig10").replace(**{"sensors.seed": 1})


@pytest.mark.parametrize("label", list(CASES))
def test_the_guard_on_each_fault(fig10_bench_full, label):
    trips, reason, within = GUARD_EXPECTED[label]
    m = run(fig10_bench_full, case(label, 13.0), guard=Guard(enabled=True)).metrics
    trip = m["guard_trip"]
    assert (trip is not None) == trips, trip
    if trips:
        assert any(trip["reason"].startswith(r) for r in reason.split("|")), trip
        assert 13.0 - 1e-9 <= trip["time_s"] <= 13.0 + within + 1e-9
        if label.split()[0] in ("position", "velocity", "pressure", "supply"):
            # a sensor's or the supply's fault, caught: the hold keeps it off the stops
            assert m["end_stop_impacts_after_fault"] == 0


def test_without_the_guard_a_stuck_position_sensor_runs_the_carriage_into_a_stop(bench_fig10):
    m = run(bench_fig10, case("position stuck", 13.0)).metrics
    assert m["end_stop_impacts_after_fault"] >= 1 and m["max_error_after_fault_m"] > 0.1
    assert "guard_trip" not in m


def test_the_exhaust_safe_state_vents_both_chambers(bench_fig10):
    exp = run(bench_fig10, case("pressure p dropout", 13.0),
              guard=Guard(enabled=True, safe_state="exhaust"))
    res = exp.result
    after = res.t >= exp.metrics["guard_trip"]["time_s"] - 1e-9
    u_max = bench_fig10.bench.valve.command_limit
    assert np.all(res["u_P"][after] == -u_max) and np.all(res["u_N"][after] == -u_max)
    assert res["p_N"][-1] < 1.05e5 and res["p_P"][-1] < 1.05e5


# a spool seized during the first move (+y), open towards supply (x_P ~ +0.68 V), and a
# pressure sensor that drops out 0.1 s later, which trips the guard at once
SEIZED_OPEN = (Fault("valve_p", "stuck", start=1.5), Fault("pressure_p", "dropout", start=1.6))


def test_the_dump_valve_vents_a_chamber_that_its_seized_spool_holds_on_supply(fig10):
    """Exhausting both spools cannot empty chamber P through a spool seized open to supply;
    the dump valve, venting the supply line, does: both chambers end at P_E."""
    p_e = fig10.bench.supply.exhaust_pressure
    ends = {}
    for safe in ("exhaust", "dump"):
        exp = run(fig10, *SEIZED_OPEN, guard=Guard(enabled=True, safe_state=safe))
        assert exp.metrics["guard_trip"]["time_s"] == pytest.approx(1.6)
        ends[safe] = exp.result["p_P"][-1], exp.result["p_N"][-1]
    assert ends["exhaust"][0] > 5e5 and ends["exhaust"][1] < p_e + 1e3
    assert ends["dump"][0] == pytest.approx(p_e, abs=100.0)
    assert ends["dump"][1] == pytest.approx(p_e, abs=100.0)


def test_the_rod_clamp_stops_and_holds_the_carriage(fig10):
    """Holding (spools centred) lets the seized spool push the carriage into the end stop;
    with the rod clamp, engaged clamp_delay after the trip, its holding force joins the
    friction: the carriage stops within millimetres and stays where it stopped."""
    free = run(fig10, *SEIZED_OPEN, guard=Guard(enabled=True)).metrics
    assert free["end_stop_impacts_after_fault"] >= 1
    for safe in ("hold", "dump"):
        exp = run(fig10, *SEIZED_OPEN, guard=Guard(enabled=True, safe_state=safe, clamp=True,
                                                   clamp_delay=0.02))
        trip, res = exp.metrics["guard_trip"], exp.result
        assert trip["clamp_s"] == pytest.approx(trip["time_s"] + 0.02)
        assert exp.metrics["end_stop_impacts_after_fault"] == 0
        assert trip["travel_after_trip_m"] < 5e-3
        held = res.t >= trip["clamp_s"] + 0.5
        assert np.all(res["v"][held] == 0.0) and np.ptp(res["y"][held]) == 0.0


@pytest.mark.parametrize("name", builtin_scenarios())
@pytest.mark.slow
def test_the_guard_never_trips_in_a_fault_free_run(name):
    scn = load_scenario(name)
    for seed in (1, 2):
        chain = {"sensors.chain": "bench", "sensors.seed": seed}
        m = run(scn.replace(**chain), guard=Guard(enabled=True)).metrics
        assert m["guard_trip"] is None, (name, seed, m["guard_trip"])


# --- every case, every law and supervisor -------------------------------------------------

def _pairs():
    """One shipped scenario per (law, supervisor) pair."""
    seen, out = set(), []
    for name in builtin_scenarios():
        spec = load_scenario(name).controller
        key = (spec.position_law, spec.law)
        if key not in seen:
            seen.add(key)
            out.append(name)
    return out


@pytest.mark.parametrize("name", _pairs())
@pytest.mark.slow
def test_every_fault_case_completes_bounded_and_reported(name):
    scn = short(load_scenario(name), **{"sensors.chain": "bench", "sensors.seed": 1})
    u_max = scn.bench.valve.command_limit
    for guard in (Guard(), Guard(enabled=True)):
        for label in CASES:
            exp = run(scn, case(label, 13.0), guard=guard)
            res, m = exp.result, exp.metrics
            for signal in res.names:
                assert np.all(np.isfinite(res[signal])), (name, label, signal)
            assert np.abs(res["u_P"]).max() <= u_max and np.abs(res["u_N"]).max() <= u_max
            assert m["faults"][0]["target"] == CASES[label]["target"]
            assert math.isfinite(m["max_error_after_fault_m"])
            assert ("guard_trip" in m) == guard.enabled


@pytest.mark.slow
def test_every_fault_case_under_pressure_regulation_alone():
    """The hold supervisor (PressureRegulation: no law, both pressures regulated) under
    every case: it completes, finite and bounded; a supply loss empties both chambers."""
    from pneumadrive import PressureRegulation, rest_pressures
    from pneumadrive.control.model import identify
    from pneumadrive.trajectory import Trajectory

    bench = default_bench()
    model, _ = identify(bench)
    p_p, p_n, _ = rest_pressures(bench)
    ctl = PressureRegulation(bench, model, p_p_d=p_p + 5e4, p_n_d=p_n + 5e4)
    still = Trajectory(start_position=0.0, moves=(), end=4.0, max_speed=0.5, half_stroke=0.25)
    for label in CASES:
        res = simulate.simulate(bench, ctl, trajectory=still, faults=(case(label, 1.0),))
        for signal in res.names:
            assert np.all(np.isfinite(res[signal])), (label, signal)
        assert np.abs(res["u_P"]).max() <= bench.valve.command_limit
        if label == "supply loss":
            assert res["p_P"][-1] < 1.1e5 and res["p_N"][-1] < 1.1e5


# --- the scenario's tables, the errors ----------------------------------------------------

def test_faults_and_guard_round_trip_through_toml(tmp_path):
    scn = load_scenario("paper-fig10")
    scn = dataclasses.replace(scn, faults=(case("supply ramp to 3 bar in 2 s", 5.0, end=9.0),
                                           case("velocity noise", 2.0, seed=3)),
                              guard=Guard(enabled=True, safe_state="exhaust", window=0.02))
    path = tmp_path / "s.toml"
    scn.to_toml(path)
    back = load_scenario(path)
    assert back.faults == scn.faults and back.guard == scn.guard
    assert back.replace(**{"guard.tolerance": "3 mm"}).guard.tolerance == pytest.approx(3e-3)


@pytest.mark.parametrize("table, message", [
    ({"target": "motor", "shape": "stuck", "start": 1}, "faults[0].target = 'motor': must be"),
    ({"target": [], "shape": "step", "start": 1}, "faults[0].target = []: must be"),  # fuzz
    ({"target": "load", "shape": {}, "start": 1}, "faults[0].shape = {}: a load fault"),
    ({"target": "position", "shape": "blocked", "start": 1},
     "faults[0].shape = 'blocked': a position fault is one of stuck, dropout"),
    ({"target": "position", "shape": "stuck"}, "faults[0].start: missing"),
    ({"target": "supply", "shape": "drop", "start": 1}, "faults[0].level: missing"),
    ({"target": "load", "shape": "step", "start": 1, "level": "3 kg"}, "faults[0].level"),
    ({"target": "position", "shape": "stuck", "start": 2, "end": 1}, "faults[0].end = 1"),
    ({"target": "position", "shape": "stuck", "start": 1, "level": 1},
     "faults[0].level: not a field of a position stuck fault"),
    ({"target": "velocity", "shape": "noise", "start": 1, "level": -1},
     "faults[0].level = -1"),
    ({"target": "position", "shape": "stuck", "start": 1, "colour": 1},
     "faults[0].colour: unknown key"),
])
def test_a_bad_fault_is_a_one_line_error_naming_its_field(table, message):
    with pytest.raises(ParameterError) as err:
        parse_faults([table])
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_public_names_and_an_unknown_case():
    import pneumadrive as pn

    assert pn.fault_case("supply loss", "2 s") == Fault("supply", "loss", start=2.0)
    assert pn.Guard is Guard and pn.Fault is Fault
    with pytest.raises(ParameterError, match="fault case 'gremlin': must be one of supply"):
        pn.fault_case("gremlin", 1.0)


def test_a_supply_fault_on_a_measured_map_and_a_level_above_the_supply_are_refused(fig10):
    with pytest.raises(ParameterError, match=r"faults\[0\].level = 800000 Pa: .* \[100000, "
                                             r"700000\] Pa"):
        run(fig10, Fault("supply", "drop", start=1.0, level=8e5))
    with pytest.raises(ParameterError, match=r"faults\[0\]: a supply fault needs an analytic"):
        check_faults((case("supply loss", 1.0),), fig10.bench, "table")
    check_faults((case("supply loss", 1.0),), fig10.bench, "iso6358")
    with pytest.raises(ParameterError, match="guard.safe_state = 'open'"):
        Guard(enabled=True, safe_state="open")
    with pytest.raises(ParameterError, match="guard.clamp = 'yes': expected true or false"):
        Guard(enabled=True, clamp="yes")
    with pytest.raises(ParameterError,
                       match=r"guard.clamp_force = -1 N: outside the allowed range \(0, "):
        Guard(enabled=True, clamp=True, clamp_force=-1.0)
    assert fig10.replace(**{"guard.clamp": "true"}).guard.clamp is True


def _same_run(a, b, n=None):
    """Every signal of a in b equal to the bit (the first n samples), and the events."""
    for name in a.names:
        if name in b.names:
            np.testing.assert_array_equal(a[name][:n], b[name][:n], err_msg=name)
    assert [(e.t, e.kind) for e in a.events] == [(e.t, e.kind) for e in b.events]


@pytest.mark.parametrize("guard", [False, True])
def test_every_fault_case_on_the_generic_path_is_the_compiled_run(bench_fig10, guard):
    """The generic path (a Python controller around the compiled plant) takes the faults
    and the guard at the same places as the compiled loop: the built-in controller through
    it gives the compiled run to the bit, every case, on the bench chain."""
    scn = bench_fig10
    tripped = 0
    for label in CASES:
        args = dict(trajectory=scn.trajectory, sensors=scn.sensors,
                    faults=(case(label, 13.0, end=15.0),), guard=Guard(enabled=guard))
        compiled = simulate.simulate(scn.bench, _controller(scn), **args)
        generic = simulate.simulate(scn.bench, _controller(scn), compiled=False, **args)
        assert generic.info["path"] == "generic" and generic.info["faults"]
        _same_run(compiled, generic)
        assert compiled.info.get("guard") == generic.info.get("guard"), label
        tripped += generic.info.get("guard") is not None
    assert (tripped > 5) == guard  # the guard acted, on the generic path too


def test_a_fault_acts_on_the_generic_path(fig10):
    """A Python controller of one's own meets the fault: a seized P spool holds its
    position whatever the commands."""
    class Steady:  # a controller of one's own: reset(m, r), step(t, m, r)
        def reset(self, m, r):
            pass

        def step(self, t, m, r):
            return (2.0 if t < 13.0 else -2.0), 0.0

    ctl = Steady()
    res = simulate.simulate(fig10.bench, ctl, trajectory=fig10.trajectory,
                            faults=(case("valve P stuck", 12.5),))
    after = res.t >= 12.5 + 0.05
    assert np.ptp(res["x_P"][after]) < 1e-12 * max(1.0, abs(res["x_P"][after][0]))
    assert res["u_P"][after].max() == res["u_P"][after].min()  # the seized spool's command


def test_open_loop_runs_take_the_plants_faults_and_refuse_the_sensors(fig10):
    """Open loop: a supply loss empties the chamber the valve opens to supply, toward
    P_E (from 7 bar to 1.6 bar in 2 s); a sensor fault or the guard is refused, nothing
    measures."""
    bench = fig10.bench
    u = np.tile([3.0, -3.0], (3000, 1))
    free = simulate.simulate(bench, u)
    lost = simulate.simulate(bench, u, faults=(case("supply loss", 1.0),))
    assert lost.info["faults"][0]["target"] == "supply"
    np.testing.assert_array_equal(lost["p_P"][:1001], free["p_P"][:1001])
    p_e = bench.supply.exhaust_pressure
    assert lost["p_P"][-1] - p_e < 0.15 * (free["p_P"][-1] - p_e)
    assert np.all(np.diff(lost["p_P"][1010:]) <= 0.0)  # emptying toward P_E
    with pytest.raises(ParameterError, match="faults: position stuck at 1 s: an open-loop run"):
        simulate.simulate(bench, u, faults=(case("position stuck", 1.0),))
    with pytest.raises(ParameterError, match="guard: an open-loop run measures nothing"):
        simulate.simulate(bench, u, guard=Guard(enabled=True))
    with pytest.raises(ParameterError, match=r"faults\[0\]: expected a Fault"):
        simulate.simulate(bench, u, faults=({"target": "supply"},))


def _controller(scn: Scenario):
    from pneumadrive.control.model import identify
    from pneumadrive.experiments.scenario import build_controller

    model, _ = identify(scn.bench, u_step=scn.identification.u_step,
                        n_p=scn.identification.pressures)
    return build_controller(scn, model)



# --- chunks, campaigns, the command line --------------------------------------------------

def test_faults_and_the_guard_carry_across_the_chunks_of_a_long_run(bench_fig10, monkeypatch):
    """Cut into chunks of 3001 samples, a run with a seized spool (its capture), a noise
    fault (its draws by sample) and a guard (its windows and latch) keeps the full run's
    every 10th sample to the bit."""
    ctl = _controller(bench_fig10)
    faults = (case("valve N stuck", 5.0), case("velocity noise", 2.0, seed=4),
              case("position stuck", 13.0))
    args = dict(trajectory=bench_fig10.trajectory, sensors=bench_fig10.sensors,
                faults=faults, guard=Guard(enabled=True))
    full = simulate.simulate(bench_fig10.bench, ctl, **args)
    monkeypatch.setattr(simulate, "_CHUNK", 3_001)
    kept = simulate.simulate(bench_fig10.bench, ctl, record_every=10, **args)
    for name, values in kept.signals.items():
        np.testing.assert_array_equal(values, full[name][::10], err_msg=name)
    assert full.info["guard"] == kept.info["guard"] and full.info["guard"] is not None


def test_the_settle_supervisor_brakes_a_load_its_model_does_not_know():
    """A 200 N load step during the second move used to run the settle supervisor from
    -125 mm into the far end stop while it held (README, faults): now it brakes."""
    scn = short(load_scenario("no-stick-slip"), **{"sensors.chain": "bench",
                                                    "sensors.seed": 1})
    m = run(scn, case("load step 200 N", 13.0)).metrics
    assert m["end_stop_impacts_after_fault"] == 0
    assert m["max_error_after_fault_m"] < 0.01


def test_a_campaign_sweeps_fault_cases_and_tabulates_the_guard():
    import pneumadrive as pn

    scn = short(load_scenario("paper-fig10"))
    table = pn.sweep(scn, {"faults.case": "none,pressure p dropout", "faults.start": "13 s",
                           "guard.enabled": "false,true"}, seeds=2, workers=1)
    assert len(table) == 8 and set(table["status"]) == {"ok"}
    hit = table[(table["faults.case"] == "pressure p dropout")
                & (table["guard.enabled"].astype(str) == "true")]
    assert list(hit["guard_reason"]) == ["pressure_p out of range"] * 2
    assert np.allclose(hit["guard_time_s"], 13.0)
    quiet = table[table["faults.case"] == "none"]
    assert not quiet["guard_tripped"].fillna(False).astype(bool).any()
    # a campaign row is the run itself
    one = table[(table["faults.case"] == "pressure p dropout")
                & (table["guard.enabled"].astype(str) == "false")].iloc[0]
    direct = run(scn.replace(**{"sensors.seed": int(one["seed"])}),
                 case("pressure p dropout", 13.0)).metrics
    assert one["max_error_after_fault_m"] == direct["max_error_after_fault_m"]


@pytest.mark.parametrize("changes, message", [
    ({"faults.case": "gremlin", "faults.start": 1}, "faults.case = 'gremlin': must be none or"),
    ({"faults.case": "supply loss"}, "faults.case: give faults.start too"),
    ({"faults.start": 3}, "faults.start: the scenario has no fault"),
    ({"guard.enabled": "maybe"}, "guard.enabled = 'maybe': expected true or false"),
    ({"guard.window": "-1 s"}, "guard.window = -1 s: outside the allowed range"),
])
def test_a_bad_fault_or_guard_change_is_a_one_line_error(changes, message):
    with pytest.raises(ParameterError) as err:
        load_scenario("paper-fig10").replace(**changes)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_run_with_a_fault_from_the_command_line(tmp_path, capsys):
    import json

    from pneumadrive.cli.commands import main

    out = tmp_path / "run"
    code = main(["run", "paper-fig10", "--out", str(out), "--set", "faults.case=position stuck",
                 "--set", "faults.start=13 s", "--set", "guard.enabled=true"])
    assert code == 0
    assert "1 fault(s): max error after" in capsys.readouterr().out
    m = json.loads((out / "metrics.json").read_text())
    assert m["faults"] == [{"target": "position", "shape": "stuck", "start": 13.0}]
    assert m["guard_trip"]["reason"] in ("following error beyond the limit",
                                         "position and velocity inconsistent")
    assert m["end_stop_impacts_after_fault"] == 0
