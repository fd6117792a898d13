"""Benchmarks for ``pfdem bench``: each returns a JSON-able dict with its measure, baseline
and ratio, measured in one run (never as timed unit tests).
"""

from __future__ import annotations

import importlib
import platform
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

_BENCHMARKS: dict[str, str] = {
    "allen_cahn_step": "pfdem.bench.phasefield:allen_cahn_benchmark",
    "diffusion_solve": "pfdem.bench.phasefield:diffusion_benchmark",
    "dem_step": "pfdem.bench.dem:dem_benchmark",
    "packing_iteration": "pfdem.bench.packing:packing_benchmark",
    "indentation_main_job": "pfdem.bench.scenarios:indentation_benchmark",
    "section2_reproduction": "pfdem.bench.scenarios:section2_benchmark",
}

SLOW = frozenset({"section2_reproduction", "packing_iteration"})
"""Benchmarks run only when named with ``--only`` (they take minutes)."""


def benchmark_names(include_slow: bool = False) -> list[str]:
    return [n for n in _BENCHMARKS if include_slow or n not in SLOW]


def _load(name: str) -> Callable[..., dict[str, Any]]:
    module_name, func = _BENCHMARKS[name].split(":")
    fn: Callable[..., dict[str, Any]] = getattr(importlib.import_module(module_name), func)
    return fn


def run_benchmarks(only: Sequence[str] | None = None, quick: bool = False) -> dict[str, Any]:
    """Run the named benchmarks (all by default)."""
    names = list(only) if only else benchmark_names()
    if quick:
        names = [n for n in names if n not in SLOW]
    unknown = [n for n in names if n not in _BENCHMARKS]
    if unknown:
        raise ValueError(f"unknown benchmark(s) {unknown}; valid: {', '.join(_BENCHMARKS)}")
    import os

    results = {name: _load(name)(quick=quick) for name in names}
    return {
        "machine": {
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "numpy": np.__version__,
            "processor": platform.processor() or platform.machine(),
        },
        "benchmarks": results,
    }
