"""A scenario's step bound (``PhaseFieldModel.suggest_dt(bound)``): the largest ladder step
within the bound for the schemes whose step is chosen for accuracy, never below the explicit
scheme's limit (with the exchange term), and no change at all to an explicit run."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.phasefield.free_energy import equilibrium_profile, gradient_coefficient
from pfdem.phasefield.model import LADDER_RATIO, PhaseFieldModel, PhaseFieldParameters


def _film(scheme: str) -> PhaseFieldModel:
    """Slab under a loaded film, stiff η-c exchange (1.5βk = 270 ≫ ρκ ≈ 29)."""
    grid = Grid((24, 30))
    kappa = gradient_coefficient(1.0, 6.0)
    y = grid.centers(1)[None, :]
    x = grid.centers(0)[:, None]
    eta = np.broadcast_to(equilibrium_profile(y - 12.0, kappa, 1.0), grid.shape).copy()[None]
    film = x < grid.shape[0] / 2
    return PhaseFieldModel(
        grid,
        PhaseFieldParameters(1.0, kappa, k_diss=3.0, k_prec=0.0, beta=60.0),
        eta,
        np.ones(grid.shape),
        make_diffusion_solver("lu", grid),
        np.where(eta[0] > 0.9, 0.0, np.where(film, 0.5, 50.0)),
        solid_activity=np.where(film, 2.0, 1.0) * np.ones(grid.shape),
        allen_cahn_scheme=scheme,
    )


def _on_ladder(model: PhaseFieldModel, dt: float) -> bool:
    rungs = math.log(dt / model.dt_ref, LADDER_RATIO)
    return abs(rungs - round(rungs)) < 1e-9


def test_an_explicit_step_ignores_any_bound():
    model = _film("explicit")
    free = model.suggest_dt()
    for bound in (free * 4, free, free / 3, free / 1000):
        assert model.suggest_dt(bound) == free


@pytest.mark.parametrize("scheme", ["semi_implicit", "imex_rk2"])
def test_an_accuracy_step_is_the_largest_ladder_step_within_the_bound(scheme):
    model = _film(scheme)
    explicit = _film("explicit").suggest_dt()
    free = model.suggest_dt()
    assert free > 1.5 * explicit  # the exchange no longer limits the step
    assert model.suggest_dt(2 * free) == free
    bound = 0.85 * free
    assert bound > explicit
    dt = model.suggest_dt(bound)
    assert _on_ladder(model, dt)
    assert dt <= bound < dt * LADDER_RATIO * (1 + 1e-12)


@pytest.mark.parametrize("scheme", ["semi_implicit", "imex_rk2"])
def test_a_bound_never_shortens_the_step_below_the_explicit_one(scheme):
    model = _film(scheme)
    explicit = _film("explicit").suggest_dt()
    dt = model.suggest_dt(explicit / 50)
    assert _on_ladder(model, dt)
    assert dt == pytest.approx(explicit, rel=1e-12)  # the explicit scheme's ladder step
