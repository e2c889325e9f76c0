"""The other position laws on the default bench with the bench's measurement chain:
stick-slip without the supervisor, none with it (issue: stick-slip is not one law's fault)."""

import pytest

import pneumadrive as pn
from pneumadrive.cli.commands import main
from pneumadrive.experiments.scenario import load_scenario, run_scenario

LAWS = ("backstepping", "sliding", "supertwisting", "pid")


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.slow
def test_each_law_slips_alone_and_not_under_the_supervisor(law, seed):
    alone = load_scenario(law)
    held = load_scenario(f"{law}-switching")
    assert not alone.sensors.ideal and alone.controller.position_law == law
    m_alone = run_scenario(alone.with_sensors(alone.sensors.with_seed(seed))).metrics
    m_held = run_scenario(held.with_sensors(held.sensors.with_seed(seed))).metrics
    print(f"{law} seed {seed}: alone {len(m_alone['slip_events'])} slips, static "
          f"{1e3 * m_alone['mean_static_error_m']:.3f} mm; switching "
          f"{len(m_held['slip_events'])} slips, static {1e3 * m_held['mean_static_error_m']:.3f} mm")
    assert len(m_alone["slip_events"]) >= 2
    assert m_held["slip_events"] == []
    assert m_held["pressure_drift_pa_per_s"] < 3e3 < m_alone["pressure_drift_pa_per_s"]


def test_the_laws_track_well_enough_to_compare():
    for law in LAWS:
        m = run_scenario(load_scenario(law)).metrics
        limit = 15e-3 if law == "pid" else 3e-3  # the PID baseline tracks far worse
        assert m["max_dynamic_error_m"] < limit, law


@pytest.mark.parametrize("extra,match", [
    ('c1 = 1.0', r"controller.c1: not a gain of position_law = 'sliding'"),
    ('k_y = 1.0', r"controller.k_y: not a gain of position_law = 'sliding'"),
    ('k_p = 300.0', r"controller.k_p: not a gain of position_law = 'sliding' with law = 'position'"),
])
def test_bad_law_settings_are_refused(tmp_path, extra, match):
    from importlib import resources
    text = (resources.files("pneumadrive") / "data" / "scenarios" / "sliding.toml").read_text()
    path = tmp_path / "s.toml"
    path.write_text(text.replace("[controller]\n", f"[controller]\n{extra}\n"))
    with pytest.raises(pn.ParameterError, match=match):
        load_scenario(path)
    path.write_text(text.replace('position_law = "sliding"', 'position_law = "fuzzy"'))
    with pytest.raises(pn.ParameterError, match=r"controller.position_law = 'fuzzy': must be one of"):
        load_scenario(path)
    path.write_text(text.replace('phi = "0.5 m/s^2"', 'phi = "-1 m/s^2"'))
    with pytest.raises(pn.ParameterError, match=r"controller.phi = -1 m/s\^2: outside the allowed range \(0, "):
        run_scenario(load_scenario(path))


def test_compare_rows_lists_every_law(capsys):
    assert main(["compare", *LAWS, *(f"{law}-switching" for law in LAWS), "--rows"]) == 0
    out = capsys.readouterr().out
    for law in LAWS:
        assert f"\n{law} " in out and f"{law}-switching" in out
    assert "max dyn. error [mm]" in out.splitlines()[0]


def test_pid_slips_without_integral_action_too():
    """The textbook cause of stick-slip is integral action; here a PID without it slips
    as often: the chambers integrate the valve flow, so any position law that commands
    the valves from the position error ramps the force while the carriage is stuck."""
    with_i = run_scenario(load_scenario("pid")).metrics
    without = run_scenario(load_scenario("pid").with_controller(k_pid_i=0.0)).metrics
    print(f"pid slips: k_i = 100: {len(with_i['slip_events'])}, k_i = 0: {len(without['slip_events'])}")
    assert len(without["slip_events"]) >= 0.5 * len(with_i["slip_events"]) >= 2


@pytest.mark.parametrize("name", ["supertwisting-switching", "pid"])
@pytest.mark.slow
def test_other_laws_give_the_same_result_on_both_paths(name):
    """Laws with integrators (super-twisting's nu, PID's integral), compiled and through
    the generic path, with the bench's chain: equal to the bit."""
    import numpy as np
    scn = load_scenario(name)
    a = run_scenario(scn, compiled=True).result
    b = run_scenario(scn, compiled=False).result
    for sig in a.names:
        np.testing.assert_array_equal(a[sig], b[sig], err_msg=sig)


def test_a_law_with_integrators_refuses_another_sample_time(bench):
    model, _ = pn.identify(bench)
    law = pn.SuperTwisting(bench, model, sample_time=1e-3)
    traj = load_scenario("supertwisting").trajectory
    with pytest.raises(pn.ParameterError, match=r"sample_time = 0.002 s: the controller was made for 0.001 s"):
        pn.simulate(bench, law, trajectory=traj, sample_time=2e-3)
