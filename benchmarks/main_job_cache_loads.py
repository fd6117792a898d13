"""numba's cache loads in a fresh process: the main job's, or named kernels' one by one.

    python benchmarks/main_job_cache_loads.py
    python benchmarks/main_job_cache_loads.py MODULE:KERNEL [MODULE:KERNEL ...]

Without arguments: one ``pfdem.run("examples/indentation.toml", ..., ["output.figures=false"])``
in this (fresh) process, every ``numba.core.caching.Cache.load_overload`` timed; prints the
count and total of the loads, those inside the stepping loop (``Simulation._step_to_end``)
marked ``STEP``, each with its start on the run's clock. The first load also starts numba's
CPU target (its registries, and SciPy's BLAS probe: ~0.2 s).

With kernels: numba's CPU target started first (one small kernel, not timed), then the cache
load of each named kernel's first cached signature alone, in ms, as JSON (run it in several
fresh processes and compare medians: a load's cost depends on what else is loading).
"""

from __future__ import annotations

import importlib
import json
import logging
import sys
import tempfile
import time
from typing import Any

import numba.core.caching as caching
import numpy as np

LOADS: list[tuple[float, float, str]] = []


def _timed_loads() -> None:
    original = caching.Cache.load_overload

    def load_overload(self: Any, sig: Any, target_context: Any) -> Any:
        start = time.perf_counter()
        result = original(self, sig, target_context)
        LOADS.append((start, time.perf_counter() - start, self._name.split()[1]))
        return result

    caching.Cache.load_overload = load_overload  # type: ignore[method-assign]


def main_job() -> None:
    import pfdem.driver.simulation as simulation
    from pfdem.api import run

    logging.disable(logging.WARNING)
    _timed_loads()
    window: dict[str, float] = {}
    stepping = simulation.Simulation._step_to_end

    def step_to_end(self: Any, fresh: bool) -> str:
        window["start"] = time.perf_counter()
        try:
            return stepping(self, fresh)
        finally:
            window["end"] = time.perf_counter()

    simulation.Simulation._step_to_end = step_to_end  # type: ignore[method-assign]
    t0 = time.perf_counter()
    result = run(
        "examples/indentation.toml",
        tempfile.mkdtemp() + "/run",
        ["output.figures=false"],
        progress=False,
    )
    print(
        f"run {time.perf_counter() - t0:.3f} s, stepping {result.summary['wall_time_s']:.3f} s, "
        f"rate {result.summary['rate_m_per_s']!r}"
    )
    inside = [load for load in LOADS if window["start"] <= load[0] <= window["end"]]
    print(
        f"loads: {len(LOADS)}, {sum(load[1] for load in LOADS):.3f} s; in the stepping "
        f"{len(inside)}, {sum(load[1] for load in inside):.3f} s"
    )
    for start, seconds, name in LOADS:
        tag = "STEP" if window["start"] <= start <= window["end"] else "    "
        print(f"{tag} {start - t0:7.3f} s {seconds * 1e3:6.1f} ms {name}")


def kernels(specs: list[str]) -> None:
    from pfdem.lagged_factor import scatter_solution

    scatter_solution(np.zeros(3), np.arange(2), np.ones(2))  # numba's CPU target started
    costs = {}
    for spec in specs:
        module, name = spec.split(":")
        dispatcher = getattr(importlib.import_module(module), name)
        index = dispatcher._cache._cache_file._load_index()
        if not index:
            raise SystemExit(f"{spec}: no cached signature (run the main job once first)")
        signature = next(iter(index))[0]
        start = time.perf_counter()
        dispatcher.add_overload(dispatcher._cache.load_overload(signature, dispatcher.targetctx))
        costs[name] = round((time.perf_counter() - start) * 1e3, 2)
    print(json.dumps(costs))


if __name__ == "__main__":
    if sys.argv[1:]:
        kernels(sys.argv[1:])
    else:
        main_job()
