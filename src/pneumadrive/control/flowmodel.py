"""Compiled evaluation of the control model's phi and psi from the packed vector."""

from .._compile import kernel
from .base import P_HIGH, P_LOW, PHI, PSI_NEG, PSI_POS
from .model import DEGREE


@kernel
def _poly(C, at, s):
    acc = 0.0
    for i in range(DEGREE + 1):
        acc = acc * s + C[at + i]
    return acc


@kernel
def _normalised(C, p):
    # the polynomials are trusted on the fitted domain only
    s = (p - C[P_LOW]) / (C[P_HIGH] - C[P_LOW])
    return min(max(s, 0.0), 1.0)


@kernel
def leakage(C, p):
    """phi(p) [kg/s]."""
    return _poly(C, PHI, _normalised(C, p))


@kernel
def gain(C, p, sign):
    """psi(p, sgn u) [kg/(s V)]: psi+ for sign > 0, else psi-."""
    return _poly(C, PSI_POS if sign > 0 else PSI_NEG, _normalised(C, p))
