"""A position law written in one file outside the package: registered, compiled into
the loop (its own cached module), equal on both paths, and under the supervisor."""

import importlib
import sys
import textwrap

import pytest

import numpy as np

import pneumadrive as pn
from pneumadrive import plugins as pn_plugins

LAW = '''
"""A proportional position law with velocity feedforward: u = -k e_y + k_fv v_d."""
from dataclasses import dataclass

from pneumadrive.jit.dispatcher import kernel
from pneumadrive.control.laws import LawGains, PositionLaw, law_plugin
from pneumadrive.params import _q


@dataclass(frozen=True)
class PGains(LawGains):
    k: float = _q("V/m", 0.0, 1e6, lo_open=True, default=400.0)
    k_fv: float = _q("V s/m", 0.0, 1e3, default=12.0)


@kernel
def p_command(M, G, L, y, v, a, p_p, p_n, y_d, v_d, a_d, j_d):
    return -G.k * (y - y_d) + G.k_fv * v_d


class PLaw(PositionLaw):
    plugin = law_plugin("NAME", __name__, "p_command", PGains)
'''


@pytest.mark.slow
def test_a_law_in_one_file_runs_compiled_and_supervised(tmp_path, bench, monkeypatch):
    (tmp_path / "my_p_law.py").write_text(textwrap.dedent(LAW).replace("NAME", "my-p"))
    monkeypatch.syspath_prepend(str(tmp_path))
    mod = importlib.import_module("my_p_law")
    try:
        model, _ = pn.identify(bench)
        traj = pn.load_scenario("paper-fig10").trajectory
        law = mod.PLaw(bench, model, k=500.0)
        compiled = pn.simulate(bench, law, trajectory=traj, duration=6.0)
        generic = pn.simulate(bench, law, trajectory=traj, duration=6.0, compiled=False)
        assert compiled.info["plug-ins"]["law"] == "my-p"
        for name in ("y", "p_P", "u_P"):
            np.testing.assert_array_equal(compiled[name], generic[name])
        # a P law tracks poorly, but it does move the carriage to the target
        assert abs(compiled["y"][-1] - compiled["y_d"][-1]) < 0.03 < 0.125
        held = pn.simulate(bench, pn.SwitchingSupervisor(law, eps1=3e-3), trajectory=traj,
                           duration=6.0)
        assert held.info["plug-ins"]["supervisor"] == "paper"
        assert np.any(held["ctrl_mode"] == 1)  # it switched to pressure regulation
    finally:
        sys.modules.pop("my_p_law", None)
        pn_plugins.unregister("law", "my-p")
