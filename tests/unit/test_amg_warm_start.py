"""AMG-CG path: error bound of the change-relative stopping rule, warm start, conservation and
accuracy against LU over a time loop, on systems large enough for a multi-level hierarchy."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pfdem.bench.diffusion_solve import film_source, packing_map
from pfdem.diffusion import AMGSolver, make_diffusion_solver
from pfdem.grid import Grid
from pfdem.multigrid import MAX_COARSE, VCyclePreconditioner, conjugate_gradient
from pfdem.operators import diffusion_matrix

N = 96  # packing map with 16-cell grains: 2448 diffusive cells, above MAX_COARSE (2 levels)


def _grid_and_map(geometry: str = "cartesian") -> tuple[Grid, np.ndarray]:
    grid = Grid((N, N), geometry=geometry)  # type: ignore[arg-type]
    return grid, packing_map(N, grain_cells=16)


def _volume_norm(v: np.ndarray, volumes: np.ndarray) -> float:
    return float(np.sqrt(np.sum(volumes * v * v)))


def test_hierarchy_has_several_levels_and_a_small_coarse_level():
    grid, diffusivity = _grid_and_map()
    solver = make_diffusion_solver("amg", grid)
    solver.set_diffusivity(diffusivity)
    preconditioner = solver._prepared(1.0)[1]
    sizes = preconditioner.level_sizes
    assert sizes[0] == solver.active_cells > MAX_COARSE
    assert len(sizes) >= 2 and sizes[-1] <= MAX_COARSE


def test_stopping_rule_bounds_the_error_of_the_change():
    """‖x - x*‖_D ≤ tol/(1 - tol) ‖x* - b/m‖_D, from A ≥ D (multigrid module docstring); a
    looser tolerance stops earlier with a larger error."""
    grid, diffusivity = _grid_and_map("axisymmetric")
    matrix = diffusion_matrix(grid, diffusivity)
    index = np.flatnonzero(matrix.diagonal() != 0.0)
    mass = grid.cell_volumes.ravel()[index]
    system = (sp.diags(mass) - 3.0 * matrix[index][:, index]).tocsr()
    rhs = mass * np.random.default_rng(0).random(index.size)
    exact = spla.spsolve(system.tocsc(), rhs)
    change = _volume_norm(exact - rhs / mass, mass)
    preconditioner = VCyclePreconditioner(system)
    errors, counts = [], []
    for tolerance in (1e-2, 1e-6):
        x, iterations = conjugate_gradient(system, rhs, mass, rhs / mass, preconditioner, tolerance)
        error = _volume_norm(x - exact, mass)
        assert error <= tolerance / (1.0 - tolerance) * change
        errors.append(error)
        counts.append(iterations)
    assert errors[0] > 10 * errors[1] and 1 <= counts[0] < counts[1] < 100


def test_exact_guess_takes_no_iteration():
    grid, diffusivity = _grid_and_map()
    matrix = diffusion_matrix(grid, diffusivity)
    index = np.flatnonzero(matrix.diagonal() != 0.0)
    mass = grid.cell_volumes.ravel()[index]
    system = (sp.diags(mass) - matrix[index][:, index]).tocsr()
    x_exact = np.ones(index.size)  # K 1 = 0: the constant solves it
    rhs = system @ x_exact
    x, iterations = conjugate_gradient(
        system, rhs, mass, x_exact, VCyclePreconditioner(system), 1e-5
    )
    assert iterations == 0
    np.testing.assert_array_equal(x, x_exact)


def _loop(solver, c0, source, dt, steps):
    u, states, iterations = c0, [], []
    for _ in range(steps):
        u = solver.step(u, dt, source)
        states.append(u)
        iterations.append(getattr(solver, "last_iterations", 0))
    return states, iterations


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_time_loop_conserves_and_stays_close_to_lu(geometry):
    """Default tolerance: Σ V c exact to round-off; AMG - LU ≤ 5 % of the time discretisation
    error (LU at Δt against LU at Δt/2), the warm start cuts the iterations."""
    grid, diffusivity = _grid_and_map(geometry)
    i, j = (np.indices(grid.shape) + 0.5) / N
    c0 = 1.0 + 0.1 * np.sin(2 * np.pi * i) * np.cos(4 * np.pi * j)
    source = film_source(N, grain_cells=16)
    steps, dt = 30, 1.0
    runs = {}
    for name in ("lu", "amg"):
        solver = make_diffusion_solver(name, grid)
        solver.set_diffusivity(diffusivity)
        runs[name] = _loop(solver, c0, source, dt, steps)
        assert solver.factorisations == 1  # hierarchy / factor built once for the loop
    half = make_diffusion_solver("lu", grid)
    half.set_diffusivity(diffusivity)
    halves = _loop(half, c0, 0.5 * source, 0.5 * dt, 2 * steps)[0][1::2]
    m0 = grid.integrate(c0)
    gain = grid.integrate(source)
    difference = discretisation = 0.0
    trajectories = zip(runs["lu"][0], runs["amg"][0], halves, strict=True)
    for k, (u_lu, u_amg, u_half) in enumerate(trajectories):
        span = np.ptp(u_lu)
        difference = max(difference, np.max(np.abs(u_amg - u_lu)) / span)
        discretisation = max(discretisation, np.max(np.abs(u_half - u_lu)) / span)
        assert abs(grid.integrate(u_amg) - (m0 + (k + 1) * gain)) < 1e-13 * m0
    assert 0.0 < difference <= 0.05 * discretisation
    iterations = runs["amg"][1]
    assert np.mean(iterations[-5:]) < 0.5 * iterations[0]


def test_warm_start_is_only_a_guess():
    """A step whose input is not the previous output (a field changed between steps) still
    meets the rule: its answer matches a fresh solver's within the tolerance's error bound."""
    grid, diffusivity = _grid_and_map()
    rng = np.random.default_rng(4)
    warm = make_diffusion_solver("amg", grid)
    warm.set_diffusivity(diffusivity)
    u = rng.random(grid.shape)
    for _ in range(5):
        u = warm.step(u, 2.0)
    jumped = rng.random(grid.shape)  # unrelated to the stored change
    got = warm.step(jumped, 2.0)
    lu = make_diffusion_solver("lu", grid)
    lu.set_diffusivity(diffusivity)
    expected = lu.step(jumped, 2.0)
    volumes = grid.cell_volumes
    tolerance = warm.tolerance  # type: ignore[attr-defined]
    bound = tolerance / (1 - tolerance) * _volume_norm(expected - jumped, volumes)
    assert _volume_norm(got - expected, volumes) <= bound


def test_reactive_loop_on_a_multilevel_hierarchy_balances():
    grid, diffusivity = _grid_and_map()
    rng = np.random.default_rng(6)
    reaction = np.where(diffusivity > 0, 2.0 * rng.random(grid.shape), 0.0)
    solver = make_diffusion_solver("amg", grid)
    assert isinstance(solver, AMGSolver)
    solver.set_diffusivity(diffusivity)
    u = 1.0 + rng.random(grid.shape)
    volumes = grid.cell_volumes
    for _ in range(4):
        source = 1e-2 * rng.normal(size=grid.shape)
        new = solver.step(u, 0.5, source, reaction=reaction)
        balance = np.sum(volumes * ((1 + reaction) * new - u - source))
        assert abs(balance) < 1e-12 * np.sum(volumes * u)
        u = new
    assert solver.factorisations == 1


def test_tolerance_out_of_range():
    with pytest.raises(ValueError, match="AMG tolerance"):
        make_diffusion_solver("amg", Grid((8, 8)), amg_tolerance=2.0)
