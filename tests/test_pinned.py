"""Every shipped scenario gives the metrics pinned before the declared-layout change
(tests/pinned.py wrote them with the code of that time), bitwise."""

import json

import pytest

from pinned import PINNED, current_metrics

PINS = json.loads(PINNED.read_text(encoding="utf-8"))


@pytest.mark.parametrize("key", sorted(PINS))
def test_scenario_metrics_are_the_pinned_ones(key):
    name, sensors = key.split("/")
    now = current_metrics(name, sensors)
    assert now["metrics"] == PINS[key]["metrics"]
    assert now["digest"] == PINS[key]["digest"]
