"""Benchmark of the packing scenario end to end: 50 grains on about 1000² cells crept to 1 %
axial strain, against the 30 min budget of issue 9 (2 cores).

``examples/packing.toml`` with 50 generated grains (R̄ = 50 µm, seed 0) at Δx = 0.8 µm
(R̄/62.5: 1316 × 699 = 919 884 cells with the walls), run by :func:`pfdem.run` until
``packing.stop_axial_strain = 0.01`` (capped at 3 simulated days), snapshots once a day, no
figures. Reported: the wall time and its ratio to the budget, the strain reached, the
couplings, steps and cells, and the load average before and after (the machine is shared).
Passed when the run reaches 1 % within the budget.

Run: ``pfdem bench --only packing_creep`` (tens of minutes), or ``quick=True`` (10 grains at
Δx = R̄/16 to 0.2 % strain, seconds: checks the machinery, no target).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["CREEP_BUDGET_S", "packing_creep_benchmark"]

CREEP_BUDGET_S = 30 * 60.0
EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "packing.toml"
FULL = ["packing.n_grains=50", "packing.cell_size_m=8e-7", "packing.stop_axial_strain=0.01",
        "run.end_time_s=259200", "output.snapshot_interval_s=86400"]  # fmt: skip
QUICK = ["packing.n_grains=10", "packing.stop_axial_strain=0.002", "run.end_time_s=43200"]


def packing_creep_benchmark(quick: bool = False) -> dict[str, Any]:
    """Wall time of the 50-grain, ~1000²-cell packing crept to 1 % strain vs 30 min."""
    import pfdem
    from pfdem.io.run_folder import RunFolder

    overrides = [*(QUICK if quick else FULL), "output.figures=false", "output.vtk=false",
                 "output.progress=false"]  # fmt: skip
    target = 0.002 if quick else 0.01
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = pfdem.run(EXAMPLE, Path(tmp) / "run", overrides, progress=False)
        wall = time.perf_counter() - t0
        simulated = float(RunFolder(result.out_dir).read_series()["time_s"][-1])
    s = result.summary
    strain = float(s["final_axial_strain"])
    reached = strain >= target
    return {
        "value": wall,
        "unit": "s wall to the strain (no figures)",
        "baseline": CREEP_BUDGET_S,
        "baseline_is": "issue 9's 30 min budget for 50 grains on ~1000² cells to 1 % strain",
        "ratio": wall / CREEP_BUDGET_S,
        "target": 1.0,
        "passed": None if quick else bool(reached and wall <= CREEP_BUDGET_S),
        "quick": quick,
        "config": "examples/packing.toml " + " ".join(overrides),
        "axial_strain": strain,
        "target_strain": target,
        "strain_reached": reached,
        "stop_reason": s["stop_reason"],
        "simulated_time_s": simulated,
        "couplings": int(s["couplings"]),
        "steps": int(s["steps"]),
        "cells": int(s["phase_field_bytes"]) // (8 * int(s["order_parameters"])),
        "load_average_before": [round(v, 2) for v in load_before],
        "load_average_after": [round(v, 2) for v in os.getloadavg()],
    }
