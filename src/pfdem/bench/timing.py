"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def best_time(fn: Callable[[], object], repeat: int = 5, number: int = 1) -> float:
    """Best wall time of ``number`` calls over ``repeat`` trials, per call [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def copy_bandwidth_bytes_per_s(n_bytes: int = 64 * 2**20) -> float:
    """Copy bandwidth (read + write bytes per second) of an array of ``n_bytes``.

    Measure it on arrays of the benchmark's own size: an array that fits in cache copies
    several times faster than the 64 MiB default, and a floor from the latter would be
    unreachable for a small grid.
    """
    src = np.ones(max(n_bytes // 8, 1))
    dst = np.empty_like(src)
    number = max(1, (64 * 2**20) // max(n_bytes, 1))  # small arrays: many copies per timing
    np.copyto(dst, src)
    t = best_time(lambda: np.copyto(dst, src), repeat=5, number=number)
    return 2.0 * src.nbytes / t
