"""Chambers with heat exchange through the walls (plant/thermal.py, MODEL.md 2.3.1):
closed-form answers of the energy balance, and the default left as it was."""

import math

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.plant.drive import plant_plugins

SEALED = {"flow.leak_fraction": 0.0}  # a centred spool with no leakage: no flow at all


def _volumes(bench, y):
    c = bench.cylinder
    return (c.dead_volume_p + c.area_p * (c.stroke / 2 + y),
            c.dead_volume_n + c.area_n * (c.stroke / 2 - y))


@pytest.mark.parametrize("h", [5.0, 30.0, 200.0])
@pytest.mark.slow
def test_a_sealed_chamber_at_rest_relaxes_to_the_wall_with_its_time_constant(h):
    """m c_v dT/dt = h A_w (T_w - T) at constant volume and mass: T - T_w decays as
    exp(-t / tau), tau = m c_v / (h A_w), A_w the chamber's wetted area."""
    bench = pn.default_bench().replace(**SEALED, **{
        "chamber.heat_transfer": f"{h} W/(m^2 K)", "chamber.wall_temperature": "300 K",
        "friction.static_force_pos": 1e5, "friction.static_force_neg": 1e5})
    y0, t_p0, t_n0, p_p0, p_n0 = 0.05, 340.0, 260.0, 4e5, 3e5
    init = pn.InitialState(position=y0, pressure_p=p_p0, pressure_n=p_n0,
                           temperature_p=t_p0, temperature_n=t_n0)
    r = pn.simulate(bench, np.zeros((8000, 2)), sample_time=1e-3, substeps=1, initial=init)
    c, r_gas, gamma = bench.cylinder, bench.air.gas_constant, bench.air.heat_capacity_ratio
    c_v = r_gas / (gamma - 1.0)
    v_p, v_n = _volumes(bench, y0)
    area_p = 2 * c.area_p + math.pi * c.bore * v_p / c.area_p
    area_n = 2 * c.area_n + math.pi * (c.bore + c.rod_diameter) * v_n / c.area_n
    tau_p = p_p0 * v_p / (r_gas * t_p0) * c_v / (h * area_p)
    tau_n = p_n0 * v_n / (r_gas * t_n0) * c_v / (h * area_n)
    assert np.ptp(r["y"]) == 0.0  # held by friction
    expected_p = 300.0 + (t_p0 - 300.0) * np.exp(-r.t / tau_p)
    expected_n = 300.0 + (t_n0 - 300.0) * np.exp(-r.t / tau_n)
    np.testing.assert_allclose(r["T_P"], expected_p, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r["T_N"], expected_n, rtol=0, atol=1e-9)
    # the mass in each chamber does not change: p / T is constant
    for p, t, ratio in ((r["p_P"], r["T_P"], p_p0 / t_p0), (r["p_N"], r["T_N"], p_n0 / t_n0)):
        np.testing.assert_allclose(p / t, ratio, rtol=1e-12)


def test_adiabatic_chambers_follow_the_isentropic_law():
    """h = 0: sealed chambers compressed and expanded by a free carriage keep
    p V^gamma and T V^(gamma - 1) (to the integration's accuracy, fourth order)."""
    frictionless = {f"friction.{k}_force_{s}": 0.0 for k in ("static", "coulomb")
                    for s in ("pos", "neg")}
    bench = pn.default_bench().replace(**SEALED, **frictionless, **{
        "chamber.heat_transfer": 0.0, "load.viscous_friction": 0.0})
    r = pn.simulate(bench, np.zeros((2000, 2)), sample_time=1e-3, substeps=8,
                    initial=pn.InitialState(position=0.0, velocity=0.5))
    assert np.ptp(r["y"]) > 0.1  # it really moved
    gamma = bench.air.heat_capacity_ratio
    v_p, v_n = _volumes(bench, r["y"])
    for p, t, vol in ((r["p_P"], r["T_P"], v_p), (r["p_N"], r["T_N"], v_n)):
        for invariant in (p * vol ** gamma, t * vol ** (gamma - 1.0)):
            assert np.ptp(invariant) / invariant[0] < 1e-8


def test_a_large_coefficient_makes_slow_compression_isothermal():
    """With h A_w large against the compression rate the air stays at the wall's
    temperature (p V = const), where the adiabatic chamber heats up."""
    base = pn.default_bench().replace(**SEALED, **{
        "friction.static_force_pos": 0.0, "friction.static_force_neg": 0.0,
        "friction.coulomb_force_pos": 0.0, "friction.coulomb_force_neg": 0.0,
        "load.viscous_friction": 3000.0})  # a slow, damped stroke
    init = pn.InitialState(position=0.0, pressure_p=5e5, pressure_n=2e5)
    hot = pn.simulate(base.replace(**{"chamber.heat_transfer": 0.0}), np.zeros((3000, 2)),
                      initial=init)
    cold = pn.simulate(base.replace(**{"chamber.heat_transfer": 1e4}), np.zeros((3000, 2)),
                       initial=init)
    t_s = base.supply.supply_temperature
    assert np.max(hot["T_N"]) > t_s + 20.0   # compressed adiabatically: hot
    assert np.max(np.abs(cold["T_N"] - t_s)) < 1.0  # through the walls: isothermal
    _, v_n = _volumes(base, cold["y"])
    pv = cold["p_N"] * v_n
    assert np.ptp(pv) / pv[0] < 0.01


def test_without_the_option_the_chambers_are_the_papers():
    """No chamber.heat_transfer: the polytropic plug-in, today's model (the pinned runs
    check it bitwise); a coefficient switches to the energy balance."""
    bench = pn.default_bench()
    assert bench.chamber.heat_transfer is None
    assert plant_plugins(bench)[2].name == "polytropic"
    on = bench.replace(**{"chamber.heat_transfer": "25 W/(m^2 K)"})
    assert plant_plugins(on)[2].name == "thermal"
    assert on.chamber.heat_transfer == 25.0
    assert "[chamber]" not in bench.to_toml() and "[chamber]" in on.to_toml()
    with pytest.raises(pn.ParameterError, match=r"chamber.heat_transfer = -1.*allowed range"):
        bench.replace(**{"chamber.heat_transfer": -1.0})
    with pytest.raises(pn.ParameterError, match="heat_capacity_ratio"):
        bench.replace(**{"air.heat_capacity_ratio": 2.0})
