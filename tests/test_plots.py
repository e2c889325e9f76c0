"""Figures draw long lines through their envelope: every bucket's lowest and highest
sample, so a one-sample spike still shows."""

import numpy as np

from pneumadrive.results.plots import _thin


def test_a_long_line_keeps_its_envelope_and_its_spikes():
    t = np.arange(40_001) * 1e-3
    y = np.sin(t)
    y[12_345] = 5.0   # a one-sample spike
    y[30_001] = -7.0
    tt, yy = _thin(t, y, points=1000)
    assert yy.size <= 2 * 1000 + 40 and np.all(np.diff(tt) >= 0)
    assert yy.max() == 5.0 and yy.min() == -7.0
    assert tt[np.argmax(yy)] == t[12_345]
    # every bucket's extremes are there
    size = -(-y.size // 1000)
    for k in (0, 17, 500, y.size // size - 1):
        block = y[k * size:(k + 1) * size]
        assert block.max() in yy and block.min() in yy


def test_a_short_line_is_drawn_as_it_is():
    t = np.arange(100.0)
    y = np.cos(t)
    tt, yy = _thin(t, y)
    assert tt is t and yy is y
