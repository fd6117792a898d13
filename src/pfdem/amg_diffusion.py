"""The AMG-preconditioned CG solve of :class:`pfdem.diffusion.AMGSolver` (its linear solver).

Each backward-Euler / theta step solves ``A x = b``, ``A = D - θΔt K`` (``D = diag(m)``: the
cell volumes ``V`` [length³, internal units], or ``V(1 + a)`` with a linear sink ``a``
[dimensionless]). The preconditioner is a smoothed-aggregation V-cycle
(:class:`pfdem.multigrid.VCyclePreconditioner`), built once per step size and reused. CG stops
when its error bound ``‖x - x*‖_D ≤ ‖b - A x‖_{D⁻¹}`` is below ``tolerance`` times the step's
diffusive change ``‖x - b/m‖_D`` (:func:`pfdem.multigrid.conjugate_gradient`); it starts from
``x₀ = b/m = u⁰ + Δs`` plus the diffusive change extrapolated from the last two steps at this
Δt (a warm start: in a time loop that change varies slowly, and one or two V-cycles per step
are usually enough). The warm start is only a guess: the stopping rule does not depend on it.
The balance is then made exact (the shortfall of ``Σ m x`` against ``Σ b`` is spread uniformly
over the system, :func:`pfdem.multigrid.exact_balance`), so ``Σ V u`` is conserved to
round-off whatever the tolerance.

A mixin: :class:`pfdem.diffusion.AMGSolver` combines it with the theta-scheme of
:class:`pfdem.diffusion.DiffusionSolver` (this module sits below :mod:`pfdem.diffusion`, which
imports it, so it names the base class's methods it calls only for type checking).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pfdem.blas_threads import limited_blas_threads
from pfdem.lagged_factor import ShiftedMatrix
from pfdem.multigrid import (
    LinearSolverError,
    conjugate_gradient,
    exact_balance,
    extrapolated_guess,
)


class AMGConjugateGradient:
    """``_prepare`` / ``_prepare_reactive`` / ``_solve`` of the AMG diffusion solver (module
    doc); ``tolerance`` is relative to the step's diffusive change, in (0, 1)."""

    max_iterations: ClassVar[int] = 500
    tolerance: float
    last_iterations: int

    if TYPE_CHECKING:

        def _prepared(self, dt: float) -> Any: ...
        def _reactive_system(self, dt: float, mass: NDArray[np.float64]) -> ShiftedMatrix: ...

    def _prepare(self, system: sp.csr_matrix) -> Any:
        from pfdem.multigrid import VCyclePreconditioner

        # the last two diffusive changes of the plain (False) and reactive (True) solves at Δt
        history: dict[bool, list[NDArray[np.float64]]] = {False: [], True: []}
        with limited_blas_threads(1):
            preconditioner = VCyclePreconditioner(system)
        return system, preconditioner, history, False

    def _prepare_reactive(
        self, dt: float, reaction: NDArray[np.float64], mass: NDArray[np.float64]
    ) -> Any:
        _, preconditioner, history, _ = self._prepared(dt)
        return self._reactive_system(dt, mass), preconditioner, history, True

    def _solve(
        self, prepared: Any, rhs: NDArray[np.float64], mass: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        system, preconditioner, history, reactive = prepared
        unchanged = rhs / mass
        changes = history[reactive]
        solution, iterations = conjugate_gradient(
            system,
            rhs,
            mass,
            extrapolated_guess(unchanged, changes),
            preconditioner,
            self.tolerance,
            self.max_iterations,
        )
        self.last_iterations = iterations
        if iterations > self.max_iterations:
            raise LinearSolverError(
                f"AMG-CG did not reach tolerance {self.tolerance:g} of the step's change in "
                f"{self.max_iterations} iterations"
            )
        solution = exact_balance(solution, rhs, mass)
        changes.append(solution - unchanged)
        del changes[:-2]
        return solution
