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
import scipy.sparse.linalg as spla

from pfdem.bench.timing import best_time, flop_rate_per_s, roofline
from pfdem.blas_threads import limited_blas_threads
from pfdem.diffusion import DiffusionSolver, make_diffusion_solver
from pfdem.grid import Grid
from pfdem.operators import parallel_threads
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters

AC_FLOOR_TARGET = 3.0
"""Fused step time / its floor allowed, the floor being the larger of the memory-traffic and
the arithmetic floor (issue 11 measured 1.2-1.4 × the memory floor for the rate)."""

AMG_SPEEDUP_TARGET = 2.0
"""The AMG step must be at least this much faster than the previous AMG step (RS, cold start,
rtol 1e-8 of ‖b‖)."""

ACCURACY_TARGET = 0.05
"""Largest AMG - LU difference allowed, as a fraction of the time discretisation error."""

AMG_OVER_LU_TARGET = 2.0
"""AMG step / LU step allowed (per step, factorisation excluded)."""

DRIFT_TARGET = 1e-10
"""Relative drift of Σ V c allowed over the AMG steps (with a source)."""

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


class _PreviousAMG:
    """The AMG step before the warm start (for the bench only): Ruge-Stüben hierarchy with
    pyamg's default cycle, CG from ``u + Δs`` to ``‖r‖ ≤ 1e-8 ‖b‖``, same restricted system."""

    def __init__(self, solver: DiffusionSolver, dt: float) -> None:
        import pyamg

        self.solver = solver
        self.dt = dt
        self.system = solver._system(dt)
        self.preconditioner = pyamg.ruge_stuben_solver(self.system).aspreconditioner(cycle="V")

    def step(self, u: np.ndarray, source: np.ndarray) -> np.ndarray:
        index = self.solver._active_index
        volumes = self.solver.volumes[index]
        updated = (u + source).ravel()
        rhs = volumes * updated[index]
        with limited_blas_threads(1):
            x, _ = spla.cg(
                self.system, rhs, x0=rhs / volumes, rtol=1e-8, atol=0.0, M=self.preconditioner
            )
        x += float(np.sum(rhs) - np.dot(volumes, x)) / float(np.sum(volumes))
        updated[index] = x
        return updated.reshape(u.shape)


def _stepper(solver: DiffusionSolver, c: np.ndarray) -> Callable[[], object]:
    def step() -> object:
        return solver.step(c, 1.0)

    return step


def film_source(n: int, grain_cells: int = 32, amplitude: float = 1e-3) -> np.ndarray:
    """Solute source per step on :func:`packing_map`'s film cells (κ_c = 1): dissolution where
    the film faces ±x (the loaded contacts), precipitation where it faces ±y, and a net gain of
    0.2 × ``amplitude`` per film cell: ``amplitude (cos 2φ + 0.2)``, φ the angle about the
    grain centre. Smooth along the film, zero elsewhere."""
    i, j = np.indices((n, n)) + 0.5
    angle = np.arctan2((j % grain_cells) - grain_cells / 2, (i % grain_cells) - grain_cells / 2)
    film = packing_map(n, grain_cells) == 1.0
    return amplitude * film * (np.cos(2.0 * angle) + 0.2)


def _trajectory(
    solver: DiffusionSolver, u: np.ndarray, source: np.ndarray, dt: float, steps: int
) -> tuple[list[np.ndarray], float, list[int]]:
    """``steps`` steps from ``u``: every state, the wall time of the loop [s] and the CG
    iterations of each step (0 for a direct solver)."""
    states, iterations = [], []
    t0 = time.perf_counter()
    for _ in range(steps):
        u = solver.step(u, dt, source)
        states.append(u)
        iterations.append(int(getattr(solver, "last_iterations", 0)))
    return states, time.perf_counter() - t0, iterations


def _relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| over the range of ``b``."""
    return float(np.max(np.abs(a - b)) / (np.max(b) - np.min(b)))


def diffusion_benchmark(quick: bool = False) -> dict[str, Any]:
    """:func:`solver_loop_comparison` at 512², 6 chunks of 20 steps (quick: 128², 3 × 10, no
    speed target: there LU's factor is tiny and the hierarchy has two levels)."""
    result = solver_loop_comparison(128, 10) if quick else solver_loop_comparison(512, 20, 6)
    if quick:
        result["target"] = result["passed"] = None
    return result


def solver_loop_comparison(n: int, steps: int, chunks: int = 3) -> dict[str, Any]:
    """A time loop of implicit solute steps (Δt = 1, a constant source) on an n² packing map
    (:func:`packing_map`): AMG-CG against LU, both advancing the same problem, chunk by chunk
    (``chunks`` × ``steps`` steps), alternately.

    The loop starts from a smooth field ``1 + 0.1 sin(2πx/L) cos(4πy/L)`` with
    :func:`film_source` each step. Measured: time per step of each solver over the whole loop
    (their ratio: target AMG/LU ≤ 2), the previous AMG step on the first steps (target: at
    least 2× slower than the new one), the largest difference AMG - LU over every step
    relative to the field's range, the time discretisation error (LU at Δt against LU at Δt/2
    at the chunk ends, same measure; target: the AMG difference at each chunk end ≤ 5 % of the
    discretisation error there), and the relative
    drift of Σ V c (target < 1e-10); setup times and memory of both.
    """
    import pyamg  # noqa: F401  (imported once per process: not part of a hierarchy's setup)

    dt = 1.0
    load_before = os.getloadavg()
    grid = Grid((n, n))
    diffusivity = packing_map(n)
    i, j = (np.indices((n, n)) + 0.5) / n
    c0 = 1.0 + 0.1 * np.sin(2 * np.pi * i) * np.cos(4 * np.pi * j)
    source = film_source(n)
    solvers: dict[str, DiffusionSolver] = {}
    setup: dict[str, float] = {}
    for name in ("lu", "amg"):
        solver = make_diffusion_solver(name, grid)
        t0 = time.perf_counter()
        solver.set_diffusivity(diffusivity)
        with limited_blas_threads(1):  # as in DiffusionSolver.step
            solver._prepared(dt)
        setup[name] = time.perf_counter() - t0
        solvers[name] = solver
    previous = _PreviousAMG(solvers["amg"], dt)
    state = {"lu": c0, "amg": c0}
    seconds = {"lu": 0.0, "amg": 0.0}
    previous_seconds: list[float] = []
    iterations: list[int] = []
    difference = 0.0
    lu_chunk_ends = []
    end_differences: list[float] = []
    amg = solvers["amg"]
    m0 = grid.integrate(c0)
    gain = grid.integrate(source)
    drift = 0.0
    for chunk in range(chunks):
        order = ("lu", "amg") if chunk % 2 == 0 else ("amg", "lu")
        runs = {}
        for name in order:
            runs[name], t, counts = _trajectory(solvers[name], state[name], source, dt, steps)
            seconds[name] += t
            if name == "amg":
                iterations += counts
        for k, (u_lu, u_amg) in enumerate(zip(runs["lu"], runs["amg"], strict=True)):
            difference = max(difference, _relative_difference(u_amg, u_lu))
            expected = m0 + (chunk * steps + k + 1) * gain
            drift = max(drift, abs(grid.integrate(u_amg) - expected) / abs(m0))
        state = {name: runs[name][-1] for name in runs}
        lu_chunk_ends.append(state["lu"])
        end_differences.append(_relative_difference(state["amg"], state["lu"]))
        # the previous AMG path, cold as it was, on the loop's first steps
        u = c0
        t0 = time.perf_counter()
        for _ in range(3):
            u = previous.step(u, source)
        previous_seconds.append((time.perf_counter() - t0) / 3)
    del runs
    half = make_diffusion_solver("lu", grid)
    half.set_diffusivity(diffusivity)
    u = c0
    discretisation = []
    for end in lu_chunk_ends:
        u = _trajectory(half, u, 0.5 * source, 0.5 * dt, 2 * steps)[0][-1]
        discretisation.append(_relative_difference(end, u))
    total = chunks * steps
    per_step = {name: seconds[name] / total for name in seconds}
    amg_over_lu = per_step["amg"] / per_step["lu"]
    speedup = min(previous_seconds) / per_step["amg"]
    accuracy = max(d / e for d, e in zip(end_differences, discretisation, strict=True))
    factor = solvers["lu"]._prepared(dt)
    hierarchy = amg._prepared(dt)[1]
    residual = np.random.default_rng(2).random(amg.active_cells)
    cycle, back = [], []
    with limited_blas_threads(1):
        for _ in range(3):  # one V-cycle against one LU back-substitution, alternately
            cycle.append(best_time(lambda: hierarchy(residual), repeat=3))
            back.append(best_time(lambda: factor.solve(residual), repeat=3))
    return {
        "grid": f"{n}x{n} packing map (k_c 0 / 1 / 100), {chunks} x {steps} steps, film source",
        "diffusive_cells": amg.active_cells,
        "value": 1e3 * per_step["amg"],
        "unit": "ms per AMG step",
        "baseline": 1e3 * per_step["lu"],
        "baseline_is": "LU step, same loop, alternated",
        "ratio": amg_over_lu,
        "target": AMG_OVER_LU_TARGET,
        "previous_amg_ms_per_step": 1e3 * min(previous_seconds),
        "amg_speedup_over_previous": speedup,
        "amg_speedup_target": AMG_SPEEDUP_TARGET,
        "amg_mean_iterations": float(np.mean(iterations)),
        "amg_iterations_first_last": [iterations[0], iterations[-1]],
        "amg_max_difference_to_lu": difference,
        "time_discretisation_error_at_chunk_ends": discretisation,
        "amg_difference_at_chunk_ends": end_differences,
        "difference_over_discretisation": accuracy,
        "difference_over_discretisation_target": ACCURACY_TARGET,
        "amg_drift": drift,
        "drift_target": DRIFT_TARGET,
        "lu_setup_s": setup["lu"],
        "amg_setup_s": setup["amg"],
        "amg_cycle_ms": 1e3 * min(cycle),
        "lu_back_substitution_ms": 1e3 * min(back),
        "amg_levels": hierarchy.level_sizes,
        "amg_operator_complexity": hierarchy.operator_complexity,
        "amg_hierarchy_MiB": hierarchy.stored_bytes / 2**20,
        "lu_ordering": getattr(solvers["lu"], "ordering", None),
        "lu_factor_MiB": (factor.L.nnz + factor.U.nnz) * 16 / 2**20,
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "passed": bool(
            amg_over_lu <= AMG_OVER_LU_TARGET
            and speedup >= AMG_SPEEDUP_TARGET
            and accuracy <= ACCURACY_TARGET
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
