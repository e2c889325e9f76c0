"""Chamber thermodynamics: closed chambers follow the polytropic law (docs/MODEL.md section 2)."""

import pytest
import numpy as np

import pneumadrive as pn


@pytest.mark.slow
def test_closed_chambers_follow_p_v_k_and_the_polytropic_temperature(bench):
    # valves without leakage at 0 V are closed; no friction: an air spring
    closed = bench.replace(**{"flow.leak_fraction": 0.0, "friction.static_force_pos": 0.0,
                              "friction.static_force_neg": 0.0, "friction.coulomb_force_pos": 0.0,
                              "friction.coulomb_force_neg": 0.0, "load.viscous_friction": 0.0})
    c = closed.cylinder
    ini = pn.InitialState(position=0.0, velocity=0.4, pressure_p=4e5, pressure_n=4e5,
                          temperature_p=300.0)
    r = pn.simulate(closed, np.zeros((2000, 2)), initial=ini)
    assert np.ptp(r["y"]) > 0.02  # it really compresses and expands
    k = closed.air.polytropic_index
    vol_p = c.dead_volume_p + c.area_p * (c.stroke / 2 + r["y"])
    vol_n = c.dead_volume_n + c.area_n * (c.stroke / 2 - r["y"])
    for p, vol in ((r["p_P"], vol_p), (r["p_N"], vol_n)):
        invariant = p * vol**k
        assert np.max(np.abs(invariant / invariant[0] - 1)) < 1e-9
    # T^k p^(1-k) = constant (the corrected law), from the initial temperatures
    for temp, p, t0 in ((r["T_P"], r["p_P"], 300.0), (r["T_N"], r["p_N"], 293.15)):
        law = temp**k * p ** (1 - k)
        assert np.max(np.abs(law / (t0**k * 4e5 ** (1 - k)) - 1)) < 1e-12


def test_energy_of_the_air_spring_is_conserved(bench):
    """With k = 1 (isothermal) and no friction the work of the air is p V ln V: an exact
    energy balance of the frictionless oscillator."""
    iso = bench.replace(**{"flow.leak_fraction": 0.0, "air.polytropic_index": 1.0,
                           "friction.static_force_pos": 0.0, "friction.static_force_neg": 0.0,
                           "friction.coulomb_force_pos": 0.0, "friction.coulomb_force_neg": 0.0,
                           "load.viscous_friction": 0.0})
    c = iso.cylinder
    r = pn.simulate(iso, np.zeros((1500, 2)),
                    initial=pn.InitialState(velocity=0.3, pressure_p=4e5, pressure_n=4e5))
    vp = c.dead_volume_p + c.area_p * (c.stroke / 2 + r["y"])
    vn = c.dead_volume_n + c.area_n * (c.stroke / 2 - r["y"])
    vp0, vn0 = vp[0], vn[0]
    # potential energy of each isothermal gas: p0 V0 [x - 1 - ln x], x = V/V0 ... plus F_ext y
    pot = (4e5 * vp0 * (vp / vp0 - 1 - np.log(vp / vp0))
           + 4e5 * vn0 * (vn / vn0 - 1 - np.log(vn / vn0)))
    work_p0 = (4e5 * c.area_p - 4e5 * c.area_n - iso.external_force) * r["y"]
    energy = 0.5 * iso.load.mass * r["v"] ** 2 + pot - work_p0
    assert np.max(np.abs(energy - energy[0])) < 1e-7 * energy[0]
