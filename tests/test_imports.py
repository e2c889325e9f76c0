"""A run loads only what it uses: no matplotlib, SciPy optimiser or scipy.linalg until asked
for; numba's BLAS still works where a kernel asks for it."""

import subprocess
import sys
import textwrap

import pytest


def _python(code: str) -> str:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], check=True,
                          capture_output=True, text=True).stdout.strip()


@pytest.mark.subprocess
def test_a_run_without_figures_imports_no_plotting_nor_optimiser():
    out = _python("""
        import sys
        import pneumadrive as pn
        scn = pn.load_scenario("paper-fig10")
        pn.rest_pressures(scn.bench)
        pn.run_scenario(scn)
        print(sorted(m for m in ("matplotlib", "scipy.optimize", "scipy.linalg", "pandas",
                                 "pneumadrive.experiments.campaign") if m in sys.modules))
    """)
    assert out == "[]"


@pytest.mark.subprocess
@pytest.mark.slow
def test_numba_blas_still_works_after_the_probe():
    out = _python("""
        import numpy as np
        import pneumadrive  # noqa: F401  (answers numba's BLAS probe)
        from numba import njit
        import numba.np.arraymath as am

        @njit
        def dot(a, b):
            return np.dot(a, b)

        a = np.arange(6.0).reshape(2, 3)
        print(am._HAVE_BLAS, dot(a, a.T).tolist())
    """)
    assert out == "True [[5.0, 14.0], [14.0, 50.0]]"
