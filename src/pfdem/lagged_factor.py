"""Preconditioner of the reactive diffusion solve: the factor of a lagged reaction.

The semi-implicit Allen-Cahn scheme (:mod:`pfdem.phasefield.model`) solves, every step,

    A x = b,   A = diag(V(1 + a)) + Δt L,   L = -θK (positive semi-definite),

with a reaction ``a ≥ 0`` (the η-c exchange, ``a = βΔt k Σ_j 6η_j(1-η_j)``) that changes from
step to step as the front moves. A factorisation of ``A`` each step is a direct solve but costs
several back-substitutions; the factor of the system of an earlier step, with its reaction
``a'`` and step ``Δt'``, ``M = diag(V(1 + a')) + Δt' L``, is an almost exact preconditioner.
Its quality is known before the solve: ``A - λM = diag(V((1+a) - λ(1+a'))) + (Δt - λΔt') L``
is positive semi-definite for ``λ ≤ min(r, ρ_min)`` and negative semi-definite for
``λ ≥ max(r, ρ_max)``, with ``ρ_i = (1 + a_i)/(1 + a'_i)`` and ``r = Δt/Δt'``. Hence

    λ(M⁻¹A) ⊂ [min(r, ρ_min), max(r, ρ_max)],   κ(M⁻¹A) ≤ drift = max(r, ρ_max)/min(r, ρ_min),

and preconditioned CG reduces the error's energy norm by at least
``(√drift - 1)/(√drift + 1)`` per iteration (0.10 at drift 1.5).

Rule (:class:`LaggedFactors`): of the last few factors (one diffusivity map), the most
recently used one whose drift is at most ``drift_limit`` preconditions the solve; when none
is, the current system is factorised first. Within a solve that has not converged after
``iteration_limit`` iterations (the drift is a bound; the count is what is paid) the current
system is factorised too and the solve continues from its iterate with that exact factor, so
one more iteration ends it. Measured on the main job (docs/performance.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pfdem.multigrid import conjugate_gradient


def reaction_drift(
    reaction: NDArray[np.float64],
    lagged: NDArray[np.float64],
    step_ratio: float = 1.0,
) -> float:
    """``max(r, ρ_max)/min(r, ρ_min)`` with ``ρ = (1 + a)/(1 + a')`` and ``r = Δt/Δt'``: the
    bound on the condition number of ``M⁻¹A`` (module docstring); 1 when ``a = a'``, ``r = 1``."""
    ratio = (1.0 + reaction) / (1.0 + lagged)
    return max(step_ratio, float(ratio.max())) / min(step_ratio, float(ratio.min()))


@numba.njit(cache=True)
def _shifted_matvec(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    data: NDArray[np.float64],
    scale: float,
    diagonal: NDArray[np.float64],
    x: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``scale B x + diagonal * x`` in one pass over the CSR rows of ``B``."""
    n = indptr.size - 1
    y = np.empty(n)
    for i in range(n):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += data[p] * x[indices[p]]
        y[i] = scale * s + diagonal[i] * x[i]
    return y


@numba.njit(cache=True)
def _shifted_data(
    data: NDArray[np.float64],
    scale: float,
    positions: NDArray[np.intp],
    diagonal: NDArray[np.float64],
) -> NDArray[np.float64]:
    """``scale * data``, then ``diagonal[i]`` added at ``positions[i]`` (in one pass each)."""
    out = np.empty(data.size)
    for p in range(data.size):
        out[p] = scale * data[p]
    for i in range(positions.size):
        out[positions[i]] += diagonal[i]
    return out


@numba.njit(cache=True)
def reactive_right_hand_side(
    u: NDArray[np.float64],
    increment: NDArray[np.float64],
    reaction: NDArray[np.float64],
    index: NDArray[np.intp],
    volumes: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One pass before a reactive backward-Euler solve: ``(u + Δs)/(1 + a)`` everywhere (the
    exact step of the cells outside the system), and on the system's cells ``index`` (volumes
    ``V``) the right-hand side ``V(u + Δs)``, the reaction ``a`` and the mass ``V(1 + a)``."""
    updated = np.empty(u.size)
    for i in range(u.size):
        updated[i] = (u[i] + increment[i]) / (1.0 + reaction[i])
    rhs = np.empty(index.size)
    active = np.empty(index.size)
    mass = np.empty(index.size)
    for k in range(index.size):
        cell = index[k]
        rhs[k] = volumes[k] * (u[cell] + increment[cell])
        active[k] = reaction[cell]
        mass[k] = volumes[k] * (1.0 + reaction[cell])
    return updated, rhs, active, mass


@numba.njit(cache=True)
def scatter_solution(
    updated: NDArray[np.float64], index: NDArray[np.intp], solution: NDArray[np.float64]
) -> bool:
    """``updated[index] = solution``; whether the solution is finite."""
    finite = True
    for k in range(index.size):
        finite = finite and math.isfinite(solution[k])
        updated[index[k]] = solution[k]
    return finite


class ShiftedMatrix:
    """``scale B + diag(d)`` for a square CSR matrix ``B`` that stores its whole diagonal:
    products in one compiled pass without forming the sum (what CG needs each step), the sum
    itself on demand (what a factorisation needs). The reactive system is
    ``-θΔt K + diag(V(1 + a))``.

    Parameters
    ----------
    base : ``B`` (CSR, square)
    scale : the factor of ``B``
    diagonal : ``d``, per row
    positions : positions of the diagonal entries in ``base.data``, row by row
    """

    def __init__(
        self,
        base: sp.csr_matrix,
        scale: float,
        diagonal: NDArray[np.float64],
        positions: NDArray[np.intp],
    ) -> None:
        n = base.shape[0]
        if base.shape != (n, n) or positions.size != n or diagonal.shape != (n,):
            raise ValueError(
                f"positions ({positions.size}) and diagonal {diagonal.shape} must have one "
                f"entry per row of the square {base.shape} matrix"
            )
        self.base = base
        self.scale = float(scale)
        self.diagonal = np.ascontiguousarray(diagonal, dtype=np.float64)
        self.positions = positions
        self.shape = base.shape

    def __matmul__(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        base = self.base
        return _shifted_matvec(
            base.indptr,
            base.indices,
            base.data,
            self.scale,
            self.diagonal,
            np.ascontiguousarray(x, dtype=np.float64),
        )

    def tocsr(self) -> sp.csr_matrix:
        """The sum as a CSR matrix with the pattern of ``base`` (entry by entry
        ``scale B_ij``, plus ``d_i`` on the diagonal)."""
        data = _shifted_data(
            np.asarray(self.base.data, dtype=np.float64), self.scale, self.positions, self.diagonal
        )
        return sp.csr_matrix((data, self.base.indices, self.base.indptr), shape=self.shape)


@dataclass
class LaggedFactor:
    """A factorisation of the reactive system of step ``dt`` with reaction ``reaction``.

    Attributes
    ----------
    factor : any object with ``solve(rhs)`` (``M⁻¹ rhs``)
    dt : its step size ``Δt'``
    reaction : its reaction ``a'`` per unknown of the system
    """

    factor: Any
    dt: float
    reaction: NDArray[np.float64]

    def drift(self, dt: float, reaction: NDArray[np.float64]) -> float:
        """:func:`reaction_drift` of this factor for the system of ``dt`` and ``reaction``
        (infinite when the systems differ in size)."""
        if reaction.shape != self.reaction.shape:
            return math.inf
        return reaction_drift(reaction, self.reaction, dt / self.dt)


class LaggedFactors:
    """The last few lagged factors of one diffusivity map, chosen and renewed by the drift rule.

    Parameters
    ----------
    size : factors kept (e.g. for steps alternating between two sizes)
    drift_limit : factorise before a solve when the best kept factor's drift exceeds it (> 1)
    iteration_limit : factorise within a solve that has not converged after this many
        iterations (≥ 1; the caller continues from its iterate with the new factor)
    """

    def __init__(self, size: int, drift_limit: float, iteration_limit: int) -> None:
        if size < 1:
            raise ValueError(f"size must be >= 1, got {size}")
        if not drift_limit > 1.0:
            raise ValueError(f"drift_limit must be > 1, got {drift_limit}")
        if iteration_limit < 1:
            raise ValueError(f"iteration_limit must be >= 1, got {iteration_limit}")
        self.size = size
        self.drift_limit = drift_limit
        self.iteration_limit = iteration_limit
        self.factorisations = 0
        self._factors: list[LaggedFactor] = []

    def clear(self) -> None:
        """Drop every factor (a new diffusivity map)."""
        self._factors.clear()

    def factor_for(
        self,
        dt: float,
        reaction: NDArray[np.float64],
        factorise: Callable[[], Any],
        fresh: bool = False,
    ) -> LaggedFactor:
        """The factor to precondition the system of ``dt`` and ``reaction``: the most recently
        used kept one whose drift is within the limit, or ``factorise()`` of the current system
        when none is or ``fresh`` is set (the iteration rule)."""
        best = None
        if not fresh:
            for position in range(len(self._factors) - 1, -1, -1):
                if self._factors[position].drift(dt, reaction) <= self.drift_limit:
                    best = self._factors.pop(position)
                    break
        if best is None:
            best = LaggedFactor(factorise(), dt, np.array(reaction, dtype=float))
            self.factorisations += 1
        self._factors.append(best)  # most recently used last
        del self._factors[: -self.size]
        return best


def lagged_solve(
    system: ShiftedMatrix,
    rhs: NDArray[np.float64],
    mass: NDArray[np.float64],
    guess: NDArray[np.float64],
    lagged: LaggedFactor,
    refresh: Callable[[], LaggedFactor],
    tolerance: float,
    iteration_limit: int,
    max_iterations: int,
) -> tuple[NDArray[np.float64], int]:
    """CG preconditioned by ``lagged`` (:func:`pfdem.multigrid.conjugate_gradient`, stopped at
    ``tolerance`` of the step's change); not converged after ``iteration_limit`` iterations,
    it continues from its iterate with ``refresh()``, the exact factor of this system.
    Returns the iterate and the iterations in all (more than ``iteration_limit +
    max_iterations``: not converged)."""
    solution, iterations = conjugate_gradient(
        system, rhs, mass, guess, lagged.factor.solve, tolerance, iteration_limit
    )
    if iterations > iteration_limit:
        solution, more = conjugate_gradient(
            system, rhs, mass, solution, refresh().factor.solve, tolerance, max_iterations
        )
        iterations = iteration_limit + more
    return solution, iterations
