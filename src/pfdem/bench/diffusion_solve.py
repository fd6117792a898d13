"""Solute-solve benchmarks: AMG-CG against LU on a packing-like stiff map, and AMG against the
pre-issue-11 AMG path, as a time loop of implicit steps with a film source.

The map (:func:`packing_map`: κ_c = 0 in the grains, 1 in the film, 100 in the pore) and the
source (:func:`film_source`) are those of the peers' stiff problem too
(:mod:`pfdem.bench.peers`). Every result carries ``value``, ``baseline``, ``ratio``,
``target`` and ``passed`` as the other benchmarks do (:mod:`pfdem.bench.phasefield`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import scipy.sparse.linalg as spla

from pfdem.bench.timing import best_time
from pfdem.blas_threads import limited_blas_threads
from pfdem.diffusion import DiffusionSolver, make_diffusion_solver
from pfdem.grid import Grid

AMG_SPEEDUP_TARGET = 2.0
"""The AMG step must be at least this much faster than the previous AMG step (RS, cold start,
rtol 1e-8 of ‖b‖)."""

ACCURACY_TARGET = 0.05
"""Largest AMG - LU difference allowed, as a fraction of the time discretisation error."""

AMG_OVER_LU_TARGET = 2.0
"""AMG step / LU step allowed (per step, factorisation excluded)."""

DRIFT_TARGET = 1e-10
"""Relative drift of Σ V c allowed over the AMG steps (with a source)."""


def packing_map(n: int, grain_cells: int = 32, radius: float = 0.48) -> np.ndarray:
    """κ_c of a square packing: 0 in discs of ``radius × grain_cells``, 1 in a 1.5-cell film
    around them, 100 in the pore (a connected network, ~70 % grain cells)."""
    i, j = np.indices((n, n)) + 0.5
    r = np.hypot((i % grain_cells) - grain_cells / 2, (j % grain_cells) - grain_cells / 2)
    edge = radius * grain_cells
    return np.where(r < edge, 0.0, np.where(r < edge + 1.5, 1.0, 100.0))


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


def solve_stepper(solver: DiffusionSolver, c: np.ndarray) -> Callable[[], object]:
    """One implicit step of ``solver`` from ``c`` (Δt = 1, no source), as a timed callable."""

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
