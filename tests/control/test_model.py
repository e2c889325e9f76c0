"""Identification of the control model (Eq. 5-6) from the static characteristic."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.control.model import (CharacteristicData, IdentificationError, fit_control_model,
                                       identify, sample_characteristic)
from pneumadrive.plant.drive import characteristic
from pneumadrive.plant.flow import FlowMap


def test_fit_recovers_a_characteristic_that_is_exactly_affine_polynomial():
    """A characteristic built from known degree-5 polynomials is recovered exactly."""
    rng = np.random.default_rng(1)
    phi, psi_p, psi_n = (rng.normal(size=6) * 1e-4 for _ in range(3))
    psi_p[-1], psi_n[-1] = 1e-3, 1e-3  # positive over [0, 1]
    lo, hi = 1e5, 7e5
    u = np.linspace(-10, 10, 41)
    p = np.linspace(lo, hi, 25)
    s = (p - lo) / (hi - lo)
    q = np.polyval(phi, s)[None, :] + np.where(u[:, None] > 0, np.polyval(psi_p, s)[None, :],
                                               np.polyval(psi_n, s)[None, :]) * u[:, None]
    m = fit_control_model(CharacteristicData(u, p, q), p_low=lo, p_high=hi, u_limit=10.0)
    np.testing.assert_allclose(m.phi, phi, atol=1e-12)
    np.testing.assert_allclose(m.psi_pos, psi_p, atol=1e-12)
    np.testing.assert_allclose(m.psi_neg, psi_n, atol=1e-12)
    assert all(v == pytest.approx(1.0, abs=1e-12) for v in m.r2.values())
    np.testing.assert_allclose(m.flow(u[:, None], p[None, :]), q, atol=1e-15)


def test_default_bench_model_fits_like_the_paper(bench):
    model, data = identify(bench)
    assert all(r2 > 0.96 for r2 in model.r2.values()), model.r2
    fine = np.linspace(1e5, 7e5, 500)
    assert np.all(model.gain(fine, 1) > 0) and np.all(model.gain(fine, -1) > 0)
    # the fit reproduces the characteristic; its worst error (5.6 % of the full flow) is
    # at full opening next to P_S, where Phi's square root is steepest
    q_fit = model.flow(data.u[:, None], data.p[None, :])
    assert np.max(np.abs(q_fit - data.q)) < 0.08 * np.max(np.abs(data.q))
    inner = (data.p > 1.5e5) & (data.p < 6.5e5)
    assert np.max(np.abs(q_fit - data.q)[:, inner]) < 0.03 * np.max(np.abs(data.q))
    # leakage crosses zero near the plant's leakage equilibrium
    from pneumadrive.plant.equilibrium import leakage_equilibrium
    zero = fine[np.argmin(np.abs(model.leakage(fine)))]
    assert zero == pytest.approx(leakage_equilibrium(bench), rel=0.03)


def test_model_from_a_measured_map_is_close_to_the_analytic_one(bench, tmp_path):
    q = characteristic(bench)
    u = np.linspace(-10, 10, 21)
    p = np.linspace(1e5, 7e5, 31)
    FlowMap(u, p, q(u[:, None], p[None, :])).to_csv(tmp_path / "m.csv")
    import dataclasses
    mapped = dataclasses.replace(bench, flow=dataclasses.replace(bench.flow,
                                                                 map_file=str(tmp_path / "m.csv")))
    a, _ = identify(bench)
    b, _ = identify(mapped)
    fine = np.linspace(1.5e5, 6.5e5, 50)
    for sign in (1, -1):
        np.testing.assert_allclose(b.gain(fine, sign), a.gain(fine, sign), rtol=0.05)


def test_a_model_with_non_positive_psi_is_refused():
    u = np.linspace(-10, 10, 21)
    p = np.linspace(1e5, 7e5, 25)
    s = (p - 1e5) / 6e5
    psi = 1e-3 * (0.5 - s)  # changes sign in the domain
    q = psi[None, :] * u[:, None]
    with pytest.raises(IdentificationError, match=r"psi\+\(p\) = .* must be > 0 over"):
        fit_control_model(CharacteristicData(u, p, q), p_low=1e5, p_high=7e5, u_limit=10.0)


def test_sampling_options_are_validated(bench):
    with pytest.raises(pn.ParameterError, match=r"u_step = 0 V: allowed range \(0, 10\] V"):
        sample_characteristic(bench, u_step=0.0)
    with pytest.raises(pn.ParameterError, match="n_p = 3"):
        sample_characteristic(bench, n_p=3)
