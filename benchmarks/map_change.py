"""CPU time of one κ_c map change of the main job, old assembly against the compiled one.

Runs the main job once (``examples/indentation.toml``, figures off) recording every map given
to the solute solver and the step size of the step after it, then replays those maps
``ROUNDS`` times, alternating in each round:

- old: what ``DiffusionSolver.set_diffusivity`` and the first step's factorisation did before
  issue 11's map-change work: ``diffusion_matrix`` on the whole grid, the submatrix of its
  non-zero diagonal, ``diags(V) - Δt K``, ``rcm_envelope``, the row-by-row envelope factor
  (the tests' reference, ``tests/unit/test_envelope_cholesky.py``) and ``_blocks``;
- new: ``DirectLUSolver.set_diffusivity`` then ``_prepared(dt)`` (the factor the step uses).

Prints the CPU time per change (``time.process_time``, median and minimum over the rounds),
checks that both factors solve one right-hand side to the same bits, and the load average;
then the pieces of both paths (median per change) and, in the main job itself (five warm
runs in this process), this thread's CPU time in each map-change function. Run from the
repository root:

    PYTHONPATH=$PWD/src python benchmarks/map_change.py [ROUNDS]
    PYTHONPATH=<src of any version> python benchmarks/map_change.py --in-run  # that part only
"""

from __future__ import annotations

import logging
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

import pfdem.envelope_cholesky as envelope
import pfdem.scenarios.indentation.scenario as indentation
from pfdem.api import run
from pfdem.diffusion import DiffusionSolver, DirectLUSolver
from pfdem.envelope_cholesky import (
    EnvelopeCholesky,
    _blocks,
    _factor,
    _solve,
)
from pfdem.envelope_order import inverse_order, rcm_envelope
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "unit"))
from test_envelope_cholesky import _factor_row_by_row


def record_maps() -> tuple[Grid, list[np.ndarray], list[float]]:
    """The main job's maps and the step after each (one in-process run)."""
    maps: list[np.ndarray] = []
    steps: list[float] = []
    grids: list[Grid] = []
    set_diffusivity, step = DiffusionSolver.set_diffusivity, DiffusionSolver.step

    def recording_set(self, diffusivity):  # type: ignore[no-untyped-def]
        maps.append(np.array(diffusivity))
        grids.append(self.grid)
        return set_diffusivity(self, diffusivity)

    def recording_step(self, u, dt, *args, **kwargs):  # type: ignore[no-untyped-def]
        if len(steps) < len(maps):
            steps.append(dt)
        return step(self, u, dt, *args, **kwargs)

    DiffusionSolver.set_diffusivity = recording_set  # type: ignore[method-assign]
    DiffusionSolver.step = recording_step  # type: ignore[method-assign]
    try:
        out = os.path.join(tempfile.mkdtemp(), "run")
        run("examples/indentation.toml", out, ["output.figures=false"], progress=False)
        shutil.rmtree(os.path.dirname(out))
    finally:
        DiffusionSolver.set_diffusivity = set_diffusivity  # type: ignore[method-assign]
        DiffusionSolver.step = step  # type: ignore[method-assign]
    return grids[0], maps, steps


def old_change(grid: Grid, kappa: np.ndarray, dt: float) -> tuple:
    """The pre-issue-11 change; returns what its solve needs (``_solve``'s arguments)."""
    matrix = diffusion_matrix(grid, kappa)
    index = np.flatnonzero(matrix.diagonal() != 0.0)
    active = matrix[index][:, index].tocsr()
    system = (sp.diags(grid.cell_volumes.ravel()[index]) - dt * active).tocsr()
    order, first, _ = rcm_envelope(system)
    n = first.size
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.arange(n) - first + 1, out=start[1:])
    values, failed = _factor_row_by_row(
        system.indptr, system.indices, system.data, inverse_order(order), first, start
    )
    assert failed == -1
    return (*_blocks(values, first, start), order)


def new_change(solver: DirectLUSolver, kappa: np.ndarray, dt: float) -> EnvelopeCholesky:
    solver.set_diffusivity(kappa)
    factor = solver._prepared(dt)
    assert isinstance(factor, EnvelopeCholesky)
    return factor


def parts(grid: Grid, maps: list[np.ndarray], steps: list[float], rounds: int) -> None:
    """Median CPU time per change of each piece of the old and the new path."""
    from pfdem.active_matrix import active_diffusion_matrix

    solver = DirectLUSolver(grid)
    volumes = grid.cell_volumes.ravel()
    pieces: dict[str, list[float]] = {}

    def timed(name: str, start: float) -> None:
        pieces.setdefault(name, []).append(time.process_time() - start)

    for _ in range(rounds):
        for kappa, dt in zip(maps, steps, strict=True):
            start = time.process_time()
            matrix = diffusion_matrix(grid, kappa)
            timed("old: diffusion_matrix (full grid)", start)
            start = time.process_time()
            index = np.flatnonzero(matrix.diagonal() != 0.0)
            active = matrix[index][:, index].tocsr()
            timed("old: restrict to the non-zero diagonal", start)
            start = time.process_time()
            (sp.diags(volumes[index]) - dt * active).tocsr()
            timed("old: diags(V) - dt K", start)
            start = time.process_time()
            active_diffusion_matrix(grid, kappa, "harmonic", solver._faces)
            timed("new: active_diffusion_matrix", start)
            start = time.process_time()
            solver.set_diffusivity(kappa)
            timed("new: set_diffusivity (the assembly and its bookkeeping)", start)
            start = time.process_time()
            system = solver._system(dt)
            timed("new: _system (V - dt K)", start)
            start = time.process_time()
            order, first, _ = rcm_envelope(system)
            timed("both: rcm_envelope (SciPy's RCM, first columns)", start)
            position = inverse_order(order)
            n = first.size
            begin = np.zeros(n + 1, dtype=np.int64)
            np.cumsum(np.arange(n) - first + 1, out=begin[1:])
            start = time.process_time()
            _factor_row_by_row(system.indptr, system.indices, system.data, position, first, begin)
            timed("old: the row-by-row factor", start)
            start = time.process_time()
            values, _ = _factor(system.indptr, system.indices, system.data, position, first, begin)
            timed("new: _factor (four rows at a time)", start)
            start = time.process_time()
            _blocks(values, first, begin)
            timed("both: _blocks", start)
    for name, values_ in pieces.items():
        print(f"  {name}: {1e3 * statistics.median(values_):.3f} ms")


def in_run(runs: int = 5) -> None:
    """CPU time per call of the map-change functions inside the main job (warm runs)."""
    spent: dict[str, list[float]] = {}
    originals = []

    def wrap(owner: object, attribute: str, label: str) -> None:
        function = getattr(owner, attribute)
        originals.append((owner, attribute, function))

        def timed(*args, **kwargs):  # type: ignore[no-untyped-def]
            # this thread's CPU only: the run's output writer works in another thread
            start = time.thread_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent.setdefault(label, []).append(time.thread_time() - start)

        setattr(owner, attribute, timed)

    wrap(indentation, "build_zones", "build_zones")
    wrap(indentation, "diffusivity_map", "diffusivity_map")
    wrap(DirectLUSolver, "set_diffusivity", "DirectLUSolver.set_diffusivity")
    wrap(DirectLUSolver, "_prepare", "DirectLUSolver._prepare (system, order, factor)")
    wrap(envelope.EnvelopeCholesky, "__init__", "  of which EnvelopeCholesky()")
    load = os.getloadavg()
    try:
        for k in range(runs + 1):
            out = os.path.join(tempfile.mkdtemp(), "run")
            if k == 1:
                spent.clear()  # the first run loads numba's caches
            run("examples/indentation.toml", out, ["output.figures=false"], progress=False)
            shutil.rmtree(os.path.dirname(out))
    finally:
        for owner, attribute, function in originals:
            setattr(owner, attribute, function)
    print(f"in the main job ({runs} warm runs), load {load} -> {os.getloadavg()}:")
    change = 0.0
    for label, calls in spent.items():
        total = sum(calls) / len(calls) * len(calls) / len(spent["build_zones"])
        if not label.startswith(" "):
            change += total
        print(
            f"  {label}: {len(calls) / runs:.0f} calls per run, median "
            f"{1e3 * statistics.median(calls):.3f} ms, {1e3 * total:.3f} ms per map change"
        )
    print(f"  per map change (the four functions, mean): {1e3 * change:.3f} ms")


def main(rounds: int) -> None:
    logging.disable(logging.WARNING)
    grid, maps, steps = record_maps()
    solver = DirectLUSolver(grid)
    rhs = np.random.default_rng(0).random(grid.size)
    for kappa, dt in zip(maps, steps, strict=True):  # same bits, and warm caches
        old, new = old_change(grid, kappa, dt), new_change(solver, kappa, dt)
        b = rhs[: new.shape[0]]
        assert np.array_equal(_solve(*old, b), new.solve(b))
    times: dict[str, list[float]] = {"old": [], "new": []}
    load = os.getloadavg()
    for _ in range(rounds):
        for name in ("old", "new"):
            start = time.process_time()
            for kappa, dt in zip(maps, steps, strict=True):
                if name == "old":
                    old_change(grid, kappa, dt)
                else:
                    new_change(solver, kappa, dt)
            times[name].append((time.process_time() - start) / len(maps))
    ms = {k: (1e3 * statistics.median(v), 1e3 * min(v)) for k, v in times.items()}
    print(f"{len(maps)} maps, {solver.active_cells} unknowns, load {load} -> {os.getloadavg()}")
    for name, (median, best) in ms.items():
        print(f"{name}: {median:.3f} ms per change (median of {rounds}), min {best:.3f} ms")
    print(f"old / new: {ms['old'][0] / ms['new'][0]:.2f} (medians)")
    print("pieces, median per change:")
    parts(grid, maps, steps, max(rounds // 4, 3))
    in_run()


if __name__ == "__main__":
    if "--in-run" in sys.argv:  # this part alone also runs on older code (main)
        logging.disable(logging.WARNING)
        in_run()
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
