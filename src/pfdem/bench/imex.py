"""Time to solution at equal accuracy on PFHub BM7: the IMEX scheme against forward Euler.

Both codes solve BM7a to t = 8 on the same ``nx × nx/2`` grid (the 5-point Laplacian, so the
same space error): forward Euler at its stability step Δt ≈ 0.2Δx²/κ
(:func:`pfdem.verification.pfhub_bm7.l2_error`), and the second-order IMEX scheme at the step
of its accuracy target, half a cell of interface advance per step
(:func:`pfdem.verification.pfhub_bm7.l2_error_imex`). "Equal accuracy": the IMEX L2
error within :data:`EQUAL_ERROR_TOLERANCE` of the explicit one (checked, reported as
``error_ratio``); a second IMEX run at a quarter cell per step, whose error is below the
explicit one, is reported too. The two are timed alternately, best of ``repeat``; the ratio
is explicit time / IMEX time (py-pde's explicit Euler runs as fast as pfdem's, issue 11).
"""

from __future__ import annotations

import os
import time
from typing import Any

from pfdem.verification.pfhub_bm7 import INTERFACE_CELLS_PER_STEP, l2_error, l2_error_imex

SPEEDUP_TARGET = 3.0
"""Smallest explicit / IMEX time to solution at equal accuracy on the finest grid (issue 11)."""

EQUAL_ERROR_TOLERANCE = 0.05
"""IMEX L2 error / explicit L2 error allowed for "equal accuracy" (≤ 1.05)."""

STRICT_CELLS_PER_STEP = 0.25
"""The finer IMEX step reported beside the target, whose error is below the explicit one."""


def _timed(fn: Any) -> tuple[float, Any]:
    start = time.perf_counter()
    result = fn()
    return time.perf_counter() - start, result


def bm7_time_to_solution(nx: int, repeat: int) -> dict[str, Any]:
    """Best-of-``repeat`` times (alternating) and errors of both schemes at one resolution."""
    explicit_times, imex_times, strict_times = [], [], []
    explicit_error = imex_error = strict_error = 0.0
    imex_steps = strict_steps = 0
    l2_error_imex(64)  # compile the kernels outside the timings (nx = 32 is unresolved)
    l2_error(32, end_time=0.1)
    for _ in range(repeat):
        t, explicit_error = _timed(lambda: l2_error(nx))
        explicit_times.append(t)
        t, (imex_error, imex_steps) = _timed(lambda: l2_error_imex(nx))
        imex_times.append(t)
        t, (strict_error, strict_steps) = _timed(lambda: l2_error_imex(nx, STRICT_CELLS_PER_STEP))
        strict_times.append(t)
    return {
        "nx": nx,
        "explicit_s": min(explicit_times),
        "explicit_l2": explicit_error,
        "imex_s": min(imex_times),
        "imex_l2": imex_error,
        "imex_steps": imex_steps,
        "speedup": min(explicit_times) / min(imex_times),
        "error_ratio": imex_error / explicit_error,
        "strict_imex_s": min(strict_times),
        "strict_imex_l2": strict_error,
        "strict_imex_steps": strict_steps,
        "strict_speedup": min(explicit_times) / min(strict_times),
    }


def imex_bm7_benchmark(quick: bool = False) -> dict[str, Any]:
    """BM7 time to solution, explicit / IMEX at equal L2 error (target ≥ 3× on the finest grid).

    Parameters
    ----------
    quick : nx = 96, 192 once (no target); else nx = 192, 384, best of 3 alternations
    """
    resolutions, repeat = ([96, 192], 1) if quick else ([192, 384], 3)
    rows = [bm7_time_to_solution(nx, repeat) for nx in resolutions]
    finest = rows[-1]
    equal = all(row["error_ratio"] <= 1.0 + EQUAL_ERROR_TOLERANCE for row in rows)
    ratio = finest["speedup"]
    return {
        "grid": f"PFHub BM7a, nx x nx/2, t = 8, nx = {resolutions}",
        "value": finest["imex_s"],
        "unit": f"s to t = 8 at nx = {finest['nx']} (imex_rk2)",
        "baseline": finest["explicit_s"],
        "baseline_is": "forward Euler at its stability step, same grid, timed alternately",
        "ratio": ratio,
        "target": None if quick else SPEEDUP_TARGET,
        "target_is_minimum": True,
        "passed": None if quick else bool(equal and ratio >= SPEEDUP_TARGET),
        "equal_error_tolerance": EQUAL_ERROR_TOLERANCE,
        "interface_cells_per_step": INTERFACE_CELLS_PER_STEP,
        "rows": rows,
        "load_average_1min": os.getloadavg()[0],
    }
