"""The spools' hysteresis (valve.hysteresis): a play between the command and the spool."""

import numpy as np
import pytest

import pneumadrive as pn
from pneumadrive.errors import ParameterError


def _spool(bench, levels, hold=0.2, ts=1e-3):
    """x_P at the end of each command level held ``hold`` s (open loop, u_N = 0)."""
    per = int(round(hold / ts))
    cmds = np.zeros((per * len(levels), 2))
    for i, u in enumerate(levels):
        cmds[i * per:(i + 1) * per, 0] = u
    res = pn.simulate(bench, cmds, sample_time=ts)
    return np.array([res["x_P"][(i + 1) * per] for i in range(len(levels))])


def test_the_play_passes_a_command_only_beyond_half_its_width():
    bench = pn.default_bench().replace(**{"valve.hysteresis": "1 V"})
    # from 0: +0.4 V stays inside the play; 2 V drags it to 1.5 V; back to 1.8 V, inside
    # again (it stays at 1.5); down to -1 V drags it to -0.5 V
    x = _spool(bench, [0.4, 2.0, 1.8, -1.0])
    np.testing.assert_allclose(x, [0.0, 1.5, 1.5, -0.5], atol=1e-6)
    # the spool follows its input with the valve's static gain 1 (Eq. 1): without the
    # play it follows the command itself
    np.testing.assert_allclose(_spool(pn.default_bench(), [0.4, 2.0, 1.8, -1.0]),
                               [0.4, 2.0, 1.8, -1.0], atol=1e-6)


def test_the_recorded_command_is_the_command_not_the_play():
    bench = pn.default_bench().replace(**{"valve.hysteresis": "1 V"})
    res = pn.simulate(bench, np.tile([0.4, 0.0], (200, 1)))
    assert np.all(res["u_P"] == 0.4) and np.all(np.abs(res["x_P"]) < 1e-12)


def test_a_hysteresis_as_wide_as_the_command_range_is_refused():
    with pytest.raises(ParameterError, match=r"valve.hysteresis = 10 V: must be below "
                                             r"valve.command_limit = 10 V"):
        pn.default_bench().replace(**{"valve.hysteresis": "10 V"})
