"""The spool with overlap or underlap (plant/lapped.py) against its openings' closed form."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.plant.drive import characteristic, pack, plant_plugins
from pneumadrive.plant.flow import flow_law, orifice

P_GRID = np.linspace(1.2e5, 6.8e5, 9)


def _orifices(bench, o_in, o_out, p):
    """q_m of the two ISO 6358 orifices opened by the fractions o_in, o_out (closed form
    of the flow stage, at T = T_S)."""
    fl, su = bench.flow, bench.supply
    c_leak = fl.leak_fraction * fl.max_conductance
    span = fl.max_conductance - c_leak
    root = np.sqrt(fl.reference_temperature / su.supply_temperature)
    law = flow_law(fl.critical_ratio, fl.laminar_ratio)
    q_in = orifice(c_leak + span * o_in, su.supply_pressure, root, p, root, fl.reference_density, law)
    q_out = orifice(c_leak + span * o_out, p, root, su.exhaust_pressure, root,
                    fl.reference_density, law)
    return q_in - q_out


@pytest.mark.parametrize("u0", [0.5, -0.3])
def test_openings_follow_the_closed_form(bench, u0):
    b = bench.replace(**{"valve.overlap": u0})
    assert plant_plugins(b)[1].name == "iso6358-lapped"
    q = characteristic(b)
    lim = b.valve.command_limit
    for u in (-10.0, -4.0, -0.6, -0.5, -0.2, 0.0, 0.2, 0.45, 0.5, 0.7, 3.0, 9.9, 10.0):
        o_in = min(max((u - u0) / (lim - u0), 0.0), 1.0)
        o_out = min(max((-u - u0) / (lim - u0), 0.0), 1.0)
        for p in P_GRID:
            assert q(u, p) == pytest.approx(_orifices(b, o_in, o_out, p), rel=1e-12, abs=1e-18)


def test_an_overlap_is_a_dead_band_and_an_underlap_a_leakage_band(bench):
    zero = characteristic(bench)
    over = characteristic(bench.replace(**{"valve.overlap": 0.5}))
    under = characteristic(bench.replace(**{"valve.overlap": -0.5}))
    for p in P_GRID:
        leak = zero(0.0, p)
        # inside the dead band only the leakage flows
        for u in (-0.5, -0.25, 0.0, 0.3, 0.5):
            assert over(u, p) == pytest.approx(leak, rel=1e-12)
        # past it, the zero-lapped map of the rescaled command
        assert over(3.0, p) == pytest.approx(zero(10.0 * 2.5 / 9.5, p), rel=1e-12)
    # an underlap leaks more at null: both ports open, and the null pressure sits nearer
    # the middle of the supply range, with a steeper slope through it
    p_mid = 4e5
    assert abs(under(0.0, 6.5e5)) > abs(zero(0.0, 6.5e5))
    assert abs(under(0.0, 1.5e5)) > abs(zero(0.0, 1.5e5))
    assert (under(0.0, p_mid + 1e4) - under(0.0, p_mid - 1e4)) < (
        zero(0.0, p_mid + 1e4) - zero(0.0, p_mid - 1e4))


def test_zero_overlap_keeps_the_critical_centre_map(bench):
    assert plant_plugins(bench)[1].name == "iso6358"
    assert "lap" not in pack(bench, 293.15, 293.15)[0].dtype.names


def test_an_overlap_with_a_measured_map_is_refused(bench, tmp_path):
    from pneumadrive.plant.flow import FlowMap
    u = np.linspace(-10, 10, 5)
    p = np.linspace(1e5, 7e5, 4)
    FlowMap(u, p, characteristic(bench)(u[:, None], p[None, :])).to_csv(tmp_path / "m.csv")
    b = bench.replace(**{"flow.map_file": str(tmp_path / "m.csv"), "valve.overlap": 0.5})
    with pytest.raises(pn.ParameterError, match=r"valve.overlap = 0.5 V: a measured flow map"):
        pn.simulate(b, np.zeros((10, 2)))


@pytest.mark.slow
def test_the_position_loop_runs_with_an_overlapped_valve(bench):
    """A dead band of 0.2 V: the loop still tracks (the model is identified from the
    lapped characteristic)."""
    scn = pn.load_scenario("paper-fig10")
    scn = scn.with_bench(scn.bench.replace(**{"valve.overlap": 0.2}))
    # the paper's model (q = phi + psi u) does not fit a lapped spool: refused unless allowed
    with pytest.raises(pn.IdentificationError, match=r"R\^2 psi\+ 0\.\d+.*below 0.96.*"
                       r"valve.overlap = 0.2 V.*allow_poor_fit"):
        pn.run_scenario(scn)
    scn = scn.replace(**{"identification.allow_poor_fit": True})
    m = pn.run_scenario(scn).metrics
    assert m["max_dynamic_error_m"] < 5e-3
