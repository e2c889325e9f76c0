"""Metrics of every shipped scenario, with ideal sensors and with the bench's chain,
as pinned before the declared-layout refactor (issue 8).

Run ``python tests/pinned.py`` to write tests/data/pinned_metrics.json again: only when a
change of the model is intended, and say so in the commit.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

PINNED = Path(__file__).parent / "data" / "pinned_metrics.json"


def plain(value):
    """A metrics value as JSON data (floats kept exactly: json writes repr)."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value)
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return int(value)
    return value


def current_metrics(name: str, sensors: str) -> dict:
    import pneumadrive as pn
    from pneumadrive.sensing.sensors import SensorChain

    scn = pn.load_scenario(name)
    if sensors == "ideal":
        scn = scn.with_sensors(SensorChain.ideal_sensors())
    exp = pn.run_scenario(scn)
    return {"metrics": plain(exp.metrics), "digest": digest(exp.result)}


SIGNALS = ("y", "v", "p_P", "p_N", "u_P", "u_N", "y_meas", "a_meas", "ctrl_mode")


def digest(result) -> str:
    """SHA-256 of the main signals' bytes: equal only if the run is bitwise the same."""
    import hashlib

    h = hashlib.sha256()
    for name in SIGNALS:
        h.update(np.ascontiguousarray(result[name], dtype=np.float64).tobytes())
    return h.hexdigest()


def main() -> None:
    from pneumadrive.scenario import builtin_scenarios

    pins = {f"{name}/{sensors}": current_metrics(name, sensors)
            for name in builtin_scenarios() for sensors in ("ideal", "bench")}
    PINNED.write_text(json.dumps(pins, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {len(pins)} runs to {PINNED}")


if __name__ == "__main__":
    main()
