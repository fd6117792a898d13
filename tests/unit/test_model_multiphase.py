"""Several phase fields: conservation of ∫(c + β Σ η_j) and per-phase kinetics."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.diffusion import DiffusionSolver, DirectLUSolver, make_diffusion_solver
from pfdem.grid import Grid
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters


def _discs(shape, centres, radius, kappa):
    i, j = np.indices(shape, dtype=float) + 0.5
    return np.stack(
        [equilibrium_profile(np.hypot(i - a, j - b) - radius, kappa, 1.0) for a, b in centres]
    )


@pytest.mark.parametrize("solver", sorted(DiffusionSolver.registry))
@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_three_grains_conserve_solute_plus_solid(solver, geometry):
    grid = Grid((48, 48), geometry=geometry)  # type: ignore[arg-type]
    kappa = gradient_coefficient(1.0, 6.0)
    eta = _discs(grid.shape, [(14, 14), (34, 16), (24, 36)], 8.0, kappa)
    solid = eta.max(axis=0) > 0.5
    a_s = np.where(np.indices(grid.shape)[0] < 20, 1.8, 1.0)  # loaded on one side
    c = np.where(solid, 1.0, 1.3)  # supersaturated pore: precipitation where a_s = 1
    diffusivity = np.where(solid, 0.0, 50.0)
    params = PhaseFieldParameters(1.0, kappa, k_diss=0.2, k_prec=0.1, beta=5.0)
    model = PhaseFieldModel(
        grid, params, eta, c, make_diffusion_solver(solver, grid), diffusivity, solid_activity=a_s
    )
    m0 = model.conserved_mass()
    start = model.eta.sum(axis=(1, 2))
    for _ in range(300):
        model.step(model.suggest_dt())
    assert abs(model.conserved_mass() - m0) / m0 < 1e-10
    change = model.eta.sum(axis=(1, 2)) - start
    assert np.all(change != 0.0)
    # grain 0 lies in the loaded region (a_s = 1.8), grain 1 (same size) outside it
    assert change[0] < change[1]


def test_3d_grain_conserves_and_dissolves_under_load():
    grid = Grid((20, 20, 20))
    kappa = gradient_coefficient(1.0, 6.0)
    i, j, k = np.indices(grid.shape, dtype=float) + 0.5
    eta = equilibrium_profile(
        np.sqrt((i - 10) ** 2 + (j - 10) ** 2 + (k - 10) ** 2) - 6.0, kappa, 1.0
    )[None]
    diffusivity = np.where(eta[0] > 0.5, 0.0, 20.0)
    params = PhaseFieldParameters(1.0, kappa, k_diss=0.2, k_prec=0.1, beta=5.0)
    model = PhaseFieldModel(
        grid,
        params,
        eta,
        np.ones(grid.shape),
        make_diffusion_solver("lu", grid),
        diffusivity,
        solid_activity=np.full(grid.shape, 1.5),
    )
    m0, solid0 = model.conserved_mass(), model.eta.sum()
    for _ in range(100):
        model.step(model.suggest_dt())
    assert abs(model.conserved_mass() - m0) / m0 < 1e-12
    assert model.eta.sum() < solid0 and model.c.max() > 1.0


@pytest.mark.parametrize("prescribed", [False, True])
def test_fused_step_matches_rate_then_update(prescribed):
    """The one-pass 2D step gives the same η, c and max rate as rate + update + source."""
    grid = Grid((40, 30), geometry="axisymmetric")
    kappa = gradient_coefficient(1.0, 6.0)
    rng = np.random.default_rng(4)
    eta = _discs(grid.shape, [(12, 10), (28, 20)], 7.0, kappa)
    c = 1.0 + 0.3 * rng.random(grid.shape)
    a_s = 1.0 + rng.random(grid.shape)
    diffusivity = np.where(eta.max(axis=0) > 0.5, 0.0, 30.0)
    tilt = 0.05 * rng.normal(size=grid.shape) if prescribed else None
    params = PhaseFieldParameters(1.0, kappa, k_diss=0.2, k_prec=0.1, beta=5.0)

    def build():
        return PhaseFieldModel(
            grid,
            params,
            eta,
            c,
            make_diffusion_solver("lu", grid),
            diffusivity,
            solid_activity=a_s,
            prescribed_tilt=tilt,
        )

    fused, reference = build(), build()
    dt = 0.5 * fused.suggest_dt()
    for _ in range(3):
        rate = reference.allen_cahn_rate(reference.tilt()).copy()
        reference.eta += dt * rate
        source = -params.beta * dt * rate.sum(axis=0)
        reference.c = reference.diffusion.step(reference.c, dt, source)
        fused.step(dt)
        np.testing.assert_allclose(fused.eta, reference.eta, rtol=0, atol=1e-14)
        np.testing.assert_allclose(fused.c, reference.c, rtol=0, atol=1e-13)
        assert fused.last_max_rate == pytest.approx(float(np.abs(rate).max()), rel=1e-14)


def _stiff_film(scheme, grid):
    """Slab under a loaded film with a stiff η-c exchange (1.5βk = 270 ≫ ρκ ≈ 29)."""
    kappa = gradient_coefficient(1.0, 6.0)
    y = grid.centers(1)[None, :]
    x = grid.centers(0)[:, None]
    eta = np.broadcast_to(equilibrium_profile(y - 12.0, kappa, 1.0), grid.shape).copy()[None]
    film = x < grid.shape[0] / 2
    a_s = np.where(film, 2.0, 1.0) * np.ones(grid.shape)
    diffusivity = np.where(eta[0] > 0.9, 0.0, np.where(film, 0.5, 50.0))
    params = PhaseFieldParameters(1.0, kappa, k_diss=3.0, k_prec=0.0, beta=60.0)
    return PhaseFieldModel(
        grid,
        params,
        eta,
        np.ones(grid.shape),
        make_diffusion_solver("lu", grid),
        diffusivity,
        solid_activity=a_s,
        allen_cahn_scheme=scheme,
    )


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_semi_implicit_converges_to_explicit_and_conserves(geometry):
    """First order in Δt towards a fine explicit solution, with steps 2-4× the explicit
    limit (which the 1.5βk term sets here); ∫(c + βη) conserved to round-off."""
    grid = Grid((24, 30), geometry=geometry)  # type: ignore[arg-type]
    end = 1.0
    reference = _stiff_film("explicit", grid)
    limit = reference.suggest_dt()
    assert reference.chemical_stiffness > 200
    n = int(np.ceil(end / (0.125 * limit)))
    for _ in range(n):
        reference.step(end / n)
    errors = []
    for factor in (4.0, 2.0):
        model = _stiff_film("semi_implicit", grid)
        m0 = model.conserved_mass()
        steps = round(end / (factor * limit))
        for _ in range(steps):
            model.step(end / steps)
        assert abs(model.conserved_mass() - m0) / m0 < 1e-12
        errors.append(float(np.abs(model.eta - reference.eta).max()))
    order = np.log2(errors[0] / errors[1])
    assert errors[1] < 1e-3
    assert order > 0.8


def test_semi_implicit_array_path_matches_fused(monkeypatch):
    # both paths take the same reactive solve (lagged factor, CG to 0.1 of the step's change
    # by default), whose stopping point moves with round-off differences of its inputs (c
    # 1.2e-10 apart on one machine): solve to round-off here, so the comparison tests the
    # two paths, not the solver's stopping point
    monkeypatch.setattr(DirectLUSolver, "reactive_tolerance", 1e-15)
    grid = Grid((24, 30))
    fused, arrays = _stiff_film("semi_implicit", grid), _stiff_film("semi_implicit", grid)
    dt = 5 * fused.suggest_dt()
    for _ in range(5):
        fused.step(dt)
        arrays._array_step(dt)
        np.testing.assert_allclose(fused.eta, arrays.eta, rtol=0, atol=1e-10)
        np.testing.assert_allclose(fused.c, arrays.c, rtol=0, atol=1e-10)


def test_unknown_scheme():
    grid = Grid((8, 8))
    with pytest.raises(ValueError, match="allen_cahn_scheme must be one of explicit"):
        PhaseFieldModel(
            grid,
            PhaseFieldParameters(1.0, 1.0, 0.1, 0.1, 1.0),
            np.zeros((1, 8, 8)),
            np.ones((8, 8)),
            make_diffusion_solver("lu", grid),
            np.ones((8, 8)),
            allen_cahn_scheme="crank",
        )
