"""Algebraic multigrid V-cycle and the conjugate-gradient solve of the AMG diffusion path.

The system is ``A x = b`` with ``A = D - θΔt K``: ``D = diag(m)`` the mass term (cell volumes,
or ``V(1 + a)`` with a linear sink) and ``-K`` symmetric positive semi-definite, so ``A ≥ D``
in the energy sense. That gives a computable bound on the error of any iterate ``x``,

    ‖x - x*‖_D ≤ ‖b - A x‖_{D⁻¹},        ‖v‖_D² = Σ m v²,  ‖r‖_{D⁻¹}² = Σ r²/m,

(``eᵀDe ≤ eᵀAe = rᵀA⁻¹r ≤ rᵀD⁻¹r``), i.e. a volume-weighted L2 norm of the solution error in
the field's own unit. :func:`conjugate_gradient` stops when that bound is below ``tolerance``
times the step's diffusive change ``‖x - x₀‖_D`` (``x₀ = b/m``, the step without diffusion),
so the accuracy asked for is relative to what the step does, whatever constant offset the field
carries, and independent of the starting guess. The time loop starts from the previous step's
change extrapolated (:class:`pfdem.diffusion.AMGSolver`), where one or two V-cycles per step
are usually enough.

The preconditioner is one V-cycle of a smoothed-aggregation hierarchy (pyamg) with a single
forward Gauss-Seidel sweep before and a single backward sweep after the coarse correction (the
pair is symmetric, so CG applies), and the coarsest level (at most :data:`MAX_COARSE`
unknowns) solved by sparse LU. Measured on the 512² packing map (``pfdem bench --only
diffusion_solve``, docs/performance.md): 3 levels, operator complexity 1.37; one cycle took
about a third of pyamg's default Ruge-Stüben cycle (9 levels, symmetric sweeps, pseudo-inverse
on the coarsest level) when the two were compared during development.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray


class LinearSolverError(RuntimeError):
    """The implicit solve failed (no convergence or a singular system); re-exported by
    :mod:`pfdem.diffusion`."""


MAX_COARSE = 2000
"""Largest coarsest level of the hierarchy, solved directly by sparse LU [unknowns]."""

RESIDUAL_FLOOR = 1e-12
"""The iteration also stops once ``‖r‖_{D⁻¹} ≤ RESIDUAL_FLOOR ‖b‖_{D⁻¹}`` (round-off level of
the residual of a field with a large offset; the tightest rule before issue 11's change)."""


class VCyclePreconditioner:
    """One smoothed-aggregation V-cycle ``z = M⁻¹ r`` for a symmetric M-matrix ``A``.

    Parameters
    ----------
    system
        ``A`` (CSR, symmetric positive definite).
    max_coarse
        Largest coarsest level, solved by sparse LU [unknowns].
    """

    def __init__(self, system: sp.csr_matrix, max_coarse: int = MAX_COARSE) -> None:
        import pyamg

        # Jacobi-smoothed prolongation weighted by a local (Gershgorin) bound of ρ(D⁻¹A):
        # no eigenvalue iteration in the setup (0.55 s against 0.7 s at 512², same cycles)
        hierarchy = pyamg.smoothed_aggregation_solver(
            system, max_coarse=max_coarse, smooth=("jacobi", {"weighting": "local"})
        )
        self.levels = hierarchy.levels
        for level in self.levels:  # pyamg keeps 1×1-block BSR; its CSR kernels are faster
            level.A = sp.csr_matrix(level.A)
            if hasattr(level, "P"):
                level.P, level.R = sp.csr_matrix(level.P), sp.csr_matrix(level.R)
        self.operator_complexity = float(hierarchy.operator_complexity())
        self._coarse = spla.splu(sp.csc_matrix(self.levels[-1].A))

    @property
    def level_sizes(self) -> list[int]:
        """Unknowns per level, finest first."""
        return [int(level.A.shape[0]) for level in self.levels]

    @property
    def stored_bytes(self) -> int:
        """Memory of the hierarchy's operators, transfers and coarse factor (16 B a nonzero)."""
        nonzeros = sum(level.A.nnz for level in self.levels)
        nonzeros += sum(level.P.nnz + level.R.nnz for level in self.levels[:-1])
        nonzeros += self._coarse.L.nnz + self._coarse.U.nnz
        return 16 * int(nonzeros)

    def __call__(self, residual: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._cycle(0, residual)

    def _cycle(self, depth: int, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        from pyamg.relaxation.relaxation import gauss_seidel

        if depth == len(self.levels) - 1:
            return np.asarray(self._coarse.solve(rhs))
        level = self.levels[depth]
        x = np.zeros_like(rhs)
        gauss_seidel(level.A, x, rhs, iterations=1, sweep="forward")
        x += level.P @ self._cycle(depth + 1, level.R @ (rhs - level.A @ x))
        gauss_seidel(level.A, x, rhs, iterations=1, sweep="backward")
        return x


@numba.njit(cache=True)
def _update(
    x: NDArray[np.float64],
    residual: NDArray[np.float64],
    direction: NDArray[np.float64],
    q: NDArray[np.float64],
    alpha: float,
    mass: NDArray[np.float64],
    unchanged: NDArray[np.float64],
) -> tuple[float, float]:
    """``x += α p``, ``r -= α q`` in one pass; returns ``‖r‖²_{D⁻¹}`` and ``‖x - x₀‖²_D``."""
    bound = 0.0
    change = 0.0
    for i in range(x.size):
        x[i] += alpha * direction[i]
        residual[i] -= alpha * q[i]
        bound += residual[i] * residual[i] / mass[i]
        d = x[i] - unchanged[i]
        change += mass[i] * d * d
    return bound, change


def conjugate_gradient(
    system: sp.csr_matrix,
    rhs: NDArray[np.float64],
    mass: NDArray[np.float64],
    guess: NDArray[np.float64],
    preconditioner: Any,
    tolerance: float,
    max_iterations: int = 500,
) -> tuple[NDArray[np.float64], int]:
    """Preconditioned CG for ``A x = b`` stopped on the step's change (module docstring).

    Stops after at least one iteration (unless the guess is exact) when
    ``‖r‖_{D⁻¹} ≤ tolerance ‖x - b/m‖_D`` or ``‖r‖_{D⁻¹} ≤ RESIDUAL_FLOOR ‖b‖_{D⁻¹}``.
    Returns the iterate and the iteration count; ``max_iterations`` without meeting the rule
    returns the count ``max_iterations + 1``.

    Parameters
    ----------
    system, rhs
        ``A`` and ``b``.
    mass
        ``m``, the diagonal mass term of ``A`` (``A - diag(m)`` negative semi-definite).
    guess
        Starting iterate (any; it changes the cost, not the rule).
    preconditioner
        Callable ``r -> M⁻¹ r``, symmetric positive definite.
    tolerance
        Relative accuracy asked of the step's change (dimensionless).
    """
    unchanged = rhs / mass
    floor = RESIDUAL_FLOOR * float(np.sqrt(np.dot(rhs, unchanged)))
    x = np.array(guess, dtype=float)
    residual = rhs - system @ x
    z = preconditioner(residual)
    direction = z.copy()
    rz = float(residual @ z)
    if rz == 0.0:  # the guess solves the system exactly
        return x, 0
    for iteration in range(1, max_iterations + 1):
        q = system @ direction
        alpha = rz / float(direction @ q)
        bound2, change2 = _update(x, residual, direction, q, alpha, mass, unchanged)
        if math.sqrt(bound2) <= max(tolerance * math.sqrt(change2), floor):
            return x, iteration
        z = preconditioner(residual)
        rz_next = float(residual @ z)
        direction *= rz_next / rz
        direction += z
        rz = rz_next
    return x, max_iterations + 1


def extrapolated_guess(
    unchanged: NDArray[np.float64], changes: list[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """Start of a Krylov solve: ``u⁰ + Δs`` (``unchanged``) plus the diffusive change
    extrapolated from the last two steps (``2d₋₁ - d₋₂``; ``d₋₁`` after one step, nothing
    before). Only a guess: the stopping rule does not depend on it."""
    if len(changes) >= 2:
        return unchanged + (2.0 * changes[-1] - changes[-2])
    if changes:
        return unchanged + changes[-1]
    return unchanged


def exact_balance(
    solution: NDArray[np.float64], rhs: NDArray[np.float64], mass: NDArray[np.float64]
) -> NDArray[np.float64]:
    """An iterate with ``Σ mass x = Σ rhs`` exactly: ``1ᵀK = 0`` on the diffusive block, so the
    exact solution has that balance; the iteration's shortfall is spread uniformly."""
    shortfall = float(np.sum(rhs) - np.dot(mass, solution))
    return solution + shortfall / float(np.sum(mass))
