"""Phase-field benchmarks: the fused Allen-Cahn step against its floor, and the growth of its
cost and of the LU solute step's with the cell count (the solute solve's own benchmark, LU
against AMG-CG, is :mod:`pfdem.bench.diffusion_solve`).

Every result carries ``value``, ``baseline``, ``ratio`` (value / baseline), ``target`` (the
largest ratio allowed, or the smallest where ``target_is_minimum``) and ``passed``.
Times are best-of-``repeat`` (the machine may be shared); ratios are of times taken in the
same run, alternating the compared codes.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numba
import numpy as np

from pfdem.bench.diffusion_solve import packing_map, solve_stepper
from pfdem.bench.timing import best_time, flop_rate_per_s, roofline
from pfdem.blas_threads import limited_blas_threads
from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.operators import parallel_threads
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters

AC_FLOOR_TARGET = 3.0
"""Fused step time / its floor allowed, the floor being the larger of the memory-traffic and
the arithmetic floor (issue 11 measured 1.2-1.4 × the memory floor for the rate)."""

THREADS_TARGET = 1.1
"""The thread policy's step time / one thread's allowed (never slower, within timing noise)."""

FLOPS_PER_PHASE_CELL = 26
"""Floating-point operations of the explicit fused step per phase and cell (interior):
Laplacian 11 (4 differences, 4 weights, 3 sums), κ∇² 1, 1 - η 1, the double well 5, the tilt
term 2 (6e_d precomputed per cell), the rate's 2 differences, η + Δt r 2, the source's
scale and sum 2."""

FLOPS_PER_CELL = 5
"""Per cell, shared by the phases: u = a_s - c, the branch-free choice of k, k u, 6 k u, and
c + Δs."""

AC_GROWTH_TARGET = 1.2
"""Largest fitted exponent of the Allen-Cahn step cost against the cell count."""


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
    """Best wall time of one step [s] (small grids: of a block of steps, per step).

    Single steps: on a shared machine the best of many short timings is the step's cost on a
    core that was not taken away meanwhile (a block of many steps almost always is)."""
    dt = 1e-4  # small: the fields barely change while timed

    def one() -> None:
        model.step(dt)

    one()
    number = max(1, int(2e5 // model.grid.size))
    return best_time(one, repeat=repeat, number=number)


def _policy_over_one_thread(model: PhaseFieldModel, pairs: int = 7) -> tuple[float, list[float]]:
    """Median over alternated pairs of (time of a block of steps with the thread policy) /
    (the same block with one thread): the throughput ratio under whatever load there is."""
    dt = 1e-4
    number = max(2, int(4e6 // model.grid.size))

    def block() -> float:
        t0 = time.perf_counter()
        for _ in range(number):
            model.step(dt)
        return time.perf_counter() - t0

    ratios = []
    for k in range(pairs):
        previous = numba.get_num_threads()
        times = {}
        for mode in ("policy", "one") if k % 2 == 0 else ("one", "policy"):
            if mode == "one":
                numba.set_num_threads(1)
            try:
                times[mode] = block()
            finally:
                numba.set_num_threads(previous)
        ratios.append(times["policy"] / times["one"])
    return float(np.median(ratios)), ratios


def allen_cahn_benchmark(quick: bool = False) -> dict[str, Any]:
    """ms per fused 2D step (2 phases, coupled tilt, n²) against its floor, and the thread
    policy (:func:`pfdem.operators.parallel_threads`) against one thread.

    The floor is the larger of two lower bounds measured in the same run (a roofline):

    - memory traffic: the bytes the step must move at least: read η (2 phases), c and a_s,
      write η¹ (2) and c¹ (no diffusive cell: the kernel writes c + Δs), i.e. 7 arrays of n²
      doubles, at the copy bandwidth measured on an array of that same total size (so a grid
      that sits in cache gets the cache's bandwidth, not main memory's);
    - arithmetic: the step's floating-point operations (:data:`FLOPS_PER_PHASE_CELL`,
      :data:`FLOPS_PER_CELL`) at the multiply-add rate of all the cores the policy may give
      a step (numba's pool, at most the core count), measured with that many threads at
      once just before and just after the timed steps, the better of the two
      (:func:`pfdem.bench.timing.flop_rate_per_s`): a core that gives less at the time
      (another process's load, a host's slower vCPU) lowers this rate and raises the floor
      with it, as it slows the step.

    At 512² the step moves 14.7 MB and does 14.9 Mflop: at the same-size copy rate (~65 GB/s,
    the arrays sit in the 32 MiB L3) that is 0.22 ms, at one core's ~18 Gflop/s 0.82 ms, so
    the step is compute-bound and a memory-only floor would ask of it what no kernel of its
    flops can do (its one-thread time, 1.3-1.6 ms, is 1.6-1.9 × the arithmetic floor and
    5-7 × the memory floor). The step time is the best of single steps (the policy's
    threads); ``in_cache_ms_scaled`` is the same step on a 128² grid (fits in L2) per
    phase-cell, times the cells: the cost without main memory (an upper bound: the small
    step's fixed Python overhead, tens of µs, is scaled with it).
    ``ratio_to_memory_floor`` is kept beside the verdict. The thread policy is timed against
    one thread in alternated blocks of steps (:func:`_policy_over_one_thread`, median ratio).
    """
    n, phases = (256, 2) if quick else (512, 2)
    model = _coupled_model(n, phases)
    load_before = os.getloadavg()
    threads = parallel_threads(n * n)  # the policy's choice now (it may change step by step)
    # the floor's cores: all that the policy may give a step, at the rate they give now
    cores = max(1, min(int(numba.config.NUMBA_NUM_THREADS), os.cpu_count() or 1))
    rate_before = flop_rate_per_s(threads=cores)
    t = _fused_step_seconds(model, repeat=15)
    rate_after = flop_rate_per_s(threads=cores)
    threads_over_single, pair_ratios = _policy_over_one_thread(model, pairs=3 if quick else 7)
    small = _coupled_model(128, phases)
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        single = _fused_step_seconds(model, repeat=15)
        in_cache = _fused_step_seconds(small, repeat=15) * (n / 128) ** 2
    finally:
        numba.set_num_threads(previous)
    moved = (2 * phases + 3) * n * n * 8
    flops = (FLOPS_PER_PHASE_CELL * phases + FLOPS_PER_CELL) * n * n
    flop_rate = flop_rate_per_s()
    # the better of the rates measured just before and after the timed steps: the floor the
    # step is held to is never lowered by a core taken away while the rate was measured
    floors = roofline(moved, flops, flop_rate=max(rate_before, rate_after))
    floor, memory_floor = floors["floor_step_s"], floors["memory_floor_s"]
    arithmetic_floor = floors["arithmetic_floor_s"]
    ratio = t / floor
    return {
        "grid": f"{n}x{n}, {phases} phases, coupled tilt",
        "value": 1e3 * t,
        "unit": "ms per step",
        "baseline": 1e3 * floor,
        "baseline_is": (
            "roofline floor: max(memory traffic, 7 arrays of n² doubles at the same-size copy "
            "rate; arithmetic, the step's flops at the measured rate of the threads used)"
        ),
        "floor_bound_by": floors["bound_by"],
        "ratio": ratio,
        "target": AC_FLOOR_TARGET,
        "passed": bool(ratio <= AC_FLOOR_TARGET and threads_over_single <= THREADS_TARGET),
        "memory_floor_ms": 1e3 * memory_floor,
        "ratio_to_memory_floor": t / memory_floor,
        "arithmetic_floor_ms": 1e3 * arithmetic_floor,
        "copy_bandwidth_GB_per_s": floors["copy_bandwidth_GB_per_s"],
        "one_thread_ms": 1e3 * single,
        "in_cache_ms_scaled": 1e3 * in_cache,
        "ns_per_phase_cell_one_thread": 1e9 * single / (phases * n * n),
        "flops_per_step": flops,
        "flop_rate_GFLOP_per_s_one_core": flop_rate / 1e9,
        "floor_cores": cores,
        "flop_rate_GFLOP_per_s_floor_cores": floors["flop_rate_GFLOP_per_s"],
        "arithmetic_floor_ms_one_core": 1e3 * flops / flop_rate,
        "one_thread_over_arithmetic_floor_one_core": single * flop_rate / flops,
        "threads_chosen": threads,
        "policy_over_one_thread": threads_over_single,
        "policy_over_one_thread_pairs": pair_ratios,
        "policy_over_one_thread_target": THREADS_TARGET,
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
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
    ac_ms = [1e3 * _fused_step_seconds(_coupled_model(n), repeat=7) for n in ac_sizes]
    lu_ms: list[float] = []
    lu_mib: list[float] = []
    for n in lu_sizes:
        grid = Grid((n, n))
        solver = make_diffusion_solver("lu", grid)
        solver.set_diffusivity(packing_map(n))
        c = np.ones((n, n))
        with limited_blas_threads(1):
            solver.step(c, 1.0)
        lu_ms.append(1e3 * best_time(solve_stepper(solver, c), repeat=3))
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
