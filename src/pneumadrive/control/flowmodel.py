"""Compiled evaluation of the control model's phi and psi from its record (Eq. 6)."""

from pneumadrive.jit.dispatcher import kernel


@kernel
def _poly(c, s):
    acc = 0.0
    for i in range(c.shape[0]):
        acc = acc * s + c[i]
    return acc


@kernel
def _normalised(M, p):
    # the polynomials are trusted on the fitted domain only
    s = (p - M.p_low) / (M.p_high - M.p_low)
    return min(max(s, 0.0), 1.0)


@kernel
def leakage(M, p):
    """phi(p) [kg/s]."""
    return _poly(M.phi, _normalised(M, p))


@kernel
def gain(M, p, sign):
    """psi(p, sgn u) [kg/(s V)]: psi+ for sign > 0, else psi-."""
    return _poly(M.psi_pos if sign > 0 else M.psi_neg, _normalised(M, p))
