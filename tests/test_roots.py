"""The rest state's root finder is SciPy's brentq, iterate for iterate."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq as scipy_brentq

import pneumadrive as pn
from pneumadrive._roots import brentq


def _outcome(solver, f, xtol):
    try:
        return solver(f, -2.0, 2.0, xtol=xtol)
    except (RuntimeError, ValueError) as e:
        return type(e).__name__


def test_same_roots_as_scipy_to_the_bit():
    rng = np.random.default_rng(0)
    for i in range(600):
        c, r = rng.normal(size=2), rng.uniform(-1, 1)
        f = [lambda x: (x - r) * (1 + c[0] ** 2) + c[1] * (x - r) ** 3,
             lambda x: math.exp(c[0] * x) - math.exp(c[0] * r),
             lambda x: math.atan(50 * (x - r)) + 1e-3 * c[1] * (x - r),
             lambda x: (x - r) ** 3][i % 4]
        for xtol in (1e-6, 1e-12):
            assert _outcome(brentq, f, xtol) == _outcome(scipy_brentq, f, xtol)


def test_refuses_a_bracket_without_a_sign_change():
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)


def test_rest_pressures_balance_the_force():
    bench = pn.default_bench()
    p_p, p_n, u = pn.rest_pressures(bench)
    c = bench.cylinder
    assert abs(c.area_p * p_p - c.area_n * p_n - bench.external_force) < 1e-6
