"""Scenario benchmarks: the README's main job against its 60 s budget, and the whole of the
paper's §2 against its 20 min budget (both on this machine, in one run).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

from pfdem.bench.startup import repository_root

MAIN_JOB_BUDGET_S = 60.0
SECTION2_BUDGET_S = 20 * 60.0


def indentation_benchmark(quick: bool = False) -> dict[str, Any]:
    """Wall time of ``pfdem run examples/indentation.toml`` (figures included) vs 60 s."""
    import pfdem

    overrides = ["run.end_time_s=21600"] if quick else []
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        result = pfdem.run(
            repository_root() / "examples" / "indentation.toml",
            Path(tmp) / "run",
            overrides,
            progress=False,
        )
        wall = time.perf_counter() - t0
    return {
        "value": wall,
        "unit": "s wall (figures included)",
        "baseline": MAIN_JOB_BUDGET_S,
        "baseline_is": "the README's 60 s budget",
        "ratio": wall / MAIN_JOB_BUDGET_S,
        "target": 1.0,
        "passed": wall <= MAIN_JOB_BUDGET_S,
        "config": "examples/indentation.toml" + (" (quick: 6 h simulated)" if quick else ""),
        "wall_time_s": wall,
        "budget_s": MAIN_JOB_BUDGET_S,
        "ratio_to_budget": wall / MAIN_JOB_BUDGET_S,
        "within_budget": wall <= MAIN_JOB_BUDGET_S,
        "steps": result.summary["steps"],
        "ms_per_step": 1e3 * result.summary["wall_time_s"] / max(result.summary["steps"], 1),
        "regime": result.summary["regime"],
        "sat_film_mean": result.summary["sat_film_mean"],
    }


def section2_benchmark(quick: bool = False) -> dict[str, Any]:
    """Wall time of the whole §2 reproduction (campaigns + calibration) vs 20 min."""
    from pfdem.campaigns.section2 import reproduce_section2

    out = Path("runs") / "section2"
    before = os.times()
    report = reproduce_section2(out, workers=2)
    after = os.times()
    wall = float(report["wall_time_s"])
    # the pool's workers have exited (and been waited for) by now: their CPU time is the
    # children's; on a shared machine CPU time moves far less than wall time
    parent_cpu = (after.user - before.user) + (after.system - before.system)
    workers_cpu = (after.children_user - before.children_user) + (
        after.children_system - before.children_system
    )
    return {
        "value": wall,
        "unit": "s wall",
        "baseline": SECTION2_BUDGET_S,
        "baseline_is": "the 20 min budget of the whole of paper section 2",
        "ratio": wall / SECTION2_BUDGET_S,
        "target": 1.0,
        "passed": wall <= SECTION2_BUDGET_S,
        "output": str(out),
        "wall_time_s": wall,
        "budget_s": SECTION2_BUDGET_S,
        "ratio_to_budget": wall / SECTION2_BUDGET_S,
        "within_budget": wall <= SECTION2_BUDGET_S,
        "cpu_time_s": round(parent_cpu + workers_cpu, 2),
        "cpu_time_parent_s": round(parent_cpu, 2),
        "cpu_time_workers_s": round(workers_cpu, 2),
        "all_cases_completed": all(c["ok"] for c in report["campaigns"].values()),
        "calibration_relative_error": report["calibration"]["relative_error"],
    }
