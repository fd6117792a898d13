"""Benchmark of the DEM step: ms per step for packings of 30, 300 and 3000 grains.

Each grain is a convex 30-gon (an ellipse of aspect 1-1.1 sampled at random angles), placed on a
square lattice of spacing 1.85 R inside four fixed walls, so that every grain overlaps its
neighbours (about 2 contacts per grain, i.e. a coordination number of 4). The packing relaxes with
local damping and friction while it is timed; the time is the best of three blocks of steps (the
machine may be shared).
Target (issue 5): <= 1 ms per step at 300 grains on 2 cores, near-linear growth.

Run: ``python -m pfdem.bench.dem`` (about a minute), or ``dem_benchmark(quick=True)`` (seconds).
"""

from __future__ import annotations

import json
import math
import os
import time
from typing import Any

import numba
import numpy as np

from pfdem.dem import Body, ContactLaw, DEMSystem, Polygon, plate

__all__ = ["dem_benchmark", "lattice_packing"]

TARGET_MS_AT_300 = 1.0
MAX_GROWTH_EXPONENT = 1.2  # "near-linear"
THREADS_TARGET = 1.1
"""The thread policy's step time / one thread's allowed (never slower, within timing noise)."""


def lattice_packing(
    n_grains: int, n_vertices: int = 30, radius: float = 1e-4, seed: int = 0
) -> DEMSystem:
    """A square-lattice packing of ``n_grains`` convex ``n_vertices``-gons in a walled box."""
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n_grains))
    spacing = 1.85 * radius
    bodies = []
    for k in range(n_grains):
        cx, cy = (k % side) * spacing, (k // side) * spacing
        ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, n_vertices))
        ang += np.linspace(0.0, 2.0 * np.pi, n_vertices, endpoint=False) - ang.mean() + np.pi
        ang = np.sort(np.mod(ang, 2.0 * np.pi))
        a = radius * rng.uniform(0.97, 1.03)
        b = a / rng.uniform(1.0, 1.1)
        rot = rng.uniform(0.0, np.pi)
        x, y = a * np.cos(ang), b * np.sin(ang)
        c, s = np.cos(rot), np.sin(rot)
        verts = np.column_stack([cx + c * x - s * y, cy + s * x + c * y])
        bodies.append(Body(Polygon(verts), density=2650.0))
    lo, hi = -1.05 * radius, (side - 1) * spacing + 1.05 * radius
    top = (math.ceil(n_grains / side) - 1) * spacing + 1.05 * radius
    w = 2.0 * radius
    bodies += [
        plate(lo - w, hi + w, lo - w, lo, name="bottom"),
        plate(lo - w, hi + w, top, top + w, name="top"),
        plate(lo - w, lo, lo, top, name="left"),
        plate(hi, hi + w, lo, top, name="right"),
    ]
    law = ContactLaw(k_n=1e15, friction_coefficient=0.3, k_t=1e5)
    return DEMSystem(bodies, law, thickness=1e-4, local_damping=0.5)


def _time_steps(system: DEMSystem, n_steps: int, repeats: int = 3) -> float:
    """Best-of-``repeats`` wall time per step (ms) over blocks of ``n_steps`` steps."""
    system.run(5)  # compile / warm caches
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        system.run(n_steps)
        best = min(best, (time.perf_counter() - t0) / n_steps * 1e3)
    return best


def policy_over_one_thread(
    system: DEMSystem, n_steps: int, pairs: int = 5
) -> tuple[float, list[float]]:
    """Median over alternated pairs of the wall time of ``n_steps`` steps with the thread
    policy (:func:`pfdem.thread_policy.parallel_threads`) over the same with one thread."""
    system.run(5)
    ratios = []
    for k in range(pairs):
        times = {}
        for mode in ("policy", "one") if k % 2 == 0 else ("one", "policy"):
            previous = numba.get_num_threads()
            if mode == "one":
                numba.set_num_threads(1)
            try:
                t0 = time.perf_counter()
                system.run(n_steps)
                times[mode] = time.perf_counter() - t0
            finally:
                numba.set_num_threads(previous)
        ratios.append(times["policy"] / times["one"])
    return float(np.median(ratios)), ratios


def dem_benchmark(quick: bool = False) -> dict[str, Any]:
    """Milliseconds per DEM step for 30, 300 and 3000 grains of 30 vertices.

    Parameters
    ----------
    quick : bool
        Smaller packings (10, 30, 100 grains) and fewer steps, for tests.

    Returns
    -------
    dict
        JSON-able: ``n_grains``, ``ms_per_step``, ``contacts_per_grain``, ``growth_exponent``
        (least-squares slope of log ms vs log n), ``ms_per_step_at_300``, ``target_ms_at_300``,
        ``passed`` (target met, exponent <= 1.2 and the thread policy at most 1.1 × one
        thread's time; None in quick mode), ``threads``, ``policy_over_one_thread`` (median
        over alternated pairs of blocks of steps, per size of ``policy_grains``) and the
        1-minute load average before and after (other processes on the machine slow it down).
    """
    counts = [10, 30, 100] if quick else [30, 300, 3000]
    steps = [100, 60, 30] if quick else [1000, 300, 40]
    ms, contacts = [], []
    load_before = os.getloadavg()[0]
    for n, k in zip(counts, steps, strict=True):
        system = lattice_packing(n)
        ms.append(_time_steps(system, k))
        contacts.append(len(system.contacts(with_polygons=False)) / n)
    slope = float(np.polyfit(np.log(counts), np.log(ms), 1)[0])
    at_300 = ms[counts.index(300)] if 300 in counts else None
    policy_grains = [100] if quick else [300, 3000]
    policy: dict[str, Any] = {}
    for n, k in zip(policy_grains, [30] if quick else [100, 20], strict=True):
        system = lattice_packing(n)
        median, ratios = policy_over_one_thread(system, k, pairs=2 if quick else 5)
        policy[str(n)] = {"median": median, "pairs": ratios}
    worst_policy = max(entry["median"] for entry in policy.values())
    passed = (
        None
        if at_300 is None
        else bool(
            at_300 <= TARGET_MS_AT_300
            and slope <= MAX_GROWTH_EXPONENT
            and worst_policy <= THREADS_TARGET
        )
    )
    return {
        "value": at_300 if at_300 is not None else ms[-1],
        "unit": f"ms per step at {300 if at_300 is not None else counts[-1]} grains",
        "baseline": TARGET_MS_AT_300,
        "baseline_is": "issue-5 budget of 1 ms per step at 300 grains",
        "ratio": None if at_300 is None else at_300 / TARGET_MS_AT_300,
        "target": 1.0,
        "benchmark": "dem_step",
        "n_vertices": 30,
        "n_grains": counts,
        "steps_timed": steps,
        "ms_per_step": [round(v, 4) for v in ms],
        "steps_per_second": [round(1e3 / v, 1) for v in ms],
        "contacts_per_grain": [round(v, 2) for v in contacts],
        "growth_exponent": round(slope, 3),
        "ms_per_step_at_300": None if at_300 is None else round(at_300, 4),
        "target_ms_at_300": TARGET_MS_AT_300,
        "max_growth_exponent": MAX_GROWTH_EXPONENT,
        "passed": passed,
        "threads": int(numba.get_num_threads()),
        "policy_grains": policy_grains,
        "policy_over_one_thread": policy,
        "policy_over_one_thread_target": THREADS_TARGET,
        "cpu_count": os.cpu_count(),
        "load_average_1min": [round(load_before, 2), round(os.getloadavg()[0], 2)],
        "quick": quick,
    }


if __name__ == "__main__":
    print(json.dumps(dem_benchmark(), indent=2))
