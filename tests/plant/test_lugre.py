"""LuGre friction (plant/friction/lugre.py): its steady state is the Stribeck curve, its
pre-sliding is sigma0-stiff and bounded, and it runs the paper's experiments."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import pneumadrive as pn
from pneumadrive.plant.drive import pack
from pneumadrive.plant.friction.lugre import bristle_rate, lugre_force, stribeck_level
from pneumadrive.plant.friction.stick import sliding_friction


@pytest.fixture(scope="module")
def lugre(bench):
    return bench.replace(**{"friction.model": "lugre"})


@pytest.mark.parametrize("v", [-0.3, -0.02, -1e-3, 2e-3, 0.01, 0.05, 0.4])
def test_steady_state_is_the_stribeck_curve(lugre, v):
    """At constant v, z(t) = z_ss (1 - exp(-sigma0 |v| t / g(v))) (closed form, since
    dz/dt is linear in z), and the force settles on the stick model's sliding friction."""
    P, _ = pack(lugre, 293.15, 293.15)
    fr, opt = lugre.friction, lugre.friction.options
    g = stribeck_level(v, P)
    z_ss = np.sign(v) * g / opt.bristle_stiffness
    rate = opt.bristle_stiffness * abs(v) / g
    t_end = 20.0 / rate
    sol = solve_ivp(lambda t, z: [bristle_rate(v, z[0], P)], (0.0, t_end), [0.0],
                    rtol=1e-11, atol=1e-15, dense_output=True)
    t = np.linspace(0.0, t_end, 50)
    np.testing.assert_allclose(sol.sol(t)[0], z_ss * (1 - np.exp(-rate * t)), rtol=1e-7,
                               atol=1e-12 * abs(z_ss))
    stribeck = sliding_friction(v, int(np.sign(v)), fr.static_force_pos, fr.static_force_neg,
                                fr.coulomb_force_pos, fr.coulomb_force_neg, fr.stribeck_constant)
    assert lugre_force(v, z_ss, P) == pytest.approx(stribeck + opt.bristle_viscous * v, rel=1e-12)


def _held(bench, force, duration=1.5):
    """The carriage under a constant applied force: sealed chambers (no leakage, valves
    closed) so large that the air adds no stiffness."""
    b = bench.replace(**{"flow.leak_fraction": 0.0, "cylinder.dead_volume_p": 1.0,
                         "cylinder.dead_volume_n": 1.0})
    c = b.cylinder
    p_p = 4e5
    p_n = (c.area_p * p_p - b.external_force - force) / c.area_n
    n = int(duration / 1e-3)
    return pn.simulate(b, np.zeros((n, 2)), substeps=4,
                       initial=pn.InitialState(pressure_p=p_p, pressure_n=p_n))


@pytest.mark.slow
def test_presliding_is_sigma0_stiff_and_bounded(lugre):
    """Below F_s the carriage creeps to a bounded displacement: for a small force f,
    y -> f / sigma0 (quasi-statically, dz = dy (1 - sigma0 z / g), so
    y = -(g / sigma0) ln(1 - f / g): 2.5 % above f / sigma0 here)."""
    sigma0 = lugre.friction.options.bristle_stiffness
    fs = lugre.friction.static_force_pos
    small = _held(lugre, 0.05 * fs)
    y_end = small["y"][-1]
    assert y_end == pytest.approx(0.05 * fs / sigma0, rel=0.05)
    assert abs(small["v"][-1]) < 1e-7
    # below F_c, so that even the bristle's overshoot after the sudden force cannot make
    # it slide (a sudden 0.8 F_s does: the Stribeck curve falls below it as v rises)
    # (the sudden force overshoots the bristle and slips it by about as much again:
    # measured 2.2 f / sigma0 in all)
    f = 0.5 * fs
    big = _held(lugre, f)
    assert np.max(np.abs(big["y"])) < 3 * f / sigma0
    assert abs(big["v"][-1]) < 1e-6
    # at rest the bristle carries the whole force: z = f / sigma0, F_f = sigma0 z
    assert big["z"][-1] == pytest.approx(f / sigma0, rel=1e-3)
    np.testing.assert_allclose(big["F_f"][-1], sigma0 * big["z"][-1], rtol=1e-6)


def test_above_the_static_force_it_slides(lugre):
    r = _held(lugre, 1.2 * lugre.friction.static_force_pos, duration=0.3)
    assert r.events_of("breakaway+")
    assert r["y"][-1] > 10 * lugre.friction.static_force_pos / lugre.friction.options.bristle_stiffness


def test_lugre_is_chosen_in_the_bench_file_and_refuses_stray_keys(tmp_path, lugre):
    text = lugre.to_toml()
    assert 'model = "lugre"' in text and "bristle_stiffness" in text
    path = tmp_path / "b.toml"
    path.write_text(text.replace('bristle_stiffness = "1000000.0 N/m"',
                                 'bristle_stiffness = "2e5 N/m"'))
    again = pn.Bench.from_toml(path)
    assert again.friction.options.bristle_stiffness == 2e5
    path.write_text(text.replace('model = "lugre"', 'model = "stick"'))
    with pytest.raises(pn.ParameterError, match=r"friction.bristle_damping: unknown parameter"):
        pn.Bench.from_toml(path)
    with pytest.raises(pn.ParameterError, match=r"friction.model = 'dahl': must be one of"):
        lugre.replace(**{"friction.model": "dahl"})
