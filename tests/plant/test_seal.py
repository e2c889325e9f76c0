"""Seal friction (friction.model = "seal"): true stick whose band grows with the
chambers' pressures; with its gains at zero it is the stick law to the bit."""

import hashlib

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.errors import ParameterError

from conftest import balanced_pressures


def _digest(result):
    h = hashlib.sha256()
    for name in ("y", "v", "p_P", "p_N", "u_P", "u_N", "F_f"):
        h.update(np.ascontiguousarray(result[name]).tobytes())
    return h.hexdigest()


def test_with_zero_gains_it_is_the_stick_law_to_the_bit():
    scn = pn.load_scenario("paper-fig10")           # the bench chain, stick-slip events
    stick = pn.run_scenario(scn)
    seal = pn.run_scenario(scn.replace(**{"bench.friction.model": "seal"}))
    assert _digest(seal.result) == _digest(stick.result)
    assert [(e.t, e.kind) for e in seal.result.events] == \
        [(e.t, e.kind) for e in stick.result.events]


@pytest.mark.parametrize("gain_p, gain_n", [(4e-5, 0.0), (0.0, -3e-5), (2.5e-5, 1.5e-5)])
def test_the_breakaway_is_where_the_force_leaves_the_band_of_the_current_pressures(
        bench, gain_p, gain_n):
    """Filling chamber P slowly ramps F_a and the pressures together: the carriage breaks
    away between the two samples where F_a crosses F_s0+ + k_P (p_P - P_atm) + k_N (p_N -
    P_atm), not where it crosses F_s0+."""
    seal = bench.replace(**{"friction.model": "seal",
                            "friction.static_gain_pos_p": gain_p,
                            "friction.static_gain_pos_n": gain_n})
    atm = seal.supply.atmospheric_pressure
    p_p, p_n = balanced_pressures(seal)
    r = pn.simulate(seal, np.tile([0.2, -0.2], (3000, 1)),
                    initial=pn.InitialState(pressure_p=p_p, pressure_n=p_n), substeps=4)
    band = (seal.friction.static_force_pos + gain_p * (r["p_P"] - atm)
            + gain_n * (r["p_N"] - atm))
    away = r.events_of("breakaway+")[0]
    k = int(away.t / 1e-3)
    assert r["F_a"][k] <= band[k] and r["F_a"][k + 1] > band[k + 1]
    assert np.all(r["y"][: k + 1] == 0.0) and r["y"][k + 2] > 0.0
    assert abs(band[k] - seal.friction.static_force_pos) > 3.0  # the gains mattered
    # while stuck, friction balances F_a exactly
    np.testing.assert_array_equal(r["F_f"][: k + 1], r["F_a"][: k + 1])


def test_its_gains_take_units_and_refuse_other_models(bench):
    seal = bench.replace(**{"friction.model": "seal", "friction.coulomb_gain_neg_p": "0.85 N/bar"})
    assert seal.friction.options.coulomb_gain_neg_p == pytest.approx(0.85e-5)
    assert pn.Bench.from_dict(seal.to_dict()) == seal
    with pytest.raises(ParameterError, match="coulomb_gain_neg_p"):
        bench.replace(**{"friction.coulomb_gain_neg_p": "0.85 N/bar"})   # the stick law
    with pytest.raises(ParameterError, match="static_gain_pos_p"):
        bench.replace(**{"friction.model": "seal", "friction.static_gain_pos_p": "2 N/Pa"})
