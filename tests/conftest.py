import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import pneumadrive as pd  # noqa: E402


@pytest.fixture(scope="session")
def bench():
    return pd.default_bench()


def balanced_pressures(bench, p_p=4.5e5):
    """(p_P, p_N) with F_a = 0: the carriage starts stuck with zero friction force."""
    c = bench.cylinder
    return p_p, (p_p * c.area_p - bench.external_force) / c.area_n
