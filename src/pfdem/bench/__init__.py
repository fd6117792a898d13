"""Benchmarks for ``pfdem bench``: each returns a JSON-able dict with its measure, baseline
and ratio, measured in one run (never as timed unit tests).

Every result has ``value``, ``unit``, ``baseline``, ``baseline_is``, ``ratio``, ``target``
and ``passed`` (``None`` where quick mode has no target); :func:`summary_line` prints them
and :func:`all_passed` is what ``pfdem bench`` turns into its exit status (1 on a miss).
"""

from __future__ import annotations

import importlib
import platform
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

_BENCHMARKS: dict[str, str] = {
    "allen_cahn_step": "pfdem.bench.phasefield:allen_cahn_benchmark",
    "diffusion_solve": "pfdem.bench.diffusion_solve:diffusion_benchmark",
    "cost_growth": "pfdem.bench.phasefield:growth_benchmark",
    "imex_bm7": "pfdem.bench.imex:imex_bm7_benchmark",
    "dem_step": "pfdem.bench.dem:dem_benchmark",
    "packing_iteration": "pfdem.bench.packing:packing_benchmark",
    "packing_creep": "pfdem.bench.packing_creep:packing_creep_benchmark",
    "indentation_main_job": "pfdem.bench.scenarios:indentation_benchmark",
    "main_job_startup": "pfdem.bench.startup:startup_benchmark",
    "main_job_vs_issue_era": "pfdem.bench.issue_era:issue_era_benchmark",
    "section2_reproduction": "pfdem.bench.scenarios:section2_benchmark",
    "peers": "pfdem.bench.peers:peers_benchmark",
    "peer_stiff_diffusion": "pfdem.bench.peers:stiff_diffusion_benchmark",
    "grain_on_plate_precipitation_campaign": (
        "pfdem.bench.campaigns:precipitation_campaign_benchmark"
    ),
    "grain_on_plate_regime_map": "pfdem.bench.campaigns:regime_map_benchmark",
}

SLOW = frozenset(
    {"section2_reproduction", "packing_iteration", "packing_creep", "main_job_vs_issue_era"}
)
"""Benchmarks run only when named with ``--only`` (they take minutes)."""

CAMPAIGNS = frozenset({"grain_on_plate_precipitation_campaign", "grain_on_plate_regime_map"})
"""Whole §3 campaigns against their wall-time budgets (30 min, 2 h): run only with ``--only``,
into kept, resumable campaign folders (``--out DIR``: ``DIR/<campaign name>``, default
``runs/bench``; ``--fresh`` empties the folder first); ``--only NAME --quick`` runs a tiny
version of the campaign (seconds, no target). See :mod:`pfdem.bench.campaigns`."""

PEER_BENCHMARKS = frozenset({"peers", "peer_stiff_diffusion"})
"""Against FiPy and py-pde (``pfdem bench --peers``, or the stiff-diffusion part alone with
``--only peer_stiff_diffusion``; needs the ``pfdem[peers]`` extra, a missing peer is reported
as skipped). Only these take ``large`` (``--large``: the stiff-diffusion sizes that take
minutes per run)."""

OPT_IN = SLOW | CAMPAIGNS | PEER_BENCHMARKS
"""Not in the default run: the slow ones, the campaigns and the peers."""


def summary_line(name: str, result: dict[str, Any]) -> str:
    """``name: value unit | baseline b (what) | ratio r (target t) | PASS/FAIL/-``."""
    passed = result.get("passed")
    verdict = "-" if passed is None else ("PASS" if passed else "FAIL")

    def fmt(v: Any) -> str:
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    return (
        f"{name}: {fmt(result.get('value'))} {result.get('unit', '')} | baseline "
        f"{fmt(result.get('baseline'))} ({result.get('baseline_is', '')}) | ratio "
        f"{fmt(result.get('ratio'))} (target {fmt(result.get('target'))}) | {verdict}"
    )


def all_passed(results: dict[str, Any]) -> bool:
    """False when any benchmark reports ``passed: False``."""
    return all(r.get("passed") is not False for r in results["benchmarks"].values())


def benchmark_names(include_slow: bool = False) -> list[str]:
    return [n for n in _BENCHMARKS if include_slow or n not in OPT_IN]


def _load(name: str) -> Callable[..., dict[str, Any]]:
    module_name, func = _BENCHMARKS[name].split(":")
    fn: Callable[..., dict[str, Any]] = getattr(importlib.import_module(module_name), func)
    return fn


def resolve_names(
    only: Sequence[str] | None = None,
    quick: bool = False,
    large: bool = False,
    campaign_options: bool = False,
) -> list[str]:
    """The benchmarks a run executes; ValueError for an unknown name, for ``large`` without
    one of :data:`PEER_BENCHMARKS`, or for ``campaign_options`` (``--out``, ``--fresh``)
    without one of :data:`CAMPAIGNS`."""
    names = list(only) if only else benchmark_names()
    if quick:
        names = [n for n in names if n not in SLOW]
    unknown = [n for n in names if n not in _BENCHMARKS]
    if unknown:
        raise ValueError(f"unknown benchmark(s) {unknown}; valid: {', '.join(_BENCHMARKS)}")
    if large and not PEER_BENCHMARKS & set(names):
        raise ValueError(
            f"--large applies to {', '.join(sorted(PEER_BENCHMARKS))} only, got {', '.join(names)}"
        )
    if campaign_options and not CAMPAIGNS & set(names):
        raise ValueError(
            f"--out and --fresh apply to {', '.join(sorted(CAMPAIGNS))} only, got "
            f"{', '.join(names)}"
        )
    return names


def run_benchmarks(
    only: Sequence[str] | None = None,
    quick: bool = False,
    large: bool = False,
    out: str | None = None,
    fresh: bool = False,
) -> dict[str, Any]:
    """Run the named benchmarks (all by default, see :func:`resolve_names`); ``large`` goes
    to the peer benchmarks (:data:`PEER_BENCHMARKS`), ``out`` (parent of the kept campaign
    folders) and ``fresh`` (empty them first) to the campaign ones (:data:`CAMPAIGNS`)."""
    names = resolve_names(only, quick, large, campaign_options=out is not None or fresh)
    import os

    def options(name: str) -> dict[str, Any]:
        if name in PEER_BENCHMARKS:
            return {"large": large}
        return {"out": out, "fresh": fresh} if name in CAMPAIGNS else {}

    load_before = os.getloadavg()
    results = {name: _load(name)(quick=quick, **options(name)) for name in names}
    return {
        "machine": {
            "load_average_before": [round(v, 2) for v in load_before],
            "load_average_after": [round(v, 2) for v in os.getloadavg()],
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "processor": platform.processor() or platform.machine(),
        },
        "benchmarks": results,
    }
