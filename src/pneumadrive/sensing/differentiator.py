"""Levant's robust exact differentiators, in discrete time (docs/MODEL.md section 7).

First order on a signal f (here the measured velocity, giving the acceleration), with L
a bound of |f''|:

    z0' = z1 - 1.5 L^(1/2) |z0 - f|^(1/2) sign(z0 - f),   z1' = -1.1 L sign(z0 - f)

Second order on the measured position, with the Taylor terms of the discrete form.
Both advance by one sample of length tau per call. Noise-free, the error of the i-th
derivative of a k-th order differentiator is O(L tau^(k+1-i)); with noise of size eps,
O(L^(i/(k+1)) eps^((k+1-i)/(k+1))).
"""

from __future__ import annotations

import math

from pneumadrive.jit.dispatcher import kernel


@kernel
def _sign(e):
    return 1.0 if e > 0.0 else (-1.0 if e < 0.0 else 0.0)


# Levant's standard gains (the defaults): (1.5, 1.1) for the first order, (2.0, 2.12,
# 1.1) for the second; SensorChain makes them configurable.


@kernel
def levant1(z0, z1, f, lipschitz, tau, k1=1.5, k2=1.1):
    """One sample of the first-order differentiator: new (z0 ~ f, z1 ~ f')."""
    e = z0 - f
    s = _sign(e)
    z0_new = z0 + tau * (z1 - k1 * math.sqrt(lipschitz) * math.sqrt(abs(e)) * s)
    z1_new = z1 - tau * k2 * lipschitz * s
    return z0_new, z1_new


@kernel
def levant2(z0, z1, z2, f, lipschitz, tau, k1=2.0, k2=2.12, k3=1.1):
    """One sample of the second-order differentiator: new (z0 ~ f, z1 ~ f', z2 ~ f'')."""
    e = z0 - f
    s = _sign(e)
    a = abs(e)
    z0_new = (z0 + tau * z1 + 0.5 * tau * tau * z2
              - tau * k1 * lipschitz ** (1.0 / 3.0) * a ** (2.0 / 3.0) * s)
    z1_new = z1 + tau * z2 - tau * k2 * lipschitz ** (2.0 / 3.0) * a ** (1.0 / 3.0) * s
    z2_new = z2 - tau * k3 * lipschitz * s
    return z0_new, z1_new, z2_new
