"""pfdem's step time against its floor in the peers' problems, measured in the same run.

A step cannot take less than the larger of two lower bounds (a roofline,
:func:`pfdem.bench.timing.roofline`):

- memory traffic: the bytes it must move at least, at the copy rate of an array of that size
  (:func:`pfdem.bench.timing.copy_bandwidth_bytes_per_s`: a small grid gets its cache's rate);
- arithmetic: its floating-point operations at one core's measured multiply-add rate
  (:func:`pfdem.bench.timing.flop_rate_per_s`; these steps run on one thread).

:func:`bm7_floor` does it for the explicit PFHub BM7 run of the peers' first problem and
:func:`coupled_floor` for the reduced indentation problem of the third (the stiff diffusion of
the second has :func:`pfdem.bench.peers.stiff_floor`: a back-substitution reads its factor).
``step_over_floor`` is the measured step over the floor: 1 is the floor itself; what is above
it is latency (branches, a division per cell, dependent sweeps), not traffic or arithmetic.
"""

from __future__ import annotations

import math
import os
import time
from typing import Any

from pfdem.bench.timing import roofline

BM7_FLOPS_PER_CELL = 35
"""Floating-point operations per cell and step of the explicit BM7 run
(:func:`pfdem.verification.pfhub_bm7_kernels.explicit_run`): the 5-point Laplacian 11
(4 differences, 4 weights, 3 sums), the double well 6, the update 5 (κ∇², - well, + S, × Δt,
η +), the source's recurrence 1 and its tanh and sech² 12 (the division counted once)."""


def _best_s(fn: Any, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _with_step(floor: dict[str, Any], step: float, steps: int, cells: int) -> dict[str, Any]:
    return {
        "cells": cells,
        "steps": steps,
        "step_s": step,
        **floor,
        "step_over_floor": step / floor["floor_step_s"],
    }


def bm7_floor(nx: int, end_time: float, repeat: int = 5) -> dict[str, Any]:
    """pfdem's explicit BM7 step on ``nx × nx/2`` (best run of ``repeat`` to ``end_time``,
    per step: the run's exact-solution start and error pass are spread over its steps)
    against its floor: read η, write η¹ (2 doubles per cell) and
    :data:`BM7_FLOPS_PER_CELL`."""
    from pfdem.verification.pfhub_bm7 import explicit_steps, l2_error

    steps = explicit_steps(nx, end_time)
    cells = nx * (nx // 2)
    l2_error(nx, end_time)  # compiled kernels loaded
    step = _best_s(lambda: l2_error(nx, end_time), repeat) / steps
    floor = roofline(2 * cells * 8, BM7_FLOPS_PER_CELL * cells)
    return _with_step(floor, step, steps, cells)


def coupled_floor(problem: Any, repeat: int = 3) -> dict[str, Any]:
    """pfdem's step of the reduced coupled problem (:func:`pfdem.bench.peer_models
    .coupled_pfdem`: best run of ``repeat``, per step, the model's set-up and one
    factorisation spread over its steps) against its floor: the fused pass reads η, c and
    a_s and writes η¹ and the source (5 doubles per cell, one phase), the solute solve reads
    its factor twice (forward and backward; envelope Cholesky: its values, SuperLU:
    nnz(L+U) × 16 B once) and does 2 multiply-adds per stored entry; the fused flops are
    those of :func:`pfdem.bench.phasefield.allen_cahn_benchmark` for one phase."""
    from pfdem.bench import peer_models as pm
    from pfdem.bench.phasefield import FLOPS_PER_CELL, FLOPS_PER_PHASE_CELL
    from pfdem.diffusion import make_diffusion_solver

    run = pm.coupled_pfdem(problem)
    step = _best_s(run, repeat) / problem.steps
    solver = make_diffusion_solver("lu", problem.grid)
    solver.set_diffusivity(problem.diffusivity)
    factor = solver._prepared(problem.dt)
    if hasattr(factor, "L"):
        entries = factor.L.nnz + factor.U.nnz
        factor_bytes = 16 * entries
    else:
        entries = 2 * factor.nnz
        factor_bytes = 8 * entries
    cells = int(problem.grid.size)
    bytes_moved = 5 * cells * 8 + factor_bytes
    flops = (FLOPS_PER_PHASE_CELL + FLOPS_PER_CELL) * cells + 2 * entries
    floor = roofline(bytes_moved, flops)
    return {
        **_with_step(floor, step, problem.steps, cells),
        "solve_unknowns": solver.active_cells,
        "factor_entries_read": entries,
    }


def floors_of_peer_problems(quick: bool = False) -> dict[str, Any]:
    """:func:`bm7_floor` at the BM7 resolutions of the peers' run and :func:`coupled_floor`
    of its coupled problem (pfdem alone: no peer needed)."""
    from pfdem.bench import peer_models as pm

    resolutions, end_time = ([16, 24, 32], 0.5) if quick else ([64, 96, 128], 8.0)
    return {
        "bm7_explicit": {str(nx): bm7_floor(nx, end_time) for nx in resolutions},
        "coupled": coupled_floor(pm.coupled_problem(quick)),
        "load_average_1min": os.getloadavg()[0],
    }
