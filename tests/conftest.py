import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

import pneumadrive as pn  # noqa: E402


@pytest.fixture(scope="session")
def bench():
    return pn.default_bench()


def balanced_pressures(bench, p_p=4.5e5):
    """(p_P, p_N) with F_a = 0: the carriage starts stuck with zero friction force."""
    c = bench.cylinder
    return p_p, (p_p * c.area_p - bench.external_force) / c.area_n


def pytest_collection_modifyitems(config, items):
    """A test that starts processes or fuzzes is in the slow tier too (CONTRIBUTING.md):
    ``-m "not slow"`` is the quick tier, in one process."""
    slow = pytest.mark.slow
    for item in items:
        if item.get_closest_marker("subprocess") or item.get_closest_marker("fuzz"):
            item.add_marker(slow)
