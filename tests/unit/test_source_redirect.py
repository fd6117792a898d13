"""Exchange targets of non-diffusive cells (issue 8): conservation, gather, scatter, refusals."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.coupling.diffusivity_map import (
    connected_map,
    exchange_redirect,
    nearest_diffusive,
    non_diffusive,
)
from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters
from pfdem.phasefield.redirect import SourceRedirect

FILM, PORE, FLOOR = 5.0, 50.0, 0.5  # the floor cuts off the band's ends (κ_c < 0.1 film)


def disc_model(geometry: str, scheme: str = "explicit", cut_off: bool = False) -> PhaseFieldModel:
    """A tanh disc pressed into a plate (loaded contact), supersaturated pore, connected map
    (``cut_off``: κ_c = 0 in its cells below the floor)."""
    grid = Grid((40, 40), geometry=geometry)  # type: ignore[arg-type]
    kappa = gradient_coefficient(1.0, 6.0)
    i, j = np.indices(grid.shape, dtype=float) + 0.5
    centre_i = 0.0 if geometry == "axisymmetric" else 20.0
    eta = equilibrium_profile(np.hypot(i - centre_i, j - 20.0) - 12.0, kappa, 1.0)[None]
    plate = np.zeros(grid.shape, dtype=bool)
    plate[:, :10] = True
    zone = plate & (eta[0] >= 0.1)
    c = np.where(eta[0] > 0.5, 1.0, 1.3)
    a_s = np.where(zone, 1.8, 1.0)
    diffusivity = connected_map(eta, zone, FILM, PORE, plate)
    if cut_off:
        diffusivity[diffusivity < FLOOR] = 0.0
    params = PhaseFieldParameters(1.0, kappa, k_diss=0.2, k_prec=0.4, beta=5.0)
    model = PhaseFieldModel(
        grid,
        params,
        eta,
        c,
        make_diffusion_solver("lu", grid),
        diffusivity,
        solid_activity=a_s,
        allen_cahn_scheme=scheme,
    )
    model.set_exchange_targets(exchange_redirect(diffusivity, grid.cell_volumes, FLOOR))
    return model


def test_nearest_diffusive_cell_is_outside_and_nearest():
    dead = np.zeros((6, 5), dtype=bool)
    dead[1:4, 1:4] = True
    target = nearest_diffusive(dead)
    assert target.shape == (dead.sum(),)
    assert not dead.ravel()[target].any()
    cells, alive = np.argwhere(dead), np.argwhere(~dead)
    rows, cols = np.unravel_index(target, dead.shape)
    brute = np.hypot(*(cells[:, None, :] - alive[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    np.testing.assert_allclose(np.hypot(rows - cells[:, 0], cols - cells[:, 1]), brute)


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_scatter_keeps_the_volume_sum_and_empties_dead_cells(geometry):
    grid = Grid((12, 9), geometry=geometry)  # type: ignore[arg-type]
    dead = np.zeros(grid.shape, dtype=bool)
    dead[2:7, 3:6] = True
    volumes = grid.cell_volumes
    redirect = SourceRedirect.build(np.flatnonzero(dead), nearest_diffusive(dead), volumes)
    increment = np.random.default_rng(3).normal(size=grid.shape)
    total = float(np.sum(volumes * increment))
    redirect.scatter(increment)
    assert np.all(increment[dead] == 0.0)
    assert abs(np.sum(volumes * increment) - total) <= 1e-13 * np.sum(np.abs(volumes))


@pytest.mark.parametrize("path", ["fused", "array"])
@pytest.mark.parametrize("scheme", ["explicit", "semi_implicit"])
@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_redirect_conserves_solute_plus_solid_every_step(geometry, scheme, path):
    model = disc_model(geometry, scheme)
    redirect = model.redirect
    assert redirect is not None and redirect.dead.size > 50  # the band's cut-off ends
    step = model.step if path == "fused" else model._array_step
    eta_dead = model.eta[0].ravel()[redirect.dead].copy()
    mass = model.conserved_mass()
    for _ in range(40):
        step(model.suggest_dt())
        now = model.conserved_mass()
        assert abs(now - mass) <= 1e-12 * abs(mass)
        mass = now
    assert np.abs(model.eta[0].ravel()[redirect.dead] - eta_dead).max() > 1e-4


@pytest.mark.parametrize("path", ["fused", "array"])
@pytest.mark.parametrize("scheme", ["explicit", "semi_implicit"])
def test_cut_off_cells_keep_their_solute_while_their_phase_moves(scheme, path):
    # κ_c = 0 in the dead cells: without the redirect -βΔη would stay in them
    model = disc_model("axisymmetric", scheme, cut_off=True)
    redirect = model.redirect
    assert redirect is not None
    step = model.step if path == "fused" else model._array_step
    c_dead = model.c.ravel()[redirect.dead].copy()
    eta_dead = model.eta[0].ravel()[redirect.dead].copy()
    for _ in range(40):
        step(model.suggest_dt())
    assert np.abs(model.eta[0].ravel()[redirect.dead] - eta_dead).max() > 1e-4
    np.testing.assert_array_equal(model.c.ravel()[redirect.dead], c_dead)


def test_dead_cells_take_the_tilt_with_their_targets_solute():
    model = disc_model("cartesian")
    redirect = model.redirect
    assert redirect is not None
    eta0 = model.eta.copy()
    model.c.ravel()[redirect.dead] = 1.0 + 0.7 * model.c.ravel()[redirect.target]  # differs
    c_target = model.c.ravel()[redirect.target].copy()
    dt = model.suggest_dt()
    model.step(dt)
    reference = disc_model("cartesian")
    reference.set_exchange_targets(None)
    reference.c.ravel()[redirect.dead] = c_target
    reference.step(dt)
    # η of a dead cell (explicit step): what it would do with its target's c in its own place
    moving = np.abs(model.eta[0] - eta0[0]).ravel()[redirect.dead] > 1e-9
    assert moving.sum() > 10
    np.testing.assert_allclose(
        model.eta[0].ravel()[redirect.dead][moving],
        reference.eta[0].ravel()[redirect.dead][moving],
        rtol=1e-12,
        atol=1e-15,
    )


def test_no_dead_cell_no_redirect_and_imex_refuses():
    assert exchange_redirect(np.ones((4, 4)), np.ones((4, 4)), 0.5) is None
    assert exchange_redirect(np.zeros((4, 4)), np.ones((4, 4)), 0.5) is None
    diffusivity = np.ones((4, 4))
    diffusivity[1, 1] = 0.0
    redirect = exchange_redirect(diffusivity, np.ones((4, 4)), 0.0)
    assert redirect is not None and list(redirect.dead) == [5]
    assert non_diffusive(diffusivity).ravel()[redirect.target].sum() == 0
    model = disc_model("cartesian")
    imex = PhaseFieldModel(
        model.grid,
        model.params,
        model.eta,
        model.c,
        make_diffusion_solver("lu", model.grid),
        model.diffusivity,
        allen_cahn_scheme="imex_rk2",
    )
    with pytest.raises(ValueError, match="imex_rk2"):
        imex.set_exchange_targets(model.redirect)
    with pytest.raises(ValueError, match="grid shape"):
        imex.set_exchange_targets(exchange_redirect(diffusivity, np.ones((4, 4)), 0.0))
