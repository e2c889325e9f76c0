"""Every shipped scenario gives the runs pinned before the declared-layout change
(tests/pinned.py wrote them with the code of that time): bitwise in an environment that
pinned them, and elsewhere in what round-off cannot move (see tests/pinned.py)."""

import json
import math

import pytest

from pinned import PINNED, current_metrics, environment

PINS = json.loads(PINNED.read_text(encoding="utf-8"))
HERE = environment()
SAME = [s["runs"] for s in PINS["environments"] if s["environment"] == HERE]
# the run set of the first environment pinned: the reference for the tolerant checks
FIRST = PINS["environments"][0]["runs"]


def close(a, b, rtol, atol, path="metrics"):
    """a and b equal in structure, their floats within rtol (relative) + atol."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            close(a[k], b[k], rtol, atol, f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), f"{path}: {len(a)} items, pinned {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            close(x, y, rtol, atol, f"{path}[{i}]")
    elif isinstance(a, float) and isinstance(b, float):
        assert math.isclose(a, b, rel_tol=rtol, abs_tol=atol), f"{path}: {a!r}, pinned {b!r}"
    else:
        assert a == b, f"{path}: {a!r}, pinned {b!r}"


@pytest.fixture(scope="module")
def runs():
    cache = {}

    def get(key):
        if key not in cache:
            cache[key] = current_metrics(*key.split("/"))
        return cache[key]
    return get


@pytest.mark.parametrize("key", sorted(FIRST))
def test_scenario_runs_are_the_pinned_ones(key, runs):
    now = runs(key)
    # the first 3.5 s, in any environment: the first move and its stop, before any slip
    close(now["checkpoints"], PINS["checkpoints"][key], 1e-7, 1e-12, "checkpoints")
    if SAME:
        assert now["metrics"] == SAME[0][key]["metrics"]
        assert now["digest"] == SAME[0][key]["digest"]
    elif not FIRST[key]["metrics"]["slip_events"]:
        # no stick-slip: the run is a smooth function of round-off
        close(now["metrics"], FIRST[key]["metrics"], 1e-6, 1e-9)


def test_the_tolerant_checks_can_fail(runs):
    """The cross-environment checks see a model change of one part in a million."""
    now = runs("paper-fig10/ideal")
    moved = {k: [v * (1 + 2e-6) for v in vals] for k, vals in now["checkpoints"].items()}
    with pytest.raises(AssertionError):
        close(moved, PINS["checkpoints"]["paper-fig10/ideal"], 1e-7, 1e-12, "checkpoints")
    with pytest.raises(AssertionError):
        close({**now["metrics"], "max_dynamic_error_m": now["metrics"]["max_dynamic_error_m"]
               * (1 + 2e-6)}, FIRST["paper-fig10/ideal"]["metrics"], 1e-6, 1e-9)
