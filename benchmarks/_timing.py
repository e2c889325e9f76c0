"""Shared timing helper of the benchmarks."""

import statistics
import time


def median_time(fn, runs: int) -> float:
    """Median wall time [s] of ``runs`` calls of fn()."""
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)
