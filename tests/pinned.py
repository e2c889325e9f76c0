"""Metrics of every shipped scenario, with ideal sensors and with the bench's chain,
as pinned before the declared-layout refactor (issue 8).

A run is bitwise the same only on the same software and processor: the libm that numba
links (glibc picks its exp, log and pow by the CPU's features) and LLVM's code generation
move the last bits, and stick-slip amplifies them into other slip times over 40 s (on a
second machine, paper-fig9 with the bench chain slips 30 times instead of 36). So each
pinned run set records the environment it was made in (:func:`environment`), and the
tests compare bitwise there; elsewhere they compare what round-off cannot move:

- every run's first 3.5 s (the first move and the start of its static phase, before any
  slip) at checkpoints, to 1e-7;
- the whole metrics of the runs without stick-slip, to 1e-6.

Run ``python tests/pinned.py`` to add this environment's run set (``--again`` to replace
every set: only when a change of the model is intended, and say so in the commit).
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


CHECK_TIMES = tuple(0.25 * k for k in range(1, 15))  # [s], up to 3.5 s
CHECK_SIGNALS = ("y", "p_P", "p_N", "u_P")


def environment() -> dict:
    """What decides a run's last bits: the compiler, NumPy, the processor, the C library."""
    import platform

    import llvmlite
    import llvmlite.binding as llvm
    import numba

    features = set(llvm.get_host_cpu_features().flatten().split(","))
    return {"numba": numba.__version__, "llvmlite": llvmlite.__version__,
            "numpy": np.__version__, "machine": platform.machine(),
            "cpu": llvm.get_host_cpu_name(),
            "cpu_features": sorted(f[1:] for f in features if f.startswith("+") and
                                   f[1:] in ("fma", "avx", "avx2", "avx512f", "sse4.2")),
            "libc": "-".join(platform.libc_ver())}


def checkpoints(result) -> dict:
    idx = [int(round(t / result.sample_time)) for t in CHECK_TIMES]
    return {name: [float(result[name][i]) for i in idx] for name in CHECK_SIGNALS}


def current_metrics(name: str, sensors: str) -> dict:
    import pneumadrive as pn
    from pneumadrive.sensing.sensors import SensorChain

    scn = pn.load_scenario(name)
    if sensors == "ideal":
        scn = scn.with_sensors(SensorChain.ideal_sensors())
    exp = pn.run_scenario(scn)
    return {"metrics": plain(exp.metrics), "digest": digest(exp.result),
            "checkpoints": checkpoints(exp.result)}


SIGNALS = ("y", "v", "p_P", "p_N", "u_P", "u_N", "y_meas", "a_meas", "ctrl_mode")


def digest(result) -> str:
    """SHA-256 of the main signals' bytes: equal only if the run is bitwise the same."""
    import hashlib

    h = hashlib.sha256()
    for name in SIGNALS:
        h.update(np.ascontiguousarray(result[name], dtype=np.float64).tobytes())
    return h.hexdigest()


def main() -> None:
    import sys

    from pneumadrive.experiments.scenario import builtin_scenarios

    pins = json.loads(PINNED.read_text(encoding="utf-8")) if PINNED.exists() else {}
    runs = {f"{name}/{sensors}": current_metrics(name, sensors)
            for name in builtin_scenarios() for sensors in ("ideal", "bench")}
    here = environment()
    sets = [] if "--again" in sys.argv else [
        e for e in pins.get("environments", []) if e["environment"] != here]
    sets.append({"environment": here,
                 "runs": {k: {"metrics": v["metrics"], "digest": v["digest"]}
                          for k, v in runs.items()}})
    if "--again" in sys.argv or "checkpoints" not in pins:
        pins["checkpoints"] = {k: v["checkpoints"] for k, v in runs.items()}
    pins["environments"] = sets
    PINNED.write_text(json.dumps(pins, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {len(runs)} runs for this environment to {PINNED} ({len(sets)} run sets)")


if __name__ == "__main__":
    main()
