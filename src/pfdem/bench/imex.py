"""Time to solution at equal accuracy on PFHub BM7: SBDF2 and ARS(2,2,2) against forward Euler.

All runs solve BM7a to t = 8 on the same ``nx × nx/2`` grid (the 5-point Laplacian, so the
same space error): forward Euler at its stability step Δt ≈ 0.2Δx²/κ
(:func:`pfdem.verification.pfhub_bm7.l2_error`, the whole loop one compiled function), the
target scheme SBDF2 at the step of its accuracy target, one cell of interface advance per
step (:func:`pfdem.verification.pfhub_bm7.l2_error_sbdf2`: one Helmholtz solve per step),
and, beside it, SBDF2 at half a cell per step (whose error is below the explicit one) and
``imex_rk2`` at its own step (:func:`pfdem.verification.pfhub_bm7.l2_error_imex`: two
solves per step). "Equal accuracy": the SBDF2 L2 error within
:data:`EQUAL_ERROR_TOLERANCE` of the explicit one (checked, reported as ``error_ratio``).
The runs are timed alternately, best of the rounds (at least 3, and more on small grids
until :data:`MIN_BASELINE_SECONDS` of explicit time is spent; quick mode: one); each ratio
is explicit time / scheme time (py-pde's explicit Euler runs as fast as pfdem's, issue 11).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

from pfdem.verification.pfhub_bm7 import (
    INTERFACE_CELLS_PER_STEP,
    SBDF2_CELLS_PER_STEP,
    l2_error,
    l2_error_imex,
    l2_error_sbdf2,
)

SPEEDUP_TARGET = 3.0
"""Smallest explicit / SBDF2 time to solution at equal accuracy, on every grid (issue 11)."""

EQUAL_ERROR_TOLERANCE = 0.05
"""SBDF2 L2 error / explicit L2 error allowed for "equal accuracy" (≤ 1.05)."""

STRICT_CELLS_PER_STEP = 0.5
"""The finer SBDF2 step reported beside the target, whose error is below the explicit one."""

MIN_BASELINE_SECONDS = 1.0
"""Rounds go on (up to :data:`MAX_ROUNDS`) until the explicit runs took this long in all."""

MAX_ROUNDS = 20


def _timed(fn: Callable[[], Any]) -> tuple[float, Any]:
    start = time.perf_counter()
    result = fn()
    return time.perf_counter() - start, result


def bm7_time_to_solution(
    nx: int, repeat: int, min_baseline_s: float = MIN_BASELINE_SECONDS
) -> dict[str, Any]:
    """Best times (alternating rounds: at least ``repeat``, and until the explicit runs took
    ``min_baseline_s`` in all, at most :data:`MAX_ROUNDS`), errors and steps of each run."""
    runs: dict[str, Callable[[], Any]] = {
        "explicit": lambda: (l2_error(nx), 0),
        "sbdf2": lambda: l2_error_sbdf2(nx),
        "strict_sbdf2": lambda: l2_error_sbdf2(nx, STRICT_CELLS_PER_STEP),
        "imex_rk2": lambda: l2_error_imex(nx),
    }
    l2_error_sbdf2(64)  # compile the kernels outside the timings (nx = 32 is unresolved)
    l2_error_imex(64)
    l2_error(32, end_time=0.1)
    times: dict[str, list[float]] = {name: [] for name in runs}
    results: dict[str, tuple[float, int]] = {}
    while len(times["explicit"]) < MAX_ROUNDS and (
        len(times["explicit"]) < repeat or sum(times["explicit"]) < min_baseline_s
    ):
        for name, run in runs.items():
            elapsed, results[name] = _timed(run)
            times[name].append(elapsed)
    best = {name: min(values) for name, values in times.items()}
    explicit_l2 = results["explicit"][0]
    row: dict[str, Any] = {
        "nx": nx,
        "rounds": len(times["explicit"]),
        "explicit_s": best["explicit"],
        "explicit_l2": explicit_l2,
    }
    for name in ("sbdf2", "strict_sbdf2", "imex_rk2"):
        row[f"{name}_s"] = best[name]
        row[f"{name}_l2"], row[f"{name}_steps"] = results[name]
        row[f"{name}_speedup"] = best["explicit"] / best[name]
        row[f"{name}_error_ratio"] = results[name][0] / explicit_l2
    row["speedup"] = row["sbdf2_speedup"]
    row["error_ratio"] = row["sbdf2_error_ratio"]
    return row


def imex_bm7_benchmark(quick: bool = False) -> dict[str, Any]:
    """BM7 time to solution, explicit / SBDF2 at equal L2 error (target ≥ 3× on every grid).

    Parameters
    ----------
    quick : nx = 96, 192, one round (no target); else nx = 128, 192, 384, ≥ 3 rounds

    Returns
    -------
    result : ``ratio`` the smallest speed-up over the grids (``value`` and ``baseline``
        the SBDF2 and explicit times of that grid), ``rows`` one record per grid
        (:func:`bm7_time_to_solution`), ``passed`` when every grid has equal error and a
        speed-up ≥ :data:`SPEEDUP_TARGET`
    """
    resolutions, repeat = ([96, 192], 1) if quick else ([128, 192, 384], 3)
    min_baseline_s = 0.0 if quick else MIN_BASELINE_SECONDS
    rows = [bm7_time_to_solution(nx, repeat, min_baseline_s) for nx in resolutions]
    slowest = min(rows, key=lambda row: row["speedup"])
    equal = all(row["error_ratio"] <= 1.0 + EQUAL_ERROR_TOLERANCE for row in rows)
    met = all(row["speedup"] >= SPEEDUP_TARGET for row in rows)
    return {
        "grid": f"PFHub BM7a, nx x nx/2, t = 8, nx = {resolutions}",
        "value": slowest["sbdf2_s"],
        "unit": f"s to t = 8 at nx = {slowest['nx']} (sbdf2; the grid of the smallest ratio)",
        "baseline": slowest["explicit_s"],
        "baseline_is": "forward Euler at its stability step, same grid, timed alternately",
        "ratio": slowest["speedup"],
        "target": None if quick else SPEEDUP_TARGET,
        "target_is_minimum": True,
        "passed": None if quick else bool(equal and met),
        "equal_error_tolerance": EQUAL_ERROR_TOLERANCE,
        "interface_cells_per_step": {
            "sbdf2": SBDF2_CELLS_PER_STEP,
            "strict_sbdf2": STRICT_CELLS_PER_STEP,
            "imex_rk2": INTERFACE_CELLS_PER_STEP,
        },
        "rows": rows,
        "load_average_1min": os.getloadavg()[0],
    }
