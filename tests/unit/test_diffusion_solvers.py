"""Every registered implicit solver: conservation, agreement, factorise once."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.diffusion import DiffusionSolver, make_diffusion_solver
from pfdem.grid import Grid


def _map(grid: Grid) -> np.ndarray:
    rng = np.random.default_rng(7)
    pore = rng.random(grid.shape) > 0.5
    return np.where(pore, 100.0, 1.0) * (rng.random(grid.shape) > 0.2)


@pytest.mark.parametrize("name", sorted(DiffusionSolver.registry))
@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
@pytest.mark.parametrize("theta", [1.0, 0.5])
def test_conserves_mass_to_round_off(name, geometry, theta):
    """At the default (loose, 1e-8) AMG tolerance too: the balance is corrected exactly."""
    grid = Grid((24, 20), geometry=geometry)  # type: ignore[arg-type]
    solver = make_diffusion_solver(name, grid, theta)
    solver.set_diffusivity(_map(grid))
    u = np.random.default_rng(0).random(grid.shape)
    source = np.random.default_rng(1).normal(size=grid.shape) * 1e-2
    m0 = grid.integrate(u) + grid.integrate(source) * 10
    for _ in range(10):
        u = solver.step(u, 0.7, source)
    assert abs(grid.integrate(u) - m0) / m0 < 1e-12


def test_solvers_agree_and_factorise_once():
    grid = Grid((32, 16))
    u0 = np.random.default_rng(2).random(grid.shape)
    results = {}
    for name in DiffusionSolver.registry:
        solver = make_diffusion_solver(name, grid, amg_tolerance=1e-12)
        solver.set_diffusivity(_map(grid))
        u = u0
        for _ in range(5):
            u = solver.step(u, 2.0)
        results[name] = u
        assert solver.factorisations == 1
        solver.step(u, 1.0)
        solver.step(u, 2.0)
        assert solver.factorisations == 2  # the 2.0 factorisation was cached
    np.testing.assert_allclose(results["amg"], results["lu"], rtol=1e-9, atol=1e-10)


def test_unknown_solver():
    with pytest.raises(ValueError, match="valid: lu, amg"):
        make_diffusion_solver("gmres", Grid((4, 4)))


@pytest.mark.parametrize("name", sorted(DiffusionSolver.registry))
@pytest.mark.parametrize("theta", [1.0, 0.5])
def test_restricted_system_matches_the_full_one(name, theta):
    """Only diffusive cells are solved for; the rest keep u + source exactly."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from pfdem.operators import diffusion_matrix

    grid = Grid((30, 22), geometry="axisymmetric")
    rng = np.random.default_rng(3)
    diffusivity = np.where(rng.random(grid.shape) > 0.6, 50.0, 0.0)
    diffusivity[:10] = 0.0  # a "grain" block of zero diffusivity
    u = rng.random(grid.shape)
    source = rng.normal(size=grid.shape) * 1e-2
    solver = make_diffusion_solver(name, grid, theta, amg_tolerance=1e-12)
    solver.set_diffusivity(diffusivity)
    matrix = diffusion_matrix(grid, diffusivity)
    dt = 0.9
    volumes = grid.cell_volumes.ravel()
    full = sp.diags(volumes) - theta * dt * matrix
    rhs = volumes * (u.ravel() + source.ravel()) + (1 - theta) * dt * (matrix @ u.ravel())
    expected = spla.spsolve(full.tocsc(), rhs).reshape(grid.shape)
    got = solver.step(u, dt, source)
    isolated = np.abs(matrix.diagonal()) == 0
    assert solver.active_cells == int((~isolated).sum()) < grid.size // 2
    np.testing.assert_array_equal(got.ravel()[isolated], (u + source).ravel()[isolated])
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


def test_blas_threads_are_limited_and_restored():
    from pfdem.blas_threads import blas_thread_counts, limited_blas_threads

    before = blas_thread_counts()
    with limited_blas_threads(1):
        assert all(n == 1 for n in blas_thread_counts())
    assert blas_thread_counts() == before
    with pytest.raises(ValueError, match="n_threads"), limited_blas_threads(0):
        pass


@pytest.mark.parametrize("name", sorted(DiffusionSolver.registry))
def test_reactive_step_matches_direct_solve_and_balances(name):
    """(V(1+a) - Δt K) u¹ = V(u⁰ + Δs): a direct solve, and Σ V((1+a)u¹ - u⁰ - Δs) = 0."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from pfdem.operators import diffusion_matrix

    grid = Grid((26, 18), geometry="axisymmetric")
    rng = np.random.default_rng(5)
    diffusivity = np.where(rng.random(grid.shape) > 0.3, 20.0, 0.0)
    reaction = np.where(rng.random(grid.shape) > 0.7, 5.0 * rng.random(grid.shape), 0.0)
    u = rng.random(grid.shape)
    source = rng.normal(size=grid.shape) * 1e-2
    solver = make_diffusion_solver(name, grid, amg_tolerance=1e-12)
    solver.set_diffusivity(diffusivity)
    solver.step(u, 0.4)  # the a = 0 system is cached first (AMG's preconditioner)
    got = solver.step(u, 0.4, source, reaction=reaction)
    volumes = grid.cell_volumes.ravel()
    system = sp.diags(volumes * (1 + reaction.ravel())) - 0.4 * diffusion_matrix(grid, diffusivity)
    expected = spla.spsolve(system.tocsc(), volumes * (u + source).ravel())
    np.testing.assert_allclose(got.ravel(), expected, rtol=1e-9, atol=1e-11)
    balance = np.sum(volumes * ((1 + reaction.ravel()) * got.ravel() - (u + source).ravel()))
    assert abs(balance) < 1e-12 * np.sum(volumes * u.ravel())


def test_lu_ordering_follows_the_diffusive_share():
    grid = Grid((20, 20))
    solver = make_diffusion_solver("lu", grid)
    solver.set_diffusivity(np.ones(grid.shape))
    assert solver.ordering == "MMD_AT_PLUS_A"  # type: ignore[attr-defined]
    sparse = np.zeros(grid.shape)
    sparse[:5] = 1.0
    solver.set_diffusivity(sparse)
    assert solver.ordering == "COLAMD"  # type: ignore[attr-defined]


def _reactive_reference(grid, diffusivity, u, source, reaction, dt):
    """Direct solve of (V(1+a) - Δt K) u¹ = V(u + Δs) and the step without diffusion."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from pfdem.operators import diffusion_matrix

    volumes = grid.cell_volumes.ravel()
    mass = volumes * (1 + reaction.ravel())
    system = sp.diags(mass) - dt * diffusion_matrix(grid, diffusivity)
    rhs = volumes * (u + source).ravel()
    return spla.spsolve(system.tocsc(), rhs), rhs / mass, mass


def _front(grid, position):
    """A reaction band a = 3·6η(1-η) across a tanh front at ``position`` (rows)."""
    rows = np.arange(grid.shape[0])[:, None] * np.ones(grid.shape)
    eta = 0.5 * (1 - np.tanh((rows - position) / 2.0))
    return 3.0 * 6.0 * eta * (1.0 - eta)


def test_lu_reactive_steps_meet_the_accuracy_rule_and_reuse_the_factor():
    """A moving reaction front, steps alternating between two sizes: every step's D-norm
    error against a direct solve is within reactive_tolerance of its change, the balance is
    exact, and the lagged factors are reused (fewer factorisations than steps)."""
    grid = Grid((30, 14), geometry="axisymmetric")
    rng = np.random.default_rng(9)
    diffusivity = np.where(rng.random(grid.shape) > 0.4, 20.0, 1.0)
    solver = make_diffusion_solver("lu", grid)
    solver.set_diffusivity(diffusivity)
    tolerance = solver.reactive_tolerance  # type: ignore[attr-defined]
    u = rng.random(grid.shape)
    steps = 16
    for n in range(steps):
        dt = 0.4 if n % 4 < 2 else 0.4 * np.sqrt(2.0)
        reaction = _front(grid, 8.0 + 0.05 * n)
        source = 1e-2 * reaction
        got = solver.step(u, dt, source, reaction=reaction).ravel()
        expected, unchanged, mass = _reactive_reference(grid, diffusivity, u, source, reaction, dt)
        error = np.sqrt(np.sum(mass * (got - expected) ** 2))
        change = np.sqrt(np.sum(mass * (expected - unchanged) ** 2))
        assert error <= tolerance / (1 - tolerance) * change
        volumes = grid.cell_volumes.ravel()
        balance = np.sum(mass * got) - np.sum(volumes * (u + source).ravel())
        assert abs(balance) < 1e-12 * np.sum(volumes * u.ravel())
        u = got.reshape(grid.shape)
    assert solver.lagged.factorisations < steps / 2  # type: ignore[attr-defined]


def test_lu_reactive_solve_to_round_off_and_the_iteration_rule():
    """A tight tolerance reproduces the direct solve; a lagged factor that fails the first
    iteration (drift limit disabled) is replaced by an exact one within the step."""
    from pfdem.lagged_factor import LaggedFactors

    grid = Grid((24, 12))
    rng = np.random.default_rng(4)
    diffusivity = np.where(rng.random(grid.shape) > 0.5, 10.0, 1.0)
    u = rng.random(grid.shape)
    solver = make_diffusion_solver("lu", grid)
    solver.reactive_tolerance = 1e-12  # type: ignore[attr-defined]
    solver.set_diffusivity(diffusivity)
    for position in (6.0, 6.5, 7.0):
        reaction = _front(grid, position)
        got = solver.step(u, 0.3, None, reaction=reaction).ravel()
        expected, _, _ = _reactive_reference(grid, diffusivity, u, 0 * u, reaction, 0.3)
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
    strict = make_diffusion_solver("lu", grid)
    strict.set_diffusivity(diffusivity)
    strict.lagged = LaggedFactors(3, 1e9, 1)  # type: ignore[attr-defined]
    strict.step(u, 0.3, None, reaction=_front(grid, 6.0))
    assert strict.last_iterations == 1  # type: ignore[attr-defined]
    reaction = _front(grid, 14.0)  # the band moved by 8 rows: a poor preconditioner
    got = strict.step(u, 0.3, None, reaction=reaction).ravel()
    assert strict.last_iterations == 2  # type: ignore[attr-defined]
    assert strict.lagged.factorisations == 2  # type: ignore[attr-defined]
    expected, unchanged, mass = _reactive_reference(grid, diffusivity, u, 0 * u, reaction, 0.3)
    error = np.sqrt(np.sum(mass * (got - expected) ** 2))
    assert error <= 1e-10 * np.sqrt(np.sum(mass * (expected - unchanged) ** 2))


def test_lu_reactive_step_with_a_below_minus_one_is_solved_directly():
    """1 + a ≤ 0 (η overshooting [0, 1]): not positive definite, solved by sparse LU."""
    grid = Grid((10, 8))
    rng = np.random.default_rng(1)
    diffusivity = np.full(grid.shape, 5.0)
    u = rng.random(grid.shape)
    reaction = np.where(rng.random(grid.shape) > 0.9, -1.2, 0.5)
    solver = make_diffusion_solver("lu", grid)
    solver.set_diffusivity(diffusivity)
    got = solver.step(u, 0.1, None, reaction=reaction).ravel()
    expected, _, _ = _reactive_reference(grid, diffusivity, u, 0 * u, reaction, 0.1)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
