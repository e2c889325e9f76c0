"""Scenarios: parsed whole at load, round-trips through dicts and TOML, dotted replace."""

import pytest

import pneumadrive as pn
from pneumadrive.errors import ParameterError
from pneumadrive.results.metrics import MetricOptions
from pneumadrive.experiments.scenario import ControllerSpec, Scenario, builtin_scenarios, load_scenario


@pytest.mark.parametrize("name", builtin_scenarios())
def test_every_shipped_scenario_round_trips(name, tmp_path):
    scn = load_scenario(name)
    assert Scenario.from_dict(scn.to_dict()) == scn
    path = tmp_path / f"{name}.toml"
    scn.to_toml(path)
    again = load_scenario(path)
    assert again == scn
    assert again.bench == scn.bench and again.controller == scn.controller


def test_dotted_replace_reaches_every_part_with_units():
    scn = load_scenario("paper-fig10")
    new = scn.replace(**{"bench.friction.static_force_pos": "160 N",
                         "controller.eps1": "0.5 mm", "controller.k_y": 90000,
                         "sensors.seed": 3, "trajectory.end": "30 s",
                         "metrics.settling_time": "1 s", "simulation.substeps": 2,
                         "identification.u_step": "1 V", "initial.position": "2 mm"})
    assert new.bench.friction.static_force_pos == 160.0
    assert new.controller.switching.eps1 == 0.5e-3
    assert new.controller.switching.eps_back == pytest.approx(5e-3)  # its default, 10 eps1
    assert new.controller.gains.k_y == 90000.0
    assert new.sensors.seed == 3 and not new.sensors.ideal
    assert new.trajectory.end == 30.0 and new.metrics.settling_time == 1.0
    assert new.substeps == 2 and new.identification.u_step == 1.0
    assert new.initial.position == 2e-3
    # nothing else moved
    assert new.replace(**{"bench.friction.static_force_pos": 126.0, "controller.eps1": 3e-4,
                          "controller.k_y": 96000.0, "sensors.seed": 0, "trajectory.end": 40.0,
                          "metrics.settling_time": 0.5, "simulation.substeps": 1,
                          "identification.u_step": 0.5, "initial.position": None}
                       ) == scn
    assert scn.replace(**{"sensors.chain": "ideal"}).sensors.ideal


@pytest.mark.parametrize("change,match", [
    ({"controller.eps1": "-1 mm"}, r"controller.eps1 = -0.001 m: outside the allowed range"),
    ({"controller.c1": 3.0}, r"controller.c1: not a gain of position_law = 'linearising'"),
    ({"bench.load.mass": "-17 kg"}, r"load.mass = -17 kg: outside the allowed range"),
    ({"sensors.velocity_cutoff": "0 Hz"}, r"sensors.velocity_cutoff = 0 Hz: outside"),
    ({"metrics.detect_speed": 0}, r"metrics.detect_speed = 0 m/s: outside"),
    ({"frobnicate": 1}, r"frobnicate: unknown parameter"),
    ({"simulation.substeps": 0}, r"simulation.substeps = 0: expected an integer"),
])
def test_a_bad_change_is_refused_with_one_line(change, match):
    with pytest.raises(pn.ParameterError, match=match):
        load_scenario("paper-fig10").replace(**change)


def test_with_controller_validates_at_once():
    scn = load_scenario("paper-fig10")
    with pytest.raises(pn.ParameterError, match="controller.eps2"):
        scn.with_controller(eps2=-1.0)
    assert scn.with_controller(eps1="0.2 mm").controller.switching.eps1 == 2e-4
    pid = load_scenario("pid").with_controller(k_pid_i=0.0)
    assert pid.controller.gains.k_i == 0.0
    assert pid.controller.to_dict()["k_pid_i"] == "0.0 V/(m s)"


def test_defaults_are_the_dataclasses():
    """A scenario that leaves a table out gets its dataclass's defaults: one place."""
    scn = load_scenario("paper-fig10")
    data = scn.to_dict()
    for key in ("metrics", "identification"):
        data.pop(key)
    bare = Scenario.from_dict(data)
    assert bare.metrics == MetricOptions()
    assert bare.identification == type(scn.identification)()
    assert ControllerSpec.from_dict({"law": "switching"}).switching == type(
        scn.controller.switching)()


@pytest.mark.parametrize("name", ["/some/where/victim", "../../escaped", "..", "a b", ""])
def test_a_scenario_name_is_never_a_path(name):
    data = load_scenario("paper-fig10").to_dict()
    data["name"] = name
    with pytest.raises(pn.ParameterError, match="expected a plain name"):
        Scenario.from_dict(data)


def test_compare_refuses_a_scenario_twice(capsys):
    from pneumadrive.cli.commands import main
    assert main(["compare", "paper-fig10", "paper-fig10"]) == 2
    assert "given twice" in capsys.readouterr().err


def test_moves_are_changed_one_by_index_or_all_at_once():
    scn = load_scenario("paper-fig10")
    every = scn.replace(**{"trajectory.moves.duration": "1.2 s"})
    assert [m.duration for m in every.trajectory.moves] == [1.2, 1.2, 1.2]
    assert [m.start for m in every.trajectory.moves] == [m.start for m in scn.trajectory.moves]
    one = scn.replace(**{"trajectory.moves[1].to": "-50 mm"})
    assert [m.target for m in one.trajectory.moves] == [0.125, -0.05, 0.125]
    with pytest.raises(ParameterError, match=r"moves\[3\].to: the trajectory has 3 moves"):
        scn.replace(**{"trajectory.moves[3].to": "0 mm"})
    with pytest.raises(ParameterError, match="KEY one of start, duration, to"):
        scn.replace(**{"trajectory.moves.speed": 1.0})
    with pytest.raises(ParameterError, match="peak speed"):  # validated like the file
        scn.replace(**{"trajectory.moves.duration": "0.5 s"})


def test_bench_sections_lay_over_the_default_or_a_bench_file(tmp_path):
    """[bench.friction] over the default bench (one value changed, the rest the
    default's), or over the bench file that [bench] file names; an unknown section is a
    one-line error naming the allowed ones."""
    base = pn.load_scenario("paper-fig10").to_toml()
    head, _, rest = base.partition("[bench")
    # the scenario without its inline bench, then the overlay
    tail = rest[rest.index("\n[controller]"):]
    over = tmp_path / "over.toml"
    over.write_text(head + '[bench.friction]\nstatic_force_pos = "150 N"\n'
                    '[bench.load]\nmass = "20 kg"\n' + tail)
    scn = pn.load_scenario(over)
    want = pn.default_bench().replace(**{"friction.static_force_pos": 150.0, "load.mass": 20.0})
    assert scn.bench == want
    (tmp_path / "mine.toml").write_text(pn.default_bench().replace(
        **{"cylinder.dead_volume_p": 2e-4}).to_toml())
    on_file = tmp_path / "onfile.toml"
    on_file.write_text(head + '[bench]\nfile = "mine.toml"\n[bench.friction]\n'
                       'static_force_pos = "150 N"\n' + tail)
    scn = pn.load_scenario(on_file)
    assert scn.bench.cylinder.dead_volume_p == 2e-4 and scn.bench.friction.static_force_pos == 150.0
    again = pn.Scenario.from_dict(scn.to_dict())   # written back whole, inline
    assert again.bench == scn.bench
    bad = tmp_path / "bad.toml"
    bad.write_text(head + '[bench.frictio]\nstatic_force_pos = "150 N"\n' + tail)
    with pytest.raises(pn.ParameterError, match=r"bench.frictio: unknown key; allowed: file, "
                                                r"cylinder, load, friction"):
        pn.load_scenario(bad)
