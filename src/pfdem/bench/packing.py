"""Benchmark of the packing scenario: cost of one coupling iteration vs the number of grains.

Packings of 10, 50 and 200 generated grains of the same size (``examples/packing.toml``: R̄ =
50 µm, Δx = R̄/16), the domain growing with the count. One coupling iteration is one PF-DEM
exchange (polygons, DEM equilibrium, remap, zones and maps: timed on the second coupling,
the first only seats the grains), the first phase-field step after it (which refactorises the
implicit solute matrix for the new κ_c map: scipy's SuperLU with the default ``lu`` solver),
and the other phase-field steps of one coupling interval (the mean of timed steps × their
number at that step size). A first 10-grain iteration, not reported, compiles the kernels.
Reported: the three parts, their sum, the fitted growth exponent of the sum vs the grain
count (target <= 1.2, issue 9), the bytes of the phase fields and the process's peak
resident memory at the largest count (target: fits in 4 GiB).

Run: ``pfdem bench --only packing_iteration`` (a few minutes), or ``quick=True``
(10, 20, 40 grains).
"""

from __future__ import annotations

import math
import resource
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["packing_benchmark", "packing_iteration"]

MAX_GROWTH_EXPONENT = 1.2
MEMORY_LIMIT_BYTES = 4 * 2**30
EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "packing.toml"


def packing_iteration(
    n_grains: int, n_steps: int, overrides: Sequence[str] = ()
) -> dict[str, float]:
    """One coupling iteration of ``examples/packing.toml`` at ``n_grains`` (module doc), with
    config ``overrides`` (e.g. ``["packing.cell_size_m=1.5625e-6"]`` for a finer grid)."""
    from pfdem.config import load_config
    from pfdem.scenarios.packing.scenario import Packing

    config = load_config(
        EXAMPLE,
        [f"packing.n_grains={n_grains}", "output.figures=false", "output.progress=false",
         *overrides],
    )  # fmt: skip
    scenario = Packing(config)
    scenario.couple()
    t0 = time.perf_counter()
    scenario.couple()
    couple_s = time.perf_counter() - t0
    model = scenario.model
    dt = model.suggest_dt()
    t0 = time.perf_counter()
    model.step(dt)  # refactorises the solute matrix for the new κ_c map
    first_step_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(n_steps):
        model.step(dt)
    step_s = (time.perf_counter() - t0) / n_steps
    interval = scenario.scaling.time_to_internal(scenario.s.coupling_interval_s)
    steps_per_interval = math.ceil(interval / dt)
    return {
        "cells": float(np.prod(scenario.grid.shape)),
        "coupling_s": couple_s,
        "first_step_s": first_step_s,
        "step_s": step_s,
        "steps_per_interval": float(steps_per_interval),
        "iteration_s": couple_s + first_step_s + (steps_per_interval - 1) * step_s,
        "phase_field_bytes": float(model.eta.nbytes + model.c.nbytes),
        "dem_iterations": float(scenario.dem_iterations),
    }


def packing_benchmark(quick: bool = False) -> dict[str, Any]:
    """Seconds per coupling iteration at 10, 50, 200 grains (10, 20, 40 when ``quick``)."""
    counts = [10, 20, 40] if quick else [10, 50, 200]
    packing_iteration(counts[0], 1)  # warm-up: JIT compilation of the kernels is not an iteration
    rows = [packing_iteration(n, 5 if quick else 10) for n in counts]
    cost = [r["iteration_s"] for r in rows]
    slope = float(np.polyfit(np.log(counts), np.log(cost), 1)[0])
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # kB on Linux
    return {
        "benchmark": "packing_iteration",
        "n_grains": counts,
        "cells": [int(r["cells"]) for r in rows],
        "coupling_s": [round(r["coupling_s"], 4) for r in rows],
        "dem_iterations": [int(r["dem_iterations"]) for r in rows],
        "first_step_s": [round(r["first_step_s"], 4) for r in rows],
        "step_ms": [round(1e3 * r["step_s"], 3) for r in rows],
        "steps_per_interval": [int(r["steps_per_interval"]) for r in rows],
        "iteration_s": [round(c, 4) for c in cost],
        "growth_exponent": round(slope, 3),
        "max_growth_exponent": MAX_GROWTH_EXPONENT,
        "phase_field_bytes_at_largest": int(rows[-1]["phase_field_bytes"]),
        "peak_resident_bytes": int(peak),
        "memory_limit_bytes": MEMORY_LIMIT_BYTES,
        "passed": None
        if quick
        else bool(slope <= MAX_GROWTH_EXPONENT and peak <= MEMORY_LIMIT_BYTES),
        "quick": quick,
    }
