"""Kernels that can be debugged: under NUMBA_DISABLE_JIT=1 every kernel runs as plain
Python (records read by attribute, so a breakpoint works in one), and a closed loop run
that way is the compiled one."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

pytestmark = pytest.mark.subprocess

RUN = """
    import sys
    import numpy as np
    import pneumadrive as pn
    from pneumadrive.experiments.scenario import build_controller
    scn = pn.load_scenario(sys.argv[1])
    model, _ = pn.identify(scn.bench)
    r = pn.simulate(scn.bench, build_controller(scn, model), trajectory=scn.trajectory,
                    duration=1.4, substeps=scn.substeps, sample_time=scn.sample_time,
                    sensors=pn.SensorChain(seed=3))
    np.savez(sys.argv[2], **{k: r[k] for k in ("y", "v", "p_P", "p_N", "u_P", "u_N", "mode")},
             events=np.array([e.t for e in r.events]))
    import numba
    print(type(numba.njit(lambda x: x)).__name__)
"""


def _run(tmp_path, name, scenario, plain):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_DISABLE_JIT"}
    if plain:
        env["NUMBA_DISABLE_JIT"] = "1"
    out = tmp_path / f"{name}.npz"
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(RUN), scenario, str(out)],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip(), np.load(out)


@pytest.mark.slow
@pytest.mark.parametrize("scenario", ["paper-fig10", "robust-switching"])
def test_a_closed_loop_in_plain_python_is_the_compiled_one(tmp_path, scenario):
    """1.4 s of the scenario through the bench chain (the first move starts at 1 s): the
    same commands, pressures and positions, to round-off (Python's math library and
    LLVM's may differ in the last bit), and the same friction events."""
    kind, plain = _run(tmp_path, "plain", scenario, True)
    assert kind == "function"          # numba compiled nothing: plain Python ran
    _, compiled = _run(tmp_path, "compiled", scenario, False)
    for name in ("y", "v", "p_P", "p_N", "u_P", "u_N"):
        np.testing.assert_allclose(plain[name], compiled[name], rtol=1e-9, atol=1e-12,
                                   err_msg=name)
    np.testing.assert_array_equal(plain["mode"], compiled["mode"])
    np.testing.assert_allclose(plain["events"], compiled["events"], rtol=0, atol=1e-9)
