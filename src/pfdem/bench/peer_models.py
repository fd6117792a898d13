"""The problems of ``pfdem bench --peers`` written in pfdem, FiPy and py-pde.

Each builder returns a zero-argument callable that runs the whole problem once (set-up of
the equation included, compilation excluded: the builder runs it once) and returns what is
compared: the L2 error (BM7), the solute field (stiff diffusion) or the front rate (coupled).

- BM7a: pfdem's :func:`~pfdem.verification.pfhub_bm7.l2_error` (forward Euler, exact ghost
  rows in y); py-pde: the same equation as a user operator (compiled right-hand side: py-pde's
  expression PDE spends minutes in sympy's simplify on this source), forward Euler at pfdem's
  step, η = 1 / 0 on the y faces (the benchmark's own boundary); FiPy: the Laplacian
  implicit, double well and source explicit, same step and faces.
- Stiff diffusion: ∂c/∂t = ∇·(κ_c∇c), zero flux, face coefficient the harmonic mean of the
  two cells (0 where either is 0), implicit Euler Δt = 1 in pfdem (LU, factorised once) and
  FiPy (its matrix rebuilt and solved each step, scipy LU); py-pde has no implicit solver
  for a user operator, so it runs forward Euler at 0.8 × its stability limit.
- Coupled (indentation, reduced): the scenario's initial state in plane geometry (its grid,
  η, c, a_s and κ_c maps, in internal units) and paper eqs. 1-3 with a_s and κ_c frozen (no
  evacuation or front steering):
  ∂η/∂t = κ∇²η - 2hη(1-η)(1-2η) - k(a_s - c) 6η(1-η),  ∂c/∂t = -β∂η/∂t + ∇·(κ_c∇c).
  Front rate: Σ Δη over the columns under the indenter / (columns × elapsed time), in
  cells per internal time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

from pfdem.bench.diffusion_solve import packing_map
from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters
from pfdem.verification import pfhub_bm7 as bm7
from pfdem.verification import pfhub_bm7_kernels as bm7_kernels

Array = NDArray[np.float64]


# -- helpers ------------------------------------------------------------------------------
def face_coefficients(d: Array) -> tuple[Array, Array]:
    """Harmonic means of κ_c on the interior x faces ``(nx-1, ny)`` and y faces ``(nx, ny-1)``."""

    def harmonic(a: Array, b: Array) -> Array:
        s = a + b
        return np.where(s > 0.0, 2.0 * a * b / np.where(s > 0.0, s, 1.0), 0.0)

    return harmonic(d[:-1], d[1:]), harmonic(d[:, :-1], d[:, 1:])


@numba.njit(cache=True)
def _flux_divergence(u: Array, tx: Array, ty: Array, out: Array) -> None:
    """out = ∇·(κ_c∇u) on a unit grid, zero flux at the walls (faces ``tx``, ``ty``)."""
    nx, ny = u.shape
    out[:] = 0.0
    for i in range(nx - 1):
        for j in range(ny):
            f = tx[i, j] * (u[i + 1, j] - u[i, j])
            out[i, j] += f
            out[i + 1, j] -= f
    for i in range(nx):
        for j in range(ny - 1):
            f = ty[i, j] * (u[i, j + 1] - u[i, j])
            out[i, j] += f
            out[i, j + 1] -= f


def _fipy_face_variable(fipy: Any, mesh: Any, d: Array) -> Any:
    """FiPy face coefficient: harmonic mean of the two cells, 0 where either is 0."""
    ids = np.asarray(mesh.faceCellIDs.filled(-1))
    values = d.ravel(order="F")  # FiPy numbers cells with x fastest
    a = values[ids[0]]
    b = np.where(ids[1] >= 0, values[np.maximum(ids[1], 0)], a)
    s = a + b
    face = np.where(s > 0.0, 2.0 * a * b / np.where(s > 0.0, s, 1.0), 0.0)
    return fipy.FaceVariable(mesh=mesh, value=face)


def _pypde_operator_pde(pde: Any, rhs: Callable[[Array, float], Array]) -> Any:
    """A py-pde PDE whose numba right-hand side is ``rhs`` (a user-written operator)."""

    class OperatorPDE(pde.PDEBase):
        def evolution_rate(self, state: Any, t: float = 0.0) -> Any:
            out = state.copy()
            out.data[...] = rhs(state.data, t)
            return out

        def make_evolution_rate(self, state: Any, backend: Any = None) -> Any:
            return rhs

        def _make_pde_rhs_numba(self, state: Any) -> Any:
            return rhs

    return OperatorPDE()


def _pypde_euler(pde: Any, eq: Any, state: Any, dt: float) -> Callable[[float], Array]:
    """py-pde's forward Euler (fixed ``dt``), its stepper compiled once: ``run(t_end)``."""
    solver = pde.solvers.EulerSolver(eq, backend="numba", adaptive=False)
    stepper = solver.make_stepper(state, dt)

    def run(t_end: float) -> Array:
        field = state.copy()
        stepper(field, 0.0, t_end)
        return np.asarray(field.data)

    run(2 * dt)  # compile
    return run


# -- 1. PFHub BM7a ------------------------------------------------------------------------
def _bm7_step(nx: int, end_time: float) -> tuple[float, int]:
    dx = 1.0 / nx
    stable = bm7.STABILITY_SAFETY * 2.0 / (8.0 * bm7.KAPPA / dx**2 + 2.0)
    steps = math.ceil(end_time / stable)
    return end_time / steps, steps


def bm7_explicit_steps(nx: int, end_time: float) -> int:
    """Forward-Euler steps of the BM7 runs to ``end_time`` (pfdem's step, used by all codes)."""
    return _bm7_step(nx, end_time)[1]


def _bm7_coordinates(nx: int) -> tuple[Array, Array, float]:
    dx = 1.0 / nx
    x = (np.arange(nx, dtype=np.float64) + 0.5) * dx
    y = (np.arange(nx // 2, dtype=np.float64) + 0.5) * dx
    return x, y, dx


def bm7_pypde(pde: Any, nx: int, end_time: float) -> Callable[[], float]:
    x, y, dx = _bm7_coordinates(nx)
    dt, steps = _bm7_step(nx, end_time)
    kappa, inv_dx2 = bm7.KAPPA, 1.0 / dx**2
    ratio = math.exp(-2.0 * dx / bm7_kernels.S2K)
    sin1, cos1 = np.sin(bm7.B1 * x), np.cos(bm7.B1 * x)
    column_alpha, column_source = bm7_kernels.column_alpha, bm7_kernels.column_source

    @numba.njit
    def rhs(u: Array, t: float) -> Array:
        n0, n1 = u.shape
        out = np.empty_like(u)
        for i in range(n0):  # the source: pfdem's own column evaluation (same cost per cell)
            a, a_t, a_x, a_xx = column_alpha(sin1[i], cos1[i], x[i], t)
            column_source(a, a_t, a_x, a_xx, dx, ratio, out[i])
        for i in range(n0):
            left, right = u[(i - 1) % n0], u[(i + 1) % n0]
            for j in range(n1):
                e = u[i, j]
                below = u[i, j - 1] if j > 0 else 2.0 - e  # η = 1 on the face y = 0
                above = u[i, j + 1] if j < n1 - 1 else -e  # η = 0 on the face y = 1/2
                lap = (left[j] + right[j] + below + above - 4.0 * e) * inv_dx2
                out[i, j] += kappa * lap - 2.0 * e * (1.0 - e) * (1.0 - 2.0 * e)
        return out

    eq = _pypde_operator_pde(pde, rhs)
    grid = pde.CartesianGrid([[0.0, 1.0], [0.0, 0.5]], [nx, nx // 2], periodic=[True, False])
    state = pde.ScalarField(grid, bm7.exact_solution(x, y, 0.0))
    exact = bm7.exact_solution(x, y, steps * dt)

    euler = _pypde_euler(pde, eq, state, dt)

    def run() -> float:
        return float(np.sqrt(np.sum((euler(steps * dt) - exact) ** 2) * dx * dx))

    return run


def bm7_fipy(fipy: Any, nx: int, end_time: float) -> Callable[[], float]:
    x, y, dx = _bm7_coordinates(nx)
    dt, steps = _bm7_step(nx, end_time)
    exact = bm7.exact_solution(x, y, steps * dt)

    def run() -> float:
        mesh = fipy.PeriodicGrid2DLeftRight(dx=dx, dy=dx, nx=nx, ny=nx // 2)
        eta = fipy.CellVariable(mesh=mesh, value=bm7.exact_solution(x, y, 0.0).ravel("F"))
        eta.constrain(1.0, mesh.facesBottom)
        eta.constrain(0.0, mesh.facesTop)
        source = fipy.CellVariable(mesh=mesh, value=0.0)
        well = 2.0 * eta * (1.0 - eta) * (1.0 - 2.0 * eta)
        eq = fipy.TransientTerm() == fipy.DiffusionTerm(coeff=bm7.KAPPA) - well + source
        for n in range(steps):
            source.setValue(bm7.source_term(x, y, n * dt).ravel("F"))
            eq.solve(var=eta, dt=dt)
        final = np.asarray(eta.value).reshape((nx // 2, nx)).T
        return float(np.sqrt(np.sum((final - exact) ** 2) * dx * dx))

    return run


# -- 2. stiff heterogeneous diffusion -----------------------------------------------------
def _stiff_initial(n: int) -> Array:
    return 1.0 + np.random.default_rng(1).random((n, n))


def stiff_pfdem(n: int, steps: int) -> Callable[[], Array]:
    def run() -> Array:
        solver = make_diffusion_solver("lu", Grid((n, n)))
        solver.set_diffusivity(packing_map(n))
        c = _stiff_initial(n)
        for _ in range(steps):
            c = solver.step(c, 1.0)
        return c

    return run


def stiff_fipy(fipy: Any, n: int, steps: int) -> Callable[[], Array]:
    def run() -> Array:
        mesh = fipy.Grid2D(nx=n, ny=n, dx=1.0, dy=1.0)
        c = fipy.CellVariable(mesh=mesh, value=_stiff_initial(n).ravel("F"))
        eq = fipy.TransientTerm() == fipy.DiffusionTerm(
            coeff=_fipy_face_variable(fipy, mesh, packing_map(n))
        )
        solver = fipy.LinearLUSolver()
        for _ in range(steps):
            eq.solve(var=c, dt=1.0, solver=solver)
        return np.asarray(c.value).reshape((n, n)).T

    return run


def stiff_pypde(pde: Any, n: int, steps: int) -> Callable[[], Array]:
    d = packing_map(n)
    tx, ty = face_coefficients(d)
    dt = 0.8 * 1.0 / (4.0 * float(d.max()))  # forward Euler: Δt ≤ Δx²/(2·2·κ_max)

    @numba.njit
    def rhs(u: Array, t: float) -> Array:
        out = np.empty_like(u)
        _flux_divergence(u, tx, ty, out)
        return out

    eq = _pypde_operator_pde(pde, rhs)
    grid = pde.CartesianGrid([[0.0, n], [0.0, n]], [n, n])
    state = pde.ScalarField(grid, _stiff_initial(n))

    euler = _pypde_euler(pde, eq, state, dt)
    return lambda: euler(float(steps))


# -- 3. coupled Allen-Cahn + solute (indentation, plane, frozen maps) ----------------------
@dataclass(frozen=True)
class CoupledProblem:
    grid: Grid
    params: PhaseFieldParameters
    eta: Array
    c: Array
    solid_activity: Array
    diffusivity: Array
    dt: float
    steps: int
    under_columns: int


def coupled_problem(quick: bool = False) -> CoupledProblem:
    """The default indentation run's initial state in plane geometry (internal units)."""
    from pathlib import Path

    from pfdem.config import load_config
    from pfdem.scenarios.indentation.scenario import Indentation

    path = Path(__file__).resolve().parents[3] / "examples" / "indentation.toml"
    config = load_config(path, ["indentation.geometry='plane'", "output.vtk=false"])
    scenario = Indentation(config)
    model = scenario.model
    return CoupledProblem(
        grid=Grid(model.grid.shape),
        params=model.params,
        eta=np.array(model.eta[0]),
        c=np.array(model.c),
        solid_activity=np.array(model.solid_activity),
        diffusivity=np.array(model.diffusivity),
        dt=model.suggest_dt(),
        steps=20 if quick else 200,
        under_columns=scenario.cells.radius,
    )


def _front_rate(p: CoupledProblem, eta: Array, elapsed: float) -> float:
    change = float(np.sum(eta[: p.under_columns] - p.eta[: p.under_columns]))
    return change / (p.under_columns * elapsed)


def coupled_pfdem(p: CoupledProblem, refine: int = 1) -> Callable[[], float]:
    def run() -> float:
        model = PhaseFieldModel(
            p.grid,
            p.params,
            p.eta[None],
            p.c,
            make_diffusion_solver("lu", p.grid),
            p.diffusivity,
            solid_activity=p.solid_activity,
        )
        for _ in range(p.steps * refine):
            model.step(p.dt / refine)
        return _front_rate(p, model.eta[0], p.dt * p.steps)

    run()  # compile
    return run


def _coupled_source(p: CoupledProblem, eta: Array, c: Array) -> Array:
    q = p.params
    drive = p.solid_activity - c
    tilt = np.where(drive > 0.0, q.k_diss, q.k_prec) * drive
    return -(2.0 * q.barrier_height * eta * (1 - eta) * (1 - 2 * eta) + tilt * 6 * eta * (1 - eta))


def coupled_fipy(fipy: Any, p: CoupledProblem) -> Callable[[], float]:
    nx, ny = p.grid.shape

    def run() -> float:
        mesh = fipy.Grid2D(nx=nx, ny=ny, dx=1.0, dy=1.0)
        eta = fipy.CellVariable(mesh=mesh, value=p.eta.ravel("F"))
        c = fipy.CellVariable(mesh=mesh, value=p.c.ravel("F"))
        eta_source = fipy.CellVariable(mesh=mesh, value=0.0)
        c_source = fipy.CellVariable(mesh=mesh, value=0.0)
        eq_eta = fipy.TransientTerm() == fipy.DiffusionTerm(coeff=p.params.kappa) + eta_source
        eq_c = (
            fipy.TransientTerm()
            == fipy.DiffusionTerm(coeff=_fipy_face_variable(fipy, mesh, p.diffusivity)) + c_source
        )
        for _ in range(p.steps):
            e0 = np.array(eta.value)
            eta_source.setValue(_fipy_source(p, e0, np.asarray(c.value)))
            eq_eta.solve(var=eta, dt=p.dt)
            c_source.setValue(-p.params.beta * (np.asarray(eta.value) - e0) / p.dt)
            eq_c.solve(var=c, dt=p.dt)
        final = np.asarray(eta.value).reshape((ny, nx)).T
        return _front_rate(p, final, p.dt * p.steps)

    return run


def _fipy_source(p: CoupledProblem, eta_flat: Array, c_flat: Array) -> Array:
    nx, ny = p.grid.shape
    eta = eta_flat.reshape((ny, nx)).T
    c = c_flat.reshape((ny, nx)).T
    return _coupled_source(p, eta, c).ravel("F")


PYPDE_SAMPLE_STEPS = 20_000
"""Forward-Euler steps py-pde runs of the coupled problem; its whole run is extrapolated."""


def coupled_pypde(pde: Any, p: CoupledProblem) -> Callable[[], float]:
    """py-pde's forward Euler of the coupled problem: a callable returning the extrapolated
    time [s] of the whole run (its solute limit Δt ≤ 0.8/(4 κ_c,max) needs ~10⁵ steps per
    pfdem step on the indentation map, hours in all), from :data:`PYPDE_SAMPLE_STEPS` steps."""
    q = p.params
    tx, ty = face_coefficients(p.diffusivity)
    ones = np.ones_like(p.diffusivity)
    kx, ky = face_coefficients(ones * q.kappa)
    a_s = p.solid_activity
    h, k_diss, k_prec, beta = q.barrier_height, q.k_diss, q.k_prec, q.beta
    dt_solute = 0.8 / (4.0 * max(float(p.diffusivity.max()), q.kappa))
    substeps = max(1, math.ceil(p.dt / dt_solute))
    dt = p.dt / substeps
    coupled_pypde.explicit_steps = substeps * p.steps  # type: ignore[attr-defined]

    @numba.njit
    def rhs(state: Array, t: float) -> Array:
        eta, c = state[0], state[1]
        out = np.empty_like(state)
        _flux_divergence(eta, kx, ky, out[0])
        _flux_divergence(c, tx, ty, out[1])
        nx, ny = eta.shape
        for i in range(nx):
            for j in range(ny):
                e = eta[i, j]
                drive = a_s[i, j] - c[i, j]
                k = k_diss if drive > 0.0 else k_prec
                rate = (
                    out[0, i, j] - 2.0 * h * e * (1 - e) * (1 - 2 * e) - k * drive * 6 * e * (1 - e)
                )
                out[0, i, j] = rate
                out[1, i, j] -= beta * rate
        return out

    eq = _pypde_operator_pde(pde, rhs)
    nx, ny = p.grid.shape
    grid = pde.CartesianGrid([[0.0, nx], [0.0, ny]], [nx, ny])
    state = pde.FieldCollection([pde.ScalarField(grid, p.eta), pde.ScalarField(grid, p.c)])
    euler = _pypde_euler(pde, eq, state, dt)
    sample = min(substeps * p.steps, PYPDE_SAMPLE_STEPS)

    def run() -> float:
        """Seconds of the whole run, extrapolated from ``sample`` Euler steps."""
        t0 = time.perf_counter()
        euler(sample * dt)
        return (time.perf_counter() - t0) * substeps * p.steps / sample

    return run
