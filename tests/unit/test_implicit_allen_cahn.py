"""The "imex_rk2" Allen-Cahn scheme: Helmholtz solves, order in Δt, conservation, step rule."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.operators import Laplacian
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient
from pfdem.phasefield.implicit_allen_cahn import HelmholtzSolver, dct_laplacian_eigenvalues
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters
from pfdem.verification.pfhub_bm7 import _PeriodicDirichletSolver


@pytest.mark.parametrize(
    ("shape", "geometry"),
    [
        ((17, 12), "cartesian"),
        ((30, 1), "cartesian"),
        ((6, 5, 7), "cartesian"),
        ((16, 11), "axisymmetric"),
    ],
)
def test_helmholtz_solve_inverts_the_model_laplacian(shape, geometry):
    grid = Grid(shape, spacing=0.5, geometry=geometry)  # type: ignore[arg-type]
    rhs = np.random.default_rng(1).normal(size=shape)
    solver = HelmholtzSolver(grid)
    for diagonal, coefficient in [(1.0, 0.0), (1.3, 2.5), (1.0, 40.0)]:
        x = solver.solve(rhs, diagonal, coefficient)
        residual = diagonal * x - coefficient * Laplacian(grid)(x) - rhs
        assert np.abs(residual).max() < 1e-11 * (1.0 + coefficient)
    assert solver.spectral == (geometry == "cartesian")


def test_dct_eigenvalues_are_those_of_the_stencil():
    grid = Grid((8, 4), spacing=0.5)
    dense = np.stack([Laplacian(grid)(e.reshape(grid.shape)).ravel() for e in np.eye(32)])
    eigenvalues = dct_laplacian_eigenvalues(grid.shape, 0.5)
    assert eigenvalues[0, 0] == 0.0
    np.testing.assert_allclose(
        np.sort(eigenvalues.ravel()), np.linalg.eigvalsh(dense), rtol=0, atol=1e-12
    )


def test_periodic_dirichlet_solver_inverts_its_stencil():
    nx, ny, dx, b = 12, 7, 0.1, 0.03
    rhs = np.random.default_rng(2).normal(size=(ny, nx))  # (ny, nx): x contiguous
    x = _PeriodicDirichletSolver(nx, ny, dx).solve(rhs, b)
    padded = np.zeros((ny + 2, nx))
    padded[1:-1] = x
    lap = (np.roll(x, 1, 1) + np.roll(x, -1, 1) + padded[2:] + padded[:-2] - 4 * x) / dx**2
    assert np.abs(x - b * lap - rhs).max() < 1e-12


def _disc(scheme, grid, tilt=None, max_eta_change=0.05):
    """A shrinking disc (curvature + tilt); coupled to a loaded solute when ``tilt`` is None."""
    kappa = gradient_coefficient(1.0, 6.0)
    i, j = np.indices(grid.shape, dtype=float) + 0.5
    eta = equilibrium_profile(np.hypot(i - 4.0, j - 16.0) - 10.0, kappa, 1.0)[None]
    coupled = tilt is None
    params = PhaseFieldParameters(1.0, kappa, k_diss=3.0, k_prec=0.5, beta=60.0)
    return PhaseFieldModel(
        grid,
        params,
        eta,
        np.ones(grid.shape),
        make_diffusion_solver("lu", grid),
        np.where(eta[0] > 0.9, 0.0, 20.0),
        solid_activity=np.where(i < 8, 2.0, 1.0) if coupled else None,
        prescribed_tilt=None if coupled else np.full(grid.shape, tilt),
        allen_cahn_scheme=scheme,
        max_eta_change=max_eta_change,
    )


def _run(model, end, steps):
    for _ in range(steps):
        model.step(end / steps)
    return model


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_prescribed_tilt_is_second_order_in_time(geometry):
    grid = Grid((24, 32), geometry=geometry)  # type: ignore[arg-type]
    end = 4.0
    explicit_limit = _disc("explicit", grid, 0.05).suggest_dt()
    reference = _run(_disc("imex_rk2", grid, 0.05), end, 256)
    errors = [
        float(np.abs(_run(_disc("imex_rk2", grid, 0.05), end, n).eta - reference.eta).max())
        for n in (16, 32)
    ]
    assert end / 16 > 4 * explicit_limit  # far beyond the explicit diffusion limit
    assert np.log2(errors[0] / errors[1]) > 1.8
    assert errors[1] < 1e-3


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_coupled_steps_conserve_and_converge_to_explicit(geometry):
    grid = Grid((24, 32), geometry=geometry)  # type: ignore[arg-type]
    end = 1.0
    explicit = _disc("explicit", grid)
    assert explicit.chemical_stiffness > 200
    limit = explicit.suggest_dt()
    reference = _run(explicit, end, int(np.ceil(end / (0.125 * limit))))
    errors = []
    for factor in (8.0, 4.0):
        model = _disc("imex_rk2", grid)
        m0 = model.conserved_mass()
        _run(model, end, round(end / (factor * limit)))
        assert abs(model.conserved_mass() - m0) / m0 < 1e-12
        errors.append(float(np.abs(model.eta - reference.eta).max()))
    assert np.log2(errors[0] / errors[1]) > 0.8  # first order (exchange split off)
    assert errors[1] < 1e-2  # max |Δη| against the fine explicit run, at 4× its limit


def test_step_follows_the_accuracy_target_not_the_stability_limit():
    grid = Grid((24, 32))
    model = _disc("imex_rk2", grid, 0.05, max_eta_change=0.02)
    explicit_limit = _disc("explicit", grid, 0.05).suggest_dt()
    for _ in range(5):
        dt = model.suggest_dt()
        previous = model.eta.copy()
        model.step(dt)
        change = float(np.abs(model.eta - previous).max())
        assert change == pytest.approx(model.last_max_rate * dt, rel=1e-12)
        assert change <= 0.02 * 1.1  # rate of the previous step: within the ladder's slack
    assert model.suggest_dt() > 2.0 * explicit_limit
    assert model.suggest_dt() * model.last_max_rate <= 0.02
    assert model.suggest_dt() * model.last_max_rate > 0.02 / np.sqrt(2.0)


def _numpy_imex_step(solver, diffusion, eta, c, a_s, tilt, h, kappa, kinetics, dt):
    """ARS(2,2,2) and the implicit exchange written with array operations (the reference)."""
    from pfdem.phasefield.implicit_allen_cahn import DELTA, GAMMA

    k_diss, k_prec, beta = kinetics
    t = np.zeros(c.shape) if tilt is None else tilt

    def rate(e):
        return -2 * h * e * (1 - e) * (1 - 2 * e) - t * 6 * e * (1 - e)

    increment = np.empty_like(eta)
    for j, field in enumerate(eta):
        r0 = rate(field)
        stage = solver.solve(field + GAMMA * dt * r0, 1.0, GAMMA * dt * kappa)
        d = (stage - field) / (GAMMA * dt) - r0
        rhs = field + dt * ((1 - GAMMA) * d + DELTA * r0 + (1 - DELTA) * rate(stage))
        increment[j] = solver.solve(rhs, 1.0, GAMMA * dt * kappa) - field
    if tilt is not None:
        return eta + increment, diffusion.step(c, dt, -beta * increment.sum(axis=0))
    k = np.where(a_s - c > 0, k_diss, k_prec)
    weight = 6 * eta * (1 - eta)
    reaction = beta * dt * k * weight.sum(axis=0)
    source = -beta * increment.sum(axis=0) + reaction * a_s
    c_new = diffusion.step(c, dt, source, reaction=reaction)
    return eta + increment - dt * k * (a_s - c_new) * weight, c_new


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
@pytest.mark.parametrize("coupled", [True, False])
def test_fused_imex_step_equals_the_array_formulas(geometry, coupled):
    from pfdem.phasefield.implicit_allen_cahn import imex_rk2_step

    grid = Grid((14, 11), spacing=0.7, geometry=geometry)  # type: ignore[arg-type]
    rng = np.random.default_rng(5)
    eta = rng.random((2, *grid.shape))
    c, a_s = 1.0 + rng.random(grid.shape), 1.0 + rng.random(grid.shape)
    tilt = None if coupled else rng.normal(size=grid.shape)
    args = (c, a_s, tilt, 1.3, 0.8, (3.0, 0.5, 2.0), 0.4)
    solver = HelmholtzSolver(grid)
    diffusion = make_diffusion_solver("lu", grid)
    diffusion.set_diffusivity(0.5 + rng.random(grid.shape))
    eta_ref, c_ref = _numpy_imex_step(solver, diffusion, eta, *args)
    eta_new, c_new, rate = imex_rk2_step(solver, diffusion, eta, *args)
    np.testing.assert_allclose(eta_new, eta_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(c_new, c_ref, rtol=0, atol=1e-12)
    assert rate == pytest.approx(np.abs(eta_new - eta).max() / 0.4, rel=1e-12)
