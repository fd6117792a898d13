"""The main job with the explicit and the semi-implicit Allen-Cahn scheme, alternated in one
process: CPU of the stepping loop, steps, rate, and the reactive solve's CG iterations.

Cost: ~3 s a round on 2 idle cores (more with ``--old-solve``, ~6 s). Run from the repository:

    python examples/semi_implicit_main_job.py --rounds 8 --old-solve
    python examples/semi_implicit_main_job.py --rates       # tolerances and half-step runs

``--old-solve`` adds the semi-implicit run with the reactive solve before issue 11's lagged
factor (CG to rtol 1e-12 preconditioned by the factor of the a = 0 system, assembled each
step), kept here only as the baseline of docs/performance.md ("The reactive solve: a lagged
factor"). ``--rates`` runs each variant once: the solve's tolerance, and every step limit halved
(``numerics.stability_safety=0.4``, ``numerics.max_eta_change=0.025``, two steps per
evacuation period).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import pfdem
from pfdem.diffusion import DirectLUSolver
from pfdem.driver.simulation import Simulation
from pfdem.scenarios.indentation import scenario as indentation

NEW_PREPARE, NEW_SOLVE = DirectLUSolver._prepare_reactive, DirectLUSolver._solve
ITERATIONS: list[int] = []
LOOP_CPU = [0.0]


def _old_prepare(self: DirectLUSolver, dt: float, reaction: Any, mass: Any) -> Any:
    system = (sp.diags(mass) - (self.theta * dt) * self._active_matrix).tocsr()
    return "old", system, self._prepared(dt)


def _counting_solve(self: DirectLUSolver, prepared: Any, rhs: Any, mass: Any) -> Any:
    if not (isinstance(prepared, tuple) and isinstance(prepared[0], str)):
        solution = NEW_SOLVE(self, prepared, rhs, mass)
        if isinstance(prepared, tuple):
            ITERATIONS.append(self.last_iterations)
        return solution
    _, system, factor = prepared  # the solve before the lagged factor
    count = [0]
    solution, _ = spla.cg(
        system,
        rhs,
        x0=factor.solve(rhs),
        rtol=1e-12,
        atol=0.0,
        M=spla.LinearOperator(system.shape, matvec=factor.solve),
        maxiter=200,
        callback=lambda _: count.__setitem__(0, count[0] + 1),
    )
    ITERATIONS.append(count[0])
    shortfall = float(np.sum(rhs) - np.dot(mass, solution))
    return np.asarray(solution + shortfall / float(np.sum(mass)))


def _timed_loop(original: Callable[..., str]) -> Callable[..., str]:
    def loop(self: Simulation, fresh: bool) -> str:
        start = time.process_time()
        try:
            return original(self, fresh)
        finally:
            LOOP_CPU[0] += time.process_time() - start

    return loop


def run(
    scheme: str,
    out: Path,
    old_solve: bool = False,
    tolerance: float | None = None,
    overrides: tuple[str, ...] = (),
    steps_per_period: float = 1.0,
) -> dict[str, Any]:
    """One main job; returns its summary with the loop CPU and the CG iterations."""
    DirectLUSolver._prepare_reactive = _old_prepare if old_solve else NEW_PREPARE  # type: ignore[method-assign]
    default_tolerance = DirectLUSolver.reactive_tolerance
    if tolerance is not None:
        DirectLUSolver.reactive_tolerance = tolerance
    indentation.STEPS_PER_EVACUATION = steps_per_period
    ITERATIONS.clear()
    LOOP_CPU[0] = 0.0
    try:
        pfdem.run(
            "examples/indentation.toml",
            out,
            ["output.figures=false", f'numerics.allen_cahn_scheme="{scheme}"', *overrides],
            force=True,
            progress=False,
        )
    finally:
        DirectLUSolver.reactive_tolerance = default_tolerance
        indentation.STEPS_PER_EVACUATION = 1.0
    summary = json.loads((out / "summary.json").read_text())
    summary["loop_cpu_s"] = LOOP_CPU[0]
    summary["cg_iterations_mean"] = float(np.mean(ITERATIONS)) if ITERATIONS else 0.0
    return summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--old-solve", action="store_true")
    parser.add_argument("--rates", action="store_true")
    args = parser.parse_args()
    DirectLUSolver._solve = _counting_solve  # type: ignore[method-assign]
    Simulation._step_to_end = _timed_loop(Simulation._step_to_end)  # type: ignore[method-assign]
    out = Path(tempfile.mkdtemp(prefix="pfdem-semi-"))
    variants: list[tuple[str, dict[str, Any]]] = [
        ("explicit", {"scheme": "explicit"}),
        ("semi_implicit", {"scheme": "semi_implicit"}),
    ]
    if args.old_solve:
        variants.insert(
            1, ("semi_implicit, old solve", {"scheme": "semi_implicit", "old_solve": True})
        )
    if args.rates:
        half = {
            "overrides": ("numerics.stability_safety=0.4", "numerics.max_eta_change=0.025"),
            "steps_per_period": 2.0,
        }
        variants += [
            ("semi_implicit, tol 1e-2", {"scheme": "semi_implicit", "tolerance": 1e-2}),
            ("semi_implicit, tol 1e-4", {"scheme": "semi_implicit", "tolerance": 1e-4}),
            ("explicit, half step", {"scheme": "explicit", **half}),
            ("semi_implicit, half step", {"scheme": "semi_implicit", **half}),
        ]
    rounds = 1 if args.rates else args.rounds
    loops: dict[str, list[float]] = {name: [] for name, _ in variants}
    for _ in range(rounds):
        for name, options in variants:
            summary = run(out=out / "run", **options)
            loops[name].append(summary["loop_cpu_s"])
            print(
                f"{name:28s} loop CPU {summary['loop_cpu_s']:6.3f} s  steps {summary['steps']:5d}  "
                f"rate {summary['rate_m_per_s']!r}  "
                f"CG its/step {summary['cg_iterations_mean']:.2f}  "
                f"load {os.getloadavg()[0]:.2f}",
                flush=True,
            )
    reference = loops["explicit"]
    for name, values in loops.items():
        ratios = [v / e for v, e in zip(values, reference, strict=True)]
        print(
            f"{name:28s} loop CPU median {statistics.median(values):.3f} s, "
            f"median ratio to explicit {statistics.median(ratios):.3f}"
        )


if __name__ == "__main__":
    main()
