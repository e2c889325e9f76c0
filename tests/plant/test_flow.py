"""Invariants of the flow stage (docs/MODEL.md section 2), and the measured-map reader."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import pneumadrive as pn
from pneumadrive.plant.drive import characteristic
from pneumadrive.plant.flow import FlowMap, flow_function, flow_law, orifice
from pneumadrive.plant.equilibrium import leakage_equilibrium

B_CR, R_LAM = 0.3, 1e-3
LAW = flow_law(B_CR, R_LAM)
pressures = st.floats(1e4, 1e7)


@settings(max_examples=200, deadline=None)
@given(p_up=pressures, r1=st.floats(0.0, B_CR), r2=st.floats(0.0, B_CR), c=st.floats(1e-10, 1e-7))
def test_choked_flow_does_not_depend_on_downstream_pressure(p_up, r1, r2, c):
    q1 = orifice(c, p_up, 1.0, r1 * p_up, 1.0, 1.185, LAW)
    q2 = orifice(c, p_up, 1.0, r2 * p_up, 1.0, 1.185, LAW)
    assert q1 == q2 == pytest.approx(c * 1.185 * p_up, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(p=pressures, c=st.floats(1e-10, 1e-7), temp=st.floats(200.0, 500.0))
def test_no_flow_at_equal_pressures(p, c, temp):
    root = np.sqrt(293.15 / temp)
    assert orifice(c, p, root, p, root, 1.185, LAW) == 0.0


@settings(max_examples=300, deadline=None)
@given(p_a=pressures, p_b=pressures, c=st.floats(1e-10, 1e-7))
def test_flow_reverses_with_the_pressure_difference(p_a, p_b, c):
    q_ab = orifice(c, p_a, 1.0, p_b, 1.0, 1.185, LAW)
    q_ba = orifice(c, p_b, 1.0, p_a, 1.0, 1.185, LAW)
    assert q_ab == -q_ba
    assert np.sign(q_ab) == np.sign(p_a - p_b)


def test_flow_function_is_continuous_and_monotone():
    r = np.linspace(0.0, 1.0, 200001)
    phi = np.array([flow_function(x, LAW) for x in r])
    assert phi[0] == 1.0 and phi[-1] == 0.0
    assert np.all(np.diff(phi) <= 0.0)
    assert np.max(np.abs(np.diff(phi))) < 1e-3  # no jump, including at the laminar edge
    # the elliptic law itself above the critical ratio
    x = 0.65
    assert flow_function(x, LAW) == pytest.approx(np.sqrt(1 - ((x - B_CR) / (1 - B_CR))**2))


def test_valve_characteristic_signs(bench):
    q = characteristic(bench)
    p = np.linspace(1.2e5, 6.8e5, 29)
    assert np.all(q(10.0, p) > 0) and np.all(q(-10.0, p) < 0)
    assert np.all(np.diff(q(5.0, p)) < 0)  # filling slows as the chamber rises
    # at full opening the supply orifice alone: choked below b_cr P_S
    c = bench.flow.max_conductance
    assert q(10.0, 1.5e5) == pytest.approx(c * 1.185 * 7e5
                                           - 0.02 * c * 1.185 * 1.5e5 * np.sqrt(1 - ((1 / 1.5 - 0.3) / 0.7) ** 2),
                                           rel=1e-12)


def test_leakage_equilibrium_is_where_phi_vanishes(bench):
    q = characteristic(bench)
    p_eq = leakage_equilibrium(bench)
    assert 1e5 < p_eq < 7e5
    assert abs(float(q(0.0, p_eq))) < 1e-12
    assert q(0.0, p_eq - 1e3) > 0 > q(0.0, p_eq + 1e3)
    # chamber P of the drive, at its dead volume with the valve centred, settles there;
    # its temperature is chosen to be T_S at p_eq, where the characteristic was taken
    e = 1 - 1 / bench.air.polytropic_index
    t_s = bench.supply.supply_temperature
    held = bench.replace(**{"friction.static_force_pos": 5e3, "friction.static_force_neg": 5e3})
    for start in (0.7, 1.25):
        r = pn.simulate(held, np.zeros((8000, 2)),
                        initial=pn.InitialState(position=-bench.cylinder.stroke / 2,
                                                pressure_p=start * p_eq, pressure_n=1e5,
                                                temperature_p=t_s * start**e))
        assert r["y"][-1] == -bench.cylinder.stroke / 2
        assert r["p_P"][-1] == pytest.approx(p_eq, rel=1e-4)


def _sampled_map(bench):
    q = characteristic(bench)
    u = np.linspace(-10, 10, 41)
    p = np.linspace(1e5, 7e5, 61)
    return FlowMap(u, p, q(u[:, None], p[None, :]))


def test_map_round_trip_and_interpolation(bench, tmp_path):
    m = _sampled_map(bench)
    path = tmp_path / "map.csv"
    m.to_csv(path)
    again = FlowMap.from_csv(path)
    np.testing.assert_array_equal(again.q, m.q)
    # exact at the nodes, bilinear between them
    assert again(m.u[7], m.p[11]) == m.q[7, 11]
    u_mid, p_mid = 0.5 * (m.u[7] + m.u[8]), 0.5 * (m.p[11] + m.p[12])
    assert again(u_mid, p_mid) == pytest.approx(m.q[7:9, 11:13].mean(), rel=1e-12)


@pytest.mark.slow
def test_simulation_with_a_measured_map_matches_the_analytic_map(bench, tmp_path):
    m = _sampled_map(bench)
    m.to_csv(tmp_path / "map.csv")
    data = bench.to_toml()
    data = data.replace("[flow]\n", '[flow]\nmap_file = "map.csv"\n')
    (tmp_path / "bench.toml").write_text(data)
    mapped = pn.Bench.from_toml(tmp_path / "bench.toml")
    assert mapped.map_path() == tmp_path / "map.csv"
    t = np.arange(2000) * 1e-3
    u = 2.0 * np.sin(2 * np.pi * t)
    ini = pn.InitialState(pressure_p=4.5e5, pressure_n=4.5e5)
    a = pn.simulate(bench, np.column_stack([u, -u]), initial=ini)
    b = pn.simulate(mapped, np.column_stack([u, -u]), initial=ini)
    # the map is sampled at 0.1 bar: the two plants differ only by interpolation
    assert np.max(np.abs(a["p_P"] - b["p_P"])) < 5e3
    assert np.max(np.abs(a["y"] - b["y"])) < 2e-3


@pytest.mark.parametrize("text,reason", [
    ("u,p,q\n0,1e5,0\n", ":1: header must be"),
    ("u_V,p_Pa,qm_kg_s\n0,1e5\n", ":2: expected 3 columns"),
    ("u_V,p_Pa,qm_kg_s\n0,1e5,0\n0,abc,1\n", ":3: not a number"),
    ("u_V,p_Pa,qm_kg_s\n0,1e5,nan\n", ":2: values must be finite"),
    ("u_V,p_Pa,qm_kg_s\n0,-1e5,0\n", ":2: p_Pa = -100000 must be > 0"),
    ("u_V,p_Pa,qm_kg_s\n0,1e5,0\n0,1e5,1\n", ":3: duplicate point"),
    ("u_V,p_Pa,qm_kg_s\n0,1e5,0\n1,1e5,0\n0,2e5,0\n", "do not fill the 2 x 2 grid"),
    ("u_V,p_Pa,qm_kg_s\n", "no data rows"),
])
def test_malformed_maps_are_refused_with_line_and_reason(tmp_path, text, reason):
    path = tmp_path / "m.csv"
    path.write_text(text)
    with pytest.raises(pn.ParameterError, match=reason.replace("(", r"\(")):
        FlowMap.from_csv(path)


def _bench_with_map(bench, tmp_path, m):
    m.to_csv(tmp_path / "map.csv")
    data = bench.to_toml().replace("[flow]\n", '[flow]\nmap_file = "map.csv"\n')
    (tmp_path / "bench.toml").write_text(data)
    return pn.Bench.from_toml(tmp_path / "bench.toml")


@pytest.mark.parametrize("change, reason", [
    (lambda m: FlowMap(m.u[16:25], m.p[20:41], m.q[16:25, 20:41]),
     r"u covers \[-2, 2\] V, the valve's commands \[-10, 10\] V"),
    (lambda m: FlowMap(m.u, m.p[20:41], m.q[:, 20:41]),
     r"p covers \[300000, 500000\] Pa, the chambers' \[100000, 700000\] Pa"),
    (lambda m: FlowMap(m.u, m.p, -m.q), "a full opening must fill the chamber"),
    (lambda m: FlowMap(m.u, m.p, 0.0 * m.q), r"q_m = 0 kg/s at u = 10 V"),
])
def test_a_map_that_cannot_stand_for_the_valve_is_refused(bench, tmp_path, change, reason):
    """A map covering part of the domain (it would be extrapolated silently), with the
    wrong flow sign, or with no flow: refused when the plant is packed, with the figures."""
    mapped = _bench_with_map(bench, tmp_path, change(_sampled_map(bench)))
    with pytest.raises(pn.ParameterError, match=reason):
        pn.simulate(mapped, np.zeros((10, 2)))
