# SPDX-License-Identifier: MIT
"""Timing helpers of the benchmarks: best-of-N, and best-of-N with the cases interleaved (the machine is shared
and noisy: interleaving exposes every case to the same background load, best-of removes most of it)."""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping


def best_of(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time of `repeat` calls, in seconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def rounds(cases: Mapping[str, Callable[[], object]], repeat: int,
           clock: Callable[[], float] = time.perf_counter) -> dict[str, list[float]]:
    """Times of each case in each of `repeat` rounds, each round running every case once in turn (by `clock`:
    time.perf_counter for wall time, time.process_time for the CPU time of the process)."""
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(repeat):
        for name, fn in cases.items():
            t0 = clock()
            fn()
            times[name].append(clock() - t0)
    return times


def interleaved(cases: Mapping[str, Callable[[], object]], repeat: int) -> dict[str, float]:
    """Best wall time of each case over `repeat` rounds, each round running every case once in turn."""
    return {k: min(v) for k, v in rounds(cases, repeat).items()}
