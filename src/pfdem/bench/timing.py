"""Timing helpers shared by the benchmarks."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numba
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


@numba.njit(cache=True)
def _copies(src: np.ndarray, dst: np.ndarray, number: int) -> float:
    """``number`` copies of ``src`` into ``dst`` in one compiled loop; reads one element of
    each copy (so that no copy is optimised away) and returns their sum."""
    total = 0.0
    for k in range(number):
        dst[:] = src
        total += dst[k % dst.size]
    return total


def copy_bandwidth_bytes_per_s(n_bytes: int = 64 * 2**20) -> float:
    """Copy bandwidth (read + write bytes per second) of an array of ``n_bytes``.

    Measure it on arrays of the benchmark's own size: an array that fits in cache copies
    several times faster than the 64 MiB default, and a floor from the latter would be
    unreachable for a small grid. The faster of two ways: ``np.copyto`` (libc's memcpy; from
    Python, each call's ~1 µs is most of a cache-sized copy's time: 36 KiB arrays read
    5.8 GB/s that way) and the copies in one compiled loop (no per-call cost, but numba's
    slice copy is slower than memcpy on large arrays: 45 against 63 GB/s at 7 MiB).
    """
    src = np.ones(max(n_bytes // 8, 1))
    dst = np.empty_like(src)
    number = max(1, (64 * 2**20) // max(n_bytes, 1))  # small arrays: many copies per timing
    np.copyto(dst, src)
    _copies(src, dst, 1)
    from_python = best_time(lambda: np.copyto(dst, src), repeat=5, number=number)
    compiled = best_time(lambda: _copies(src, dst, number), repeat=5) / number
    return 2.0 * src.nbytes / min(from_python, compiled)


def _polynomial_py(x: np.ndarray, out: np.ndarray, sweeps: int) -> None:
    for _ in range(sweeps):
        for n in range(x.size):
            v = x[n]
            p = 0.5 * v + 0.25
            p = p * v + 0.125
            p = p * v + 0.0625
            p = p * v + 0.03125
            p = p * v + 0.015625
            p = p * v + 0.0078125
            p = p * v + 0.00390625
            p = p * v + 0.001953125
            out[n] += p


_polynomial = numba.njit(cache=True)(_polynomial_py)

POLYNOMIAL_FLOPS = 17
"""Floating-point operations per element and sweep of the flop-rate loop (8 multiplies,
8 adds of Horner's rule, 1 add into the output)."""


def _polynomial_threads_py(x: np.ndarray, out: np.ndarray, sweeps: int) -> None:
    """:func:`_polynomial_py` on each row of ``x`` in its own thread (rows of L1 size)."""
    for row in numba.prange(x.shape[0]):
        _polynomial(x[row], out[row], sweeps)


_polynomial_threads = numba.njit(cache=True, parallel=True)(_polynomial_threads_py)


def flop_rate_per_s(elements: int = 2048, sweeps: int = 2000, threads: int = 1) -> float:
    """The rate of dependent multiply-add work on data in L1 cache of ``threads`` cores
    [flop/s].

    A degree-8 polynomial by Horner's rule per element of a 16 KiB array per thread (the loop
    vectorises across elements, separate multiplies and adds as in the Allen-Cahn kernels:
    no fast-math contraction), best of 5: the arithmetic ceiling a compute-bound kernel of
    this code meets, against which a kernel's flops per cell are compared. With
    ``threads`` > 1 the threads run the same loop on their own arrays at once (numba's
    ``prange``, ``threads`` of numba's threads), so a core that gives less than the first
    (another process's load, a host's slower second vCPU) lowers the rate measured.
    """
    if threads <= 1:
        x = np.linspace(0.1, 0.9, elements)
        out = np.zeros(elements)
        _polynomial(x, out, 1)
        t = best_time(lambda: _polynomial(x, out, sweeps), repeat=5)
        return POLYNOMIAL_FLOPS * elements * sweeps / t
    xs = np.tile(np.linspace(0.1, 0.9, elements), (threads, 1))
    outs = np.zeros_like(xs)
    previous = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        _polynomial_threads(xs, outs, 1)
        t = best_time(lambda: _polynomial_threads(xs, outs, sweeps), repeat=5)
    finally:
        numba.set_num_threads(previous)
    return POLYNOMIAL_FLOPS * xs.size * sweeps / t


def roofline(bytes_moved: float, flops: float, flop_rate: float | None = None) -> dict[str, Any]:
    """The floor of a step that moves ``bytes_moved`` and does ``flops``: the memory floor
    at the same-size copy rate, the arithmetic floor at ``flop_rate`` (one core's, measured
    now, when None) and the larger of the two [s]."""
    bandwidth = copy_bandwidth_bytes_per_s(max(int(bytes_moved) // 2, 8))
    rate = flop_rate_per_s() if flop_rate is None else flop_rate
    memory, arithmetic = bytes_moved / bandwidth, flops / rate
    return {
        "bytes_per_step": bytes_moved,
        "flops_per_step": flops,
        "copy_bandwidth_GB_per_s": bandwidth / 1e9,
        "flop_rate_GFLOP_per_s": rate / 1e9,
        "memory_floor_s": memory,
        "arithmetic_floor_s": arithmetic,
        "floor_step_s": max(memory, arithmetic),
        "bound_by": "arithmetic" if arithmetic > memory else "memory",
    }
