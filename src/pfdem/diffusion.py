"""Implicit diffusion step behind one interface: direct sparse LU or AMG-preconditioned CG.

The theta-scheme for ``∂u/∂t = ∇·(D ∇u) + s`` on a finite-volume grid is

    (V - θ Δt K) u¹ = V u⁰ + (1-θ) Δt K u⁰ + V Δs,

with ``V`` the cell volumes, ``K`` the conservative diffusion matrix of
:func:`pfdem.operators.diffusion_matrix` and ``Δs`` the source integrated over the step.
``θ = 1`` is backward Euler (L-stable; the default, since the pore/film contrast makes the
problem very stiff), ``θ = 1/2`` Crank-Nicolson. Because ``1ᵀK = 0`` the scheme conserves
``Σ V u`` up to the linear solver's residual: exactly (round-off) for LU; for CG the residual's
sum is put back on the diffusive cells so the balance also holds to round-off.

Only the diffusive cells (those with at least one face of non-zero transmissibility, i.e.
``D > 0`` on both sides) enter the linear system. Every other cell has a zero row and column in
``K``, so its exact update is ``u¹ = u⁰ + Δs``: it is applied directly, which changes nothing in
the solution or the balance but shrinks the system to the pore and film (about a fifth of the
cells on a packing-like map). Krylov solves run with OpenBLAS capped at one thread
(:mod:`pfdem.blas_threads`): the vectors are too short to gain from threads.

The restricted ``K`` is assembled directly on the diffusive cells
(:func:`pfdem.active_matrix.active_diffusion_matrix`, one compiled pass, the entries of
``diffusion_matrix`` to the bit). Factorisations (LU) and hierarchies (AMG) are built once per
diffusivity map and time step and reused (an envelope factor's order and envelope once per
map: every step size's system has ``K``'s pattern); a small cache keeps the last few step
sizes so that an occasional shortened step (to land on an output time) does not throw the
main factorisation away.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import OrderedDict
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pfdem.active_matrix import FaceGeometry, active_diffusion_matrix
from pfdem.amg_diffusion import AMGConjugateGradient
from pfdem.blas_threads import limited_blas_threads
from pfdem.envelope_cholesky import EnvelopeCholesky
from pfdem.envelope_order import rcm_envelope
from pfdem.grid import Grid
from pfdem.lagged_factor import (
    LaggedFactor,
    LaggedFactors,
    ShiftedMatrix,
    lagged_solve,
    reactive_right_hand_side,
    scatter_solution,
)
from pfdem.multigrid import LinearSolverError, exact_balance, extrapolated_guess
from pfdem.operators import FACE_MEANS, diffusion_matrix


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
        self._faces = FaceGeometry.of(grid)
        self._diffusivity: NDArray[np.float64] | None = None
        self._matrix: sp.csr_matrix | None = None
        self._active_matrix: sp.csr_matrix | None = None
        self._active_index: NDArray[np.intp] = np.arange(0)
        self._active_volumes: NDArray[np.float64] = np.zeros(0)
        self._cache: OrderedDict[float, Any] = OrderedDict()
        self._diagonal: NDArray[np.intp] = np.arange(0)
        self.factorisations = 0

    def set_diffusivity(self, diffusivity: NDArray[np.float64]) -> None:
        """Assemble ``K`` on the diffusive cells for a new diffusivity map, in one compiled
        pass (:func:`pfdem.active_matrix.active_diffusion_matrix`; drops cached
        factorisations)."""
        active = active_diffusion_matrix(self.grid, diffusivity, self.face_mean, self._faces)
        self._diffusivity = np.array(diffusivity, dtype=np.float64)
        self._matrix = None
        self._active_matrix = active.matrix
        self._active_index = active.index
        self._active_volumes = self.volumes[active.index]
        self._diagonal = active.diagonal  # every K_ii < 0 is stored
        self._cache.clear()

    @property
    def active_cells(self) -> int:
        """Number of diffusive cells, i.e. the size of the linear system."""
        return int(self._active_index.size)

    @property
    def matrix(self) -> sp.csr_matrix:
        """``K`` on the whole grid (:func:`pfdem.operators.diffusion_matrix`), built on first
        use: the solves need only its diffusive block."""
        if self._diffusivity is None:
            raise RuntimeError("set_diffusivity must be called before solving")
        if self._matrix is None:
            self._matrix = diffusion_matrix(self.grid, self._diffusivity, self.face_mean)
        return self._matrix

    def _system(self, dt: float) -> sp.csr_matrix:
        """``V - θ Δt K`` on the diffusive cells, with the pattern of ``K`` (entry by entry
        ``-(θΔt K_ij)``, plus ``V_i`` on the diagonal: the arithmetic of
        ``diags(V) - (θΔt) K``)."""
        return self._reactive_system(dt, self._active_volumes).tocsr()

    def _reactive_system(self, dt: float, mass: NDArray[np.float64]) -> ShiftedMatrix:
        """``V(1 + a) - θ Δt K`` on the diffusive cells (``mass`` = ``V(1 + a)`` there), as
        ``K`` scaled plus a diagonal (no matrix formed)."""
        if self._active_matrix is None:
            raise RuntimeError("set_diffusivity must be called before solving")
        return ShiftedMatrix(self._active_matrix, -self.theta * dt, mass, self._diagonal)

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
        reaction: NDArray[np.float64] | None = None,
    ) -> NDArray[np.float64]:
        """Advance ``u`` by ``dt``; ``source_increment`` is ``∫ s dt`` over the step per cell.

        With ``reaction`` (``a ≥ 0`` per cell, dimensionless) the step solves
        ``(V(1 + a) - θΔt K) u¹ = V u⁰ + (1-θ)Δt K u⁰ + V Δs``, i.e. a linear sink
        ``-a u¹/Δt`` taken at the end of the step. That system changes with ``a``: LU
        solves it by CG preconditioned with the factor of an earlier step's reaction
        (:mod:`pfdem.lagged_factor`); AMG reuses the cached hierarchy of ``a = 0`` as the
        preconditioner (the sink only adds to the diagonal). Either stops at
        ``reactive_tolerance`` / ``tolerance`` of the step's change, then makes the balance
        ``Σ V((1 + a) u¹ - u⁰ - Δs) = 0`` exact.
        """
        if self._active_matrix is None:
            raise RuntimeError("set_diffusivity must be called before solving")
        fast = None
        if self.theta == 1.0 and reaction is None and self._active_index.size:
            # factorised outside limited_blas_threads: setting the OpenBLAS thread count and
            # back costs ~0.25 ms, and only a SuperLU or AMG set-up, which caps the threads
            # itself, needs it
            fast = self._prepared(dt)
        if isinstance(fast, EnvelopeCholesky):
            # backward Euler with the cached envelope factor: one compiled pass, no BLAS
            flat = np.ascontiguousarray(u, dtype=float).ravel()
            source = np.zeros_like(flat) if source_increment is None else source_increment
            stepped, finite = fast.implicit_step(
                flat,
                np.ascontiguousarray(source, dtype=float).ravel(),
                self._active_index,
                self._active_volumes,
            )
            if not finite:
                raise LinearSolverError(f"{self.name} diffusion solve returned non-finite values")
            return stepped.reshape(u.shape)
        if reaction is not None:
            return self._reactive_step(u, dt, source_increment, reaction)
        flat_u = np.asarray(u, dtype=float).ravel()
        if source_increment is None:
            updated = flat_u.copy()
        else:
            updated = flat_u + np.asarray(source_increment, dtype=float).ravel()
        index = self._active_index
        if index.size:
            volumes = self._active_volumes
            rhs = volumes * updated[index]
            if self.theta < 1.0:
                assert self._active_matrix is not None
                rhs += (1.0 - self.theta) * dt * (self._active_matrix @ u.ravel()[index])
            with limited_blas_threads(1):
                solution = self._solve(self._prepared(dt), rhs, volumes)
            if not np.all(np.isfinite(solution)):
                raise LinearSolverError(f"{self.name} diffusion solve returned non-finite values")
            updated[index] = solution
        return updated.reshape(u.shape)

    def _reactive_step(
        self,
        u: NDArray[np.float64],
        dt: float,
        source_increment: NDArray[np.float64] | None,
        reaction: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """:meth:`step` with a reaction: cells outside the system take ``(1 + a) u¹ = u⁰ + Δs``."""
        flat_u = np.ascontiguousarray(u, dtype=float).ravel()
        if source_increment is None:
            increment = np.zeros_like(flat_u)
        else:
            increment = np.ascontiguousarray(source_increment, dtype=float).ravel()
        index = self._active_index
        updated, rhs, active_reaction, mass = reactive_right_hand_side(
            flat_u,
            increment,
            np.ascontiguousarray(reaction, dtype=float).ravel(),
            index,
            self._active_volumes,
        )
        if index.size:
            if self.theta < 1.0:
                assert self._active_matrix is not None
                rhs += (1.0 - self.theta) * dt * (self._active_matrix @ flat_u[index])
            with limited_blas_threads(1):
                prepared = self._prepare_reactive(dt, active_reaction, mass)
                solution = self._solve(prepared, rhs, mass)
            if not scatter_solution(updated, index, solution):
                raise LinearSolverError(f"{self.name} diffusion solve returned non-finite values")
        return updated.reshape(u.shape)

    @abstractmethod
    def _prepare(self, system: sp.csr_matrix) -> Any: ...

    @abstractmethod
    def _prepare_reactive(
        self, dt: float, reaction: NDArray[np.float64], mass: NDArray[np.float64]
    ) -> Any:
        """What :meth:`_solve` needs for ``V(1 + a) - θΔtK`` (``reaction`` = ``a`` and
        ``mass`` = ``V(1 + a)`` per unknown of the system)."""

    @abstractmethod
    def _solve(
        self, prepared: Any, rhs: NDArray[np.float64], mass: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Solve the prepared system; ``mass`` is its diagonal mass term (``V`` or ``V(1+a)``,
        the column sums of the system, which fix the exact balance)."""


class DirectLUSolver(DiffusionSolver):
    """Direct factorisation, reused for every step: an envelope Cholesky where the system's
    envelope is narrow, SuperLU otherwise.

    ``V - θΔt K`` is symmetric positive definite (``K`` symmetric negative semi-definite,
    ``V > 0``). In reverse Cuthill-McKee order its envelope is measured
    (:func:`pfdem.envelope_order.rcm_envelope`); when the RMS envelope width is at most
    :attr:`envelope_width_limit` the factorisation is
    :class:`~pfdem.envelope_cholesky.EnvelopeCholesky` (compiled, fill only inside the
    envelope). Measured on the §2 indentation systems (2 cores, minimum of 30): RMS width
    16.6 (the main job, 5 395 unknowns) 2.7 ms against SuperLU's 47 ms to factorise, 0.14
    against 0.24 ms to solve; width 22 (Table 2, 3 845 unknowns) 2.2 against 18 ms, 0.13
    against 0.16 ms; width 63 (Table 3's 40 µm well, 11 375 unknowns) 188 against 58 ms,
    1.9 against 0.46 ms, so SuperLU there.

    SuperLU's column ordering: MMD on AᵀA+A when the diffusive cells fill at least half of
    the grid, COLAMD otherwise. Measured with ``splu`` on the restricted systems (2 cores): on a
    packing-like map (κ_c = 0 in grains, 29 % diffusive cells, 256²) MMD(AᵀA+A) took 8.4 s to
    factorise and 35 ms per solve against 0.07 s and 1.7 ms with COLAMD; on a fully diffusive
    two-region map (256²) MMD(AᵀA+A) was 2.4× faster per solve (16 against 39 ms).

    MMD(AᵀA+A) is a symmetric ordering, so it is applied symmetrically (SuperLU's
    ``SymmetricMode``, rows permuted as the columns) without threshold pivoting
    (``diag_pivot_thresh = 0``). That is stable here: ``V - θΔt K`` has positive diagonal,
    non-positive off-diagonals and column sums ``V > 0`` (``1ᵀK = 0``), i.e. it is strictly
    column diagonally dominant, and Gaussian elimination keeps that property, so the
    diagonal is always the largest pivot of its column. With SuperLU's default (pivoting on,
    columns permuted only) the 50-grain packing map (50 330 diffusive cells of 66 778) took
    12.2 s to factorise; symmetric and without pivoting 0.40 s, with 41 % fewer factor
    entries than COLAMD (``pfdem bench --only packing_iteration``, docs/performance.md).
    """

    name = "lu"
    dense_fraction: ClassVar[float] = 0.5
    envelope_width_limit: ClassVar[float] = 32.0
    """Largest RMS envelope width (in RCM order) factorised by the envelope Cholesky."""
    _pattern: EnvelopeCholesky | None
    """The last envelope factor: its order and envelope serve every system of its pattern."""

    @property
    def ordering(self) -> str:
        """The SuperLU column ordering used for the current map (when SuperLU is used)."""
        share = self.active_cells / max(self.grid.size, 1)
        return "MMD_AT_PLUS_A" if share >= self.dense_fraction else "COLAMD"

    def _prepare(self, system: sp.csr_matrix) -> Any:
        # Every system of a map (any Δt, with or without a reaction) has the pattern of K:
        # an envelope factor of that pattern only redoes the numeric phase (no RCM order).
        if self._pattern is not None:
            factor = self._pattern.refactorised(system)
            if factor is not None:
                return factor
        order, first, work = rcm_envelope(system)
        if work <= self.envelope_width_limit**2 * system.shape[0]:
            factor = EnvelopeCholesky(system, (order, first))
            self._pattern = factor
            return factor
        ordering = self.ordering
        with limited_blas_threads(1):
            if ordering == "MMD_AT_PLUS_A":
                return spla.splu(
                    system.tocsc(),
                    permc_spec=ordering,
                    diag_pivot_thresh=0.0,
                    options={"SymmetricMode": True},
                )
            return spla.splu(system.tocsc(), permc_spec=ordering)

    reactive_tolerance: ClassVar[float] = 1e-1
    """Accuracy of the reactive solve relative to the step's change (the rule of
    :func:`pfdem.multigrid.conjugate_gradient`: ``‖x - x*‖_D ≤ ‖r‖_{D⁻¹} ≤ tol ‖x - b/m‖_D``)."""
    drift_limit: ClassVar[float] = 1.3
    """Refactorise the lagged reactive factor beyond this bound on κ(M⁻¹A)
    (:func:`pfdem.lagged_factor.reaction_drift`)."""
    iteration_limit: ClassVar[int] = 1
    """... or within a reactive solve not converged after this many CG iterations."""
    max_reactive_iterations: ClassVar[int] = 200

    def __init__(self, grid: Grid, theta: float = 1.0) -> None:
        super().__init__(grid, theta)
        self.lagged = LaggedFactors(self.cache_size, self.drift_limit, self.iteration_limit)
        self.last_iterations = 0
        self._pattern = None
        self._changes: list[NDArray[np.float64]] = []

    def set_diffusivity(self, diffusivity: NDArray[np.float64]) -> None:
        super().set_diffusivity(diffusivity)
        self.lagged.clear()
        self._changes.clear()

    def _prepare_reactive(
        self, dt: float, reaction: NDArray[np.float64], mass: NDArray[np.float64]
    ) -> Any:
        # The sink only adds V a ≥ 0 to the diagonal. Preconditioner: the factor of this
        # system with the reaction of an earlier step (pfdem.lagged_factor), refactorised
        # when the reaction has drifted (by _prepare: an envelope factor of K's pattern only
        # redoes the numeric phase).
        system = self._reactive_system(dt, mass)
        if not np.min(reaction, initial=0.0) > -1.0:
            # a ≤ -1 somewhere (η overshooting [0, 1] with a long step): the system is not
            # positive definite, so no Cholesky factor or CG: a direct sparse LU solve
            return spla.splu(system.tocsr().tocsc())

        def factorise() -> Any:
            return self._prepare(system.tocsr())

        def refresh() -> LaggedFactor:
            return self.lagged.factor_for(dt, reaction, factorise, fresh=True)

        return system, self.lagged.factor_for(dt, reaction, factorise), refresh

    def _solve(
        self, prepared: Any, rhs: NDArray[np.float64], mass: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        if not isinstance(prepared, tuple):
            return np.asarray(prepared.solve(rhs))
        system, lagged, refresh = prepared
        unchanged = rhs / mass
        if self._changes and self._changes[-1].shape != unchanged.shape:
            self._changes.clear()
        solution, iterations = lagged_solve(
            system,
            rhs,
            mass,
            extrapolated_guess(unchanged, self._changes),
            lagged,
            refresh,
            self.reactive_tolerance,
            self.iteration_limit,
            self.max_reactive_iterations,
        )
        if iterations > self.iteration_limit + self.max_reactive_iterations:
            raise LinearSolverError(
                f"reactive CG did not reach tolerance {self.reactive_tolerance:g} of the "
                f"step's change in {self.max_reactive_iterations} iterations with a fresh factor"
            )
        self.last_iterations = iterations
        solution = exact_balance(solution, rhs, mass)
        self._changes.append(solution - unchanged)
        del self._changes[:-2]
        return solution


class AMGSolver(AMGConjugateGradient, DiffusionSolver):
    """Smoothed-aggregation AMG V-cycle as preconditioner of conjugate gradients, CG stopped
    at ``tolerance`` times the step's diffusive change, warm-started (the solve:
    :class:`pfdem.amg_diffusion.AMGConjugateGradient`)."""

    name = "amg"

    def __init__(self, grid: Grid, theta: float = 1.0, tolerance: float = 1e-4) -> None:
        super().__init__(grid, theta)
        if not 0.0 < tolerance < 1.0:
            raise ValueError(f"AMG tolerance must be in (0, 1), got {tolerance}")
        self.tolerance = tolerance
        self.last_iterations = 0


def make_diffusion_solver(
    name: str,
    grid: Grid,
    theta: float = 1.0,
    amg_tolerance: float = 1e-4,
    face_mean: str = "harmonic",
) -> DiffusionSolver:
    """Build the solver registered under ``name`` (``"lu"`` or ``"amg"``).

    ``amg_tolerance`` is the accuracy asked of each AMG step relative to the step's diffusive
    change (:class:`AMGSolver`). ``face_mean`` is the face-averaging rule of its matrix
    (``"harmonic"`` or ``"arithmetic"``, :func:`pfdem.operators.diffusion_matrix`).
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
