"""Implicit diffusion step behind one interface: direct sparse LU or AMG-preconditioned CG.

The theta-scheme for ``∂u/∂t = ∇·(D ∇u) + s`` on a finite-volume grid is

    (V - θ Δt K) u¹ = V u⁰ + (1-θ) Δt K u⁰ + V Δs,

with ``V`` the cell volumes, ``K`` the conservative diffusion matrix of
:func:`pfdem.operators.diffusion_matrix` and ``Δs`` the source integrated over the step.
``θ = 1`` is backward Euler (L-stable; the default, since the pore/film contrast makes the
problem very stiff), ``θ = 1/2`` Crank-Nicolson. Because ``1ᵀK = 0`` the scheme conserves
``Σ V u`` up to the linear solver's residual: exactly (round-off) for LU; for CG the residual's
sum is put back on the cells where ``D > 0`` so the balance also holds to round-off.

Factorisations (LU) and hierarchies (AMG) are built once per diffusivity map and time step and
reused; a small cache keeps the last few step sizes so that an occasional shortened step
(to land on an output time) does not throw the main factorisation away.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import OrderedDict
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pfdem.grid import Grid
from pfdem.operators import FACE_MEANS, diffusion_matrix


class LinearSolverError(RuntimeError):
    """The implicit solve failed (no convergence or a singular system)."""


class DiffusionSolver(ABC):
    """Implicit theta-scheme diffusion on a fixed grid; subclasses choose the linear solver."""

    name: ClassVar[str]
    registry: ClassVar[dict[str, type[DiffusionSolver]]] = {}
    cache_size: ClassVar[int] = 3
    face_mean: str = "harmonic"
    """Face-averaging rule of the diffusion matrix (:data:`pfdem.operators.FACE_MEANS`)."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        DiffusionSolver.registry[cls.name] = cls

    def __init__(self, grid: Grid, theta: float = 1.0) -> None:
        if not 0.5 <= theta <= 1.0:
            raise ValueError(f"theta must be in [0.5, 1], got {theta}")
        self.grid = grid
        self.theta = theta
        self.volumes = grid.cell_volumes.ravel()
        self._matrix: sp.csr_matrix | None = None
        self._active: NDArray[np.bool_] | None = None
        self._cache: OrderedDict[float, Any] = OrderedDict()
        self.factorisations = 0

    def set_diffusivity(self, diffusivity: NDArray[np.float64]) -> None:
        """Assemble ``K`` for a new diffusivity map (drops cached factorisations)."""
        self._matrix = diffusion_matrix(self.grid, diffusivity, self.face_mean)
        self._active = (diffusivity > 0).ravel()
        self._cache.clear()

    @property
    def matrix(self) -> sp.csr_matrix:
        if self._matrix is None:
            raise RuntimeError("set_diffusivity must be called before solving")
        return self._matrix

    def _system(self, dt: float) -> sp.csr_matrix:
        return (sp.diags(self.volumes) - (self.theta * dt) * self.matrix).tocsr()

    def _prepared(self, dt: float) -> Any:
        if dt in self._cache:
            self._cache.move_to_end(dt)
            return self._cache[dt]
        prepared = self._prepare(self._system(dt))
        self.factorisations += 1
        self._cache[dt] = prepared
        while len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return prepared

    def step(
        self,
        u: NDArray[np.float64],
        dt: float,
        source_increment: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Advance ``u`` by ``dt``; ``source_increment`` is ``∫ s dt`` over the step per cell."""
        flat = u.ravel()
        rhs = self.volumes * flat
        if self.theta < 1.0:
            rhs = rhs + (1.0 - self.theta) * dt * (self.matrix @ flat)
        if source_increment is not None:
            rhs = rhs + self.volumes * source_increment.ravel()
        solution = self._solve(self._prepared(dt), rhs, dt)
        if not np.all(np.isfinite(solution)):
            raise LinearSolverError(f"{self.name} diffusion solve returned non-finite values")
        return solution.reshape(u.shape)

    @abstractmethod
    def _prepare(self, system: sp.csr_matrix) -> Any: ...

    @abstractmethod
    def _solve(self, prepared: Any, rhs: NDArray[np.float64], dt: float) -> NDArray[np.float64]: ...


class DirectLUSolver(DiffusionSolver):
    """SuperLU factorisation (MMD on AᵀA+A ordering), reused for every step."""

    name = "lu"

    def _prepare(self, system: sp.csr_matrix) -> Any:
        return spla.splu(system.tocsc(), permc_spec="MMD_AT_PLUS_A")

    def _solve(self, prepared: Any, rhs: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        return np.asarray(prepared.solve(rhs))


class AMGSolver(DiffusionSolver):
    """Ruge-Stüben AMG (pyamg) as preconditioner of conjugate gradients."""

    name = "amg"

    def __init__(self, grid: Grid, theta: float = 1.0, tolerance: float = 1e-12) -> None:
        super().__init__(grid, theta)
        self.tolerance = tolerance
        self.last_iterations = 0

    def _prepare(self, system: sp.csr_matrix) -> Any:
        import pyamg

        hierarchy = pyamg.ruge_stuben_solver(system)
        return system, hierarchy.aspreconditioner(cycle="V")

    def _solve(self, prepared: Any, rhs: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
        system, preconditioner = prepared
        iterations = 0

        def count(_: Any) -> None:
            nonlocal iterations
            iterations += 1

        x0 = rhs / self.volumes
        solution, info = spla.cg(
            system,
            rhs,
            x0=x0,
            rtol=self.tolerance,
            atol=0.0,
            M=preconditioner,
            maxiter=500,
            callback=count,
        )
        self.last_iterations = iterations
        if info != 0:
            raise LinearSolverError(
                f"AMG-CG did not reach rtol={self.tolerance:g} in 500 iterations (info={info})"
            )
        # Put the residual's mass back (1ᵀ M x = 1ᵀ rhs holds for the exact solution).
        residual_mass = float(np.sum(rhs) - np.sum(system @ solution))
        active = self._active if self._active is not None and self._active.any() else None
        weights = self.volumes if active is None else np.where(active, self.volumes, 0.0)
        solution = solution + residual_mass / float(np.sum(weights)) * (weights > 0)
        return np.asarray(solution)


def make_diffusion_solver(
    name: str,
    grid: Grid,
    theta: float = 1.0,
    amg_tolerance: float = 1e-12,
    face_mean: str = "harmonic",
) -> DiffusionSolver:
    """Build the solver registered under ``name`` (``"lu"`` or ``"amg"``).

    ``face_mean`` is the face-averaging rule of its matrix (``"harmonic"`` or
    ``"arithmetic"``, :func:`pfdem.operators.diffusion_matrix`).
    """
    if name not in DiffusionSolver.registry:
        raise ValueError(
            f"diffusion solver {name!r} unknown; valid: {', '.join(DiffusionSolver.registry)}"
        )
    if face_mean not in FACE_MEANS:
        raise ValueError(f"face_mean {face_mean!r} unknown; valid: {', '.join(FACE_MEANS)}")
    solver: DiffusionSolver
    if name == "amg":
        solver = AMGSolver(grid, theta, tolerance=amg_tolerance)
    else:
        solver = DiffusionSolver.registry[name](grid, theta)
    solver.face_mean = face_mean
    return solver
