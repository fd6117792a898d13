"""Campaign benchmarks: the paper's §3 campaigns against their wall-time budgets (issue 8).

- ``grain_on_plate_precipitation_campaign``: ``pfdem sweep
  campaigns/grain_on_plate_precipitation.toml --workers 2`` (8 cases, 30 days each, the five
  §3 figures included) against 30 min;
- ``grain_on_plate_regime_map``: ``pfdem sweep campaigns/grain_on_plate_regimes.toml --workers
  2`` (48 cases, figures included) against 2 h.

Each runs the whole campaign from scratch with 2 worker processes into a temporary folder
(removed afterwards) and reports its wall time over the budget as the ratio (target ≤ 1) and
the load average before and after (the machine is often shared). Not in the default ``pfdem
bench``; run them with ``--only``. ``quick=True`` (``pfdem bench --only NAME --quick``) checks
the plumbing in seconds on a tiny version of the same campaign: the first two values of its
first axis and the first of the others, 0.1 day, no campaign figures, and no target.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = [
    "CAMPAIGN_BUDGETS_S",
    "campaign_benchmark",
    "precipitation_campaign_benchmark",
    "regime_map_benchmark",
]

CAMPAIGN_BUDGETS_S = {
    "grain_on_plate_precipitation": 30 * 60.0,
    "grain_on_plate_regimes": 2 * 3600.0,
}
"""Wall-time budget [s] of each campaign with 2 workers on 2 cores (issue 8, "Speed")."""

WORKERS = 2
QUICK_OVERRIDES = ("run.end_time_s=8640", "output.snapshot_interval_s=8640")
"""The tiny campaign of quick mode: one coupling interval (0.1 day) per case."""


def _campaign_file(name: str) -> Path:
    return Path(__file__).resolve().parents[3] / "campaigns" / f"{name}.toml"


def _tiny(spec: Any) -> Any:
    """The campaign cut to the first two values of its first axis and the first of the others,
    one coupling interval long."""
    items = enumerate(spec.axes.items())
    axes = {key: values[:2] if i == 0 else values[:1] for i, (key, values) in items}
    return dataclasses.replace(spec, axes=axes).with_overrides(QUICK_OVERRIDES)


def campaign_benchmark(name: str, quick: bool = False) -> dict[str, Any]:
    """Wall time of ``pfdem sweep campaigns/<name>.toml --workers 2`` against its budget.

    Parameters
    ----------
    name : a key of :data:`CAMPAIGN_BUDGETS_S`
    quick : run the tiny version (module doc); ``passed`` is then None
    """
    from pfdem.campaigns import load_campaign, run_campaign
    from pfdem.campaigns.executors import ProcessPoolExecutor

    budget = CAMPAIGN_BUDGETS_S[name]
    spec = load_campaign(_campaign_file(name))
    if quick:
        spec = _tiny(spec)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        executor = ProcessPoolExecutor(WORKERS)
        try:
            result = run_campaign(
                spec, Path(tmp) / name, executor, progress=False, figures=not quick
            )
        finally:
            executor.close()
        wall = time.perf_counter() - t0
    completed = result.count("completed")
    within = wall <= budget
    return {
        "value": wall,
        "unit": "s wall" + (" (quick: tiny campaign)" if quick else " (figures included)"),
        "baseline": budget,
        "baseline_is": f"the {budget / 60:g} min budget of campaigns/{name}.toml on 2 cores",
        "ratio": wall / budget,
        "target": None if quick else 1.0,
        "passed": None if quick else bool(within and result.ok),
        "config": f"campaigns/{name}.toml" + (" (quick)" if quick else ""),
        "workers": WORKERS,
        "cases": len(result.records),
        "cases_completed": completed,
        "all_cases_completed": result.ok,
        "wall_time_s": wall,
        "budget_s": budget,
        "ratio_to_budget": wall / budget,
        "within_budget": within,
        "load_average_before": [round(v, 2) for v in load_before],
        "load_average_after": [round(v, 2) for v in os.getloadavg()],
        "quick": quick,
    }


def precipitation_campaign_benchmark(quick: bool = False) -> dict[str, Any]:
    """``campaigns/grain_on_plate_precipitation.toml`` (8 cases, 30 days) against 30 min."""
    return campaign_benchmark("grain_on_plate_precipitation", quick)


def regime_map_benchmark(quick: bool = False) -> dict[str, Any]:
    """``campaigns/grain_on_plate_regimes.toml`` (48 cases, 30 days) against 2 h."""
    return campaign_benchmark("grain_on_plate_regimes", quick)
