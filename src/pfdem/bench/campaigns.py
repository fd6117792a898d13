"""Campaign benchmarks: the paper's §3 campaigns against their wall-time budgets (issue 8).

- ``grain_on_plate_precipitation_campaign``: ``pfdem sweep
  campaigns/grain_on_plate_precipitation.toml --workers 2`` (8 cases, 30 days each, the five
  §3 figures included) against 30 min;
- ``grain_on_plate_regime_map``: ``pfdem sweep campaigns/grain_on_plate_regimes.toml --workers
  2`` (48 cases, figures included) against 2 h.

Each runs the campaign with 2 worker processes into a campaign folder that is **kept**:
``<out>/<campaign name>`` with ``out`` = :data:`DEFAULT_OUT` (``runs/bench``, relative to the
working directory) unless ``pfdem bench --out DIR`` names another, so the timed run is the
published one (its ``campaign.csv``, cases and figures, as ``pfdem sweep`` writes them). The
folder is resumable like any campaign folder: a second call reuses every case that completed
with the same resolved config (:func:`pfdem.campaigns.run_campaign`) and runs the rest. The
result says which it timed: ``timing`` is ``"from scratch"`` when every case ran, otherwise
``"resume: k of N cases reused, m run"``; only a from-scratch timing is set against the budget
(``passed`` and ``target`` are None for a resume), and ``cases_wall_time_s`` adds the recorded
wall times of all cases, the reused ones included. The config hash does not see the code, so
after a change of the model ``fresh=True`` (``pfdem bench --fresh``) empties the folder first
and every case runs again. The load average before and after is reported (the machine is often
shared). Not in the default ``pfdem bench``; run them with ``--only``. ``quick=True``
(``pfdem bench --only NAME --quick``) checks the plumbing in seconds on a tiny version of the
same campaign (the first two values of its first axis and the first of the others, 0.1 day, no
campaign figures, no target), in its own folder ``<out>/<campaign name>_quick``.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import time
from pathlib import Path
from typing import Any

__all__ = [
    "CAMPAIGN_BUDGETS_S",
    "DEFAULT_OUT",
    "campaign_benchmark",
    "campaign_folder",
    "precipitation_campaign_benchmark",
    "regime_map_benchmark",
]

CAMPAIGN_BUDGETS_S = {
    "grain_on_plate_precipitation": 30 * 60.0,
    "grain_on_plate_regimes": 2 * 3600.0,
}
"""Wall-time budget [s] of each campaign with 2 workers on 2 cores (issue 8, "Speed")."""

DEFAULT_OUT = Path("runs") / "bench"
"""Where the benchmarked campaign folders are kept (``<out>/<campaign name>``)."""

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


def campaign_folder(name: str, out: str | Path | None = None, quick: bool = False) -> Path:
    """The kept campaign folder of benchmark ``name``: ``<out>/<name>`` (``<name>_quick`` for
    the tiny campaign, so it never replaces the real one's cases); ``out`` defaults to
    :data:`DEFAULT_OUT`."""
    return Path(DEFAULT_OUT if out is None else out) / (f"{name}_quick" if quick else name)


def _timing(reused: int, total: int) -> str:
    if reused == 0:
        return "from scratch"
    return f"resume: {reused} of {total} cases reused, {total - reused} run"


def campaign_benchmark(
    name: str, quick: bool = False, out: str | Path | None = None, fresh: bool = False
) -> dict[str, Any]:
    """Wall time of ``pfdem sweep campaigns/<name>.toml --workers 2 --out <folder>`` against
    its budget, the folder kept (module doc).

    Parameters
    ----------
    name : a key of :data:`CAMPAIGN_BUDGETS_S`
    quick : run the tiny version (module doc); ``passed`` is then None
    out : parent of the campaign folder (:func:`campaign_folder`); default :data:`DEFAULT_OUT`
    fresh : remove the campaign folder first, so every case runs (a from-scratch timing)
    """
    from pfdem.campaigns import load_campaign, run_campaign
    from pfdem.campaigns.executors import ProcessPoolExecutor

    budget = CAMPAIGN_BUDGETS_S[name]
    spec = load_campaign(_campaign_file(name))
    if quick:
        spec = _tiny(spec)
    folder = campaign_folder(name, out, quick).resolve()
    if fresh and folder.exists():
        shutil.rmtree(folder)
    load_before = os.getloadavg()
    t0 = time.perf_counter()
    executor = ProcessPoolExecutor(WORKERS)
    try:
        result = run_campaign(spec, folder, executor, progress=False, figures=not quick)
    finally:
        executor.close()
    wall = time.perf_counter() - t0
    completed = result.count("completed")
    total, reused = len(result.records), len(result.skipped)
    scratch = reused == 0
    within = wall <= budget
    timing = _timing(reused, total)
    unit = "s wall" + (" (quick: tiny campaign)" if quick else " (figures included)")
    return {
        "value": wall,
        "unit": unit if scratch else f"{unit}, {timing}",
        "baseline": budget,
        "baseline_is": f"the {budget / 60:g} min budget of campaigns/{name}.toml on 2 cores",
        "ratio": wall / budget,
        "target": 1.0 if scratch and not quick else None,
        "passed": bool(within and result.ok) if scratch and not quick else None,
        "config": f"campaigns/{name}.toml" + (" (quick)" if quick else ""),
        "out_dir": str(folder),
        "timing": timing,
        "from_scratch": scratch,
        "workers": WORKERS,
        "cases": total,
        "cases_completed": completed,
        "cases_reused": reused,
        "cases_run": total - reused,
        "all_cases_completed": result.ok,
        "wall_time_s": wall,
        "cases_wall_time_s": float(sum(float(r.get("wall_time_s") or 0.0) for r in result.records)),
        "budget_s": budget,
        "ratio_to_budget": wall / budget,
        "within_budget": within,
        "load_average_before": [round(v, 2) for v in load_before],
        "load_average_after": [round(v, 2) for v in os.getloadavg()],
        "quick": quick,
    }


def precipitation_campaign_benchmark(
    quick: bool = False, out: str | Path | None = None, fresh: bool = False
) -> dict[str, Any]:
    """``campaigns/grain_on_plate_precipitation.toml`` (8 cases, 30 days) against 30 min."""
    return campaign_benchmark("grain_on_plate_precipitation", quick, out, fresh)


def regime_map_benchmark(
    quick: bool = False, out: str | Path | None = None, fresh: bool = False
) -> dict[str, Any]:
    """``campaigns/grain_on_plate_regimes.toml`` (48 cases, 30 days) against 2 h."""
    return campaign_benchmark("grain_on_plate_regimes", quick, out, fresh)
