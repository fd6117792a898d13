"""Phase-field benchmarks: the fused Allen-Cahn step against the memory-traffic floor, the
implicit solute step (LU against AMG-CG, and AMG against the pre-issue-11 AMG path) on a
packing-like stiff map, and the growth of both costs with the cell count.

Every result carries ``value``, ``baseline``, ``ratio`` (value / baseline), ``target`` (the
largest ratio allowed, or the smallest where ``target_is_minimum``) and ``passed``.
Times are best-of-``repeat`` (the machine may be shared); ratios are of times taken in the
same run, alternating the compared codes.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pfdem.bench.timing import best_time, copy_bandwidth_bytes_per_s
from pfdem.blas_threads import limited_blas_threads
from pfdem.diffusion import DiffusionSolver, make_diffusion_solver
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix, parallel_threads
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters

AC_FLOOR_TARGET = 3.0
"""Fused step time / memory-traffic floor allowed (issue 11 measured 1.2-1.4 × for the rate)."""

AMG_SPEEDUP_TARGET = 2.0
"""AMG step at 512² must be at least this much faster than the pre-issue-11 AMG path."""

AMG_OVER_LU_TARGET = 2.0
"""AMG step / LU step allowed (per step, factorisation excluded)."""

DRIFT_TARGET = 1e-10
"""Relative drift of Σ V c allowed over the AMG steps (with a source)."""

THREADS_TARGET = 1.1
"""The thread policy's step time / one thread's allowed (never slower, within timing noise)."""

AC_GROWTH_TARGET = 1.2
"""Largest fitted exponent of the Allen-Cahn step cost against the cell count."""


def packing_map(n: int, grain_cells: int = 32, radius: float = 0.48) -> np.ndarray:
    """κ_c of a square packing: 0 in discs of ``radius × grain_cells``, 1 in a 1.5-cell film
    around them, 100 in the pore (a connected network, ~70 % grain cells)."""
    i, j = np.indices((n, n)) + 0.5
    r = np.hypot((i % grain_cells) - grain_cells / 2, (j % grain_cells) - grain_cells / 2)
    edge = radius * grain_cells
    return np.where(r < edge, 0.0, np.where(r < edge + 1.5, 1.0, 100.0))


def _coupled_model(n: int, phases: int = 2) -> PhaseFieldModel:
    grid = Grid((n, n))
    rng = np.random.default_rng(0)
    eta = rng.random((phases, n, n))
    params = PhaseFieldParameters(1.0, 3.65, 0.5, 0.05, 62.0)
    return PhaseFieldModel(
        grid,
        params,
        eta,
        1.0 + 0.1 * rng.random((n, n)),
        make_diffusion_solver("lu", grid),
        np.zeros((n, n)),  # no solute solve: the step is the Allen-Cahn pass alone
        solid_activity=1.0 + rng.random((n, n)),
    )


def _fused_step_seconds(model: PhaseFieldModel, repeat: int = 5) -> float:
    dt = 1e-4  # small: the fields barely change while timed

    def one() -> None:
        model.step(dt)

    one()
    number = max(1, int(2e6 // model.grid.size))
    return best_time(one, repeat=repeat, number=number)


def allen_cahn_benchmark(quick: bool = False) -> dict[str, Any]:
    """ms per fused 2D step (2 phases, coupled tilt, n²) against the memory-traffic floor,
    and the thread policy (:func:`pfdem.operators.parallel_threads`) against one thread.

    The floor counts the bytes the step must move at least: read η (2 phases), c and a_s,
    write η¹ (2) and the source, i.e. 7 arrays of n² doubles, at the copy bandwidth measured
    on an array of that same total size (so a grid that sits in cache gets the cache's
    bandwidth, not main memory's).
    """
    n, phases = (256, 2) if quick else (512, 2)
    model = _coupled_model(n, phases)
    policy_times, single_times = [], []
    for _ in range(3):  # alternate: the thread policy, then one thread
        policy_times.append(_fused_step_seconds(model, repeat=3))
        previous = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            single_times.append(_fused_step_seconds(model, repeat=3))
        finally:
            numba.set_num_threads(previous)
    t = min(policy_times)
    threads_over_single = t / min(single_times)
    moved = (2 * phases + 3) * n * n * 8
    bandwidth = copy_bandwidth_bytes_per_s(moved // 2)
    floor = moved / bandwidth
    ratio = t / floor
    return {
        "grid": f"{n}x{n}, {phases} phases, coupled tilt",
        "value": 1e3 * t,
        "unit": "ms per step",
        "baseline": 1e3 * floor,
        "baseline_is": "memory-traffic floor (7 arrays of n² doubles at the same-size copy rate)",
        "ratio": ratio,
        "target": AC_FLOOR_TARGET,
        "passed": bool(ratio <= AC_FLOOR_TARGET and threads_over_single <= THREADS_TARGET),
        "copy_bandwidth_GB_per_s": bandwidth / 1e9,
        "threads_chosen": parallel_threads(n * n),
        "policy_over_one_thread": threads_over_single,
        "policy_over_one_thread_target": THREADS_TARGET,
        "load_average_1min": os.getloadavg()[0],
    }


def _old_amg_step(grid: Grid, diffusivity: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """The AMG path before issue 11: every cell in the system, rtol 1e-12, BLAS uncapped."""
    import pyamg

    volumes = grid.cell_volumes.ravel()
    system = (sp.diags(volumes) - diffusion_matrix(grid, diffusivity)).tocsr()
    preconditioner = pyamg.ruge_stuben_solver(system).aspreconditioner(cycle="V")

    def step(c: np.ndarray) -> np.ndarray:
        rhs = volumes * c.ravel()
        x, _ = spla.cg(system, rhs, x0=c.ravel(), rtol=1e-12, atol=0.0, M=preconditioner)
        return np.asarray(x)

    return step


def _stepper(solver: DiffusionSolver, c: np.ndarray) -> Callable[[], object]:
    def step() -> object:
        return solver.step(c, 1.0)

    return step


def diffusion_benchmark(quick: bool = False) -> dict[str, Any]:
    """Implicit solute step (Δt = 1) on :func:`packing_map`: LU vs AMG-CG vs the old AMG.

    Targets (issue 11): AMG ≥ 2× faster than the pre-issue-11 AMG path, AMG within 2× of LU
    per step, and relative drift of Σ V c < 1e-10 over 20 AMG steps with a source.
    """
    n = 128 if quick else 512
    grid = Grid((n, n))
    diffusivity = packing_map(n)
    rng = np.random.default_rng(1)
    c = 1.0 + rng.random((n, n))
    solvers: dict[str, DiffusionSolver] = {}
    setup: dict[str, float] = {}
    for name in ("lu", "amg"):
        solver = make_diffusion_solver(name, grid)
        t0 = time.perf_counter()
        solver.set_diffusivity(diffusivity)
        solver.step(c, 1.0)
        setup[name] = time.perf_counter() - t0
        solvers[name] = solver
    old = _old_amg_step(grid, diffusivity)
    timings: dict[str, list[float]] = {"lu": [], "amg": [], "old_amg": []}
    for _ in range(3):  # alternate the three codes
        for name, solver in solvers.items():
            timings[name].append(best_time(_stepper(solver, c), repeat=2))
        timings["old_amg"].append(best_time(lambda: old(c), repeat=2))
    best = {k: min(v) for k, v in timings.items()}
    amg = solvers["amg"]
    source = 1e-3 * rng.normal(size=grid.shape)
    u = c.copy()
    m0 = grid.integrate(u)
    drift = 0.0
    for k in range(20):
        u = amg.step(u, 1.0, source)
        expected = m0 + (k + 1) * grid.integrate(source)
        drift = max(drift, abs(grid.integrate(u) - expected) / abs(m0))
    lu = solvers["lu"]
    factor = lu._prepared(1.0)  # cached: no new factorisation
    speedup = best["old_amg"] / best["amg"]
    amg_over_lu = best["amg"] / best["lu"]
    return {
        "grid": f"{n}x{n} packing map (k_c 0 / 1 / 100)",
        "diffusive_cells": lu.active_cells,
        "value": 1e3 * best["amg"],
        "unit": "ms per AMG step",
        "baseline": 1e3 * best["old_amg"],
        "baseline_is": "pre-issue-11 AMG (whole grid, rtol 1e-12)",
        "ratio": 1.0 / speedup,
        "target": 1.0 / AMG_SPEEDUP_TARGET,
        "amg_speedup": speedup,
        "lu_ms_per_step": 1e3 * best["lu"],
        "amg_over_lu": amg_over_lu,
        "amg_over_lu_target": AMG_OVER_LU_TARGET,
        "amg_iterations": getattr(amg, "last_iterations", None),
        "amg_drift": drift,
        "drift_target": DRIFT_TARGET,
        "lu_setup_s": setup["lu"],
        "amg_setup_s": setup["amg"],
        "lu_ordering": getattr(lu, "ordering", None),
        "lu_factor_MiB": (factor.L.nnz + factor.U.nnz) * 16 / 2**20,
        "passed": bool(
            speedup >= AMG_SPEEDUP_TARGET
            and amg_over_lu <= AMG_OVER_LU_TARGET
            and drift < DRIFT_TARGET
        ),
    }


def _fit_exponent(cells: list[int], costs: list[float]) -> float:
    return float(np.polyfit(np.log(cells), np.log(costs), 1)[0])


def growth_benchmark(quick: bool = False) -> dict[str, Any]:
    """Per-step cost against cell count: fused Allen-Cahn step and LU solute solve.

    Sizes 256²-2048² for the Allen-Cahn step (quick: 64²-256²) and 256²-1024² for the solute
    solve on :func:`packing_map` (quick: 64²-256²); exponents are least-squares slopes of
    log cost against log cells. Target: Allen-Cahn exponent ≤ 1.2 (linear work, near-linear
    time); the solve's exponent is reported (fill of L+U grows faster than the cells).
    """
    ac_sizes = [64, 128, 256] if quick else [256, 512, 1024, 2048]
    lu_sizes = [64, 128, 256] if quick else [256, 512, 1024]
    ac_ms = [1e3 * _fused_step_seconds(_coupled_model(n), repeat=3) for n in ac_sizes]
    lu_ms: list[float] = []
    lu_mib: list[float] = []
    for n in lu_sizes:
        grid = Grid((n, n))
        solver = make_diffusion_solver("lu", grid)
        solver.set_diffusivity(packing_map(n))
        c = np.ones((n, n))
        with limited_blas_threads(1):
            solver.step(c, 1.0)
        lu_ms.append(1e3 * best_time(_stepper(solver, c), repeat=3))
        factor = solver._prepared(1.0)
        lu_mib.append((factor.L.nnz + factor.U.nnz) * 16 / 2**20)
    ac_cells = [n * n for n in ac_sizes]
    ac_exp = _fit_exponent(ac_cells, ac_ms)
    lu_exp = _fit_exponent([n * n for n in lu_sizes], lu_ms)
    return {
        "allen_cahn_sizes": ac_sizes,
        "allen_cahn_ms_per_step": ac_ms,
        "allen_cahn_exponent": ac_exp,
        "solute_sizes": lu_sizes,
        "solute_lu_ms_per_step": lu_ms,
        "solute_lu_factor_MiB": lu_mib,
        "solute_lu_exponent": lu_exp,
        "value": ac_exp,
        "unit": "fitted exponent of the Allen-Cahn step cost",
        "baseline": 1.0,
        "baseline_is": "linear growth",
        "ratio": ac_exp,
        "target": AC_GROWTH_TARGET,
        "passed": bool(ac_exp <= AC_GROWTH_TARGET),
        "cpu_count": os.cpu_count(),
        "lu_bytes_per_nonzero": 16,
        "note": "LU factor memory is nnz(L+U) x 16 B (value + index)",
    }
