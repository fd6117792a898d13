"""The fused 2D step (pfdem.phasefield.kernels) against the array formulas of the model."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.diffusion import make_diffusion_solver
from pfdem.grid import Grid
from pfdem.operators import PARALLEL_MIN_CELLS
from pfdem.phasefield.model import PhaseFieldModel, PhaseFieldParameters


def _model(shape, scheme, prescribed, diffusive, geometry="cartesian", phases=2):
    grid = Grid(shape, geometry=geometry)
    rng = np.random.default_rng(7)
    eta = rng.random((phases, *shape))
    c = 1.0 + 0.2 * rng.random(shape)
    diffusivity = np.where(rng.random(shape) < 0.5, 0.0, 3.0) if diffusive else np.zeros(shape)
    return PhaseFieldModel(
        grid,
        PhaseFieldParameters(1.0, 3.65, k_diss=0.5, k_prec=0.05, beta=6.0),
        eta,
        c,
        make_diffusion_solver("lu", grid),
        diffusivity,
        solid_activity=1.0 + rng.random(shape),
        prescribed_tilt=0.3 * (rng.random(shape) - 0.5) if prescribed else None,
        allen_cahn_scheme=scheme,
    )


CASES = [
    ("explicit", False),  # coupled tilt
    ("explicit", True),  # prescribed tilt
    ("semi_implicit", False),
]


@pytest.mark.parametrize(("scheme", "prescribed"), CASES)
@pytest.mark.parametrize("shape", [(1, 1), (1, 6), (6, 1), (2, 3), (9, 7)])
@pytest.mark.parametrize("diffusive", [False, True])
def test_fused_step_equals_the_array_step_on_small_and_degenerate_grids(
    scheme, prescribed, shape, diffusive
):
    """Every edge case of the row kernels (one row, one column, no interior) and both solute
    paths (c + Δs written by the kernel when no cell diffuses, the linear solve otherwise)."""
    geometry = "axisymmetric" if shape == (9, 7) else "cartesian"
    fused = _model(shape, scheme, prescribed, diffusive, geometry)
    arrays = _model(shape, scheme, prescribed, diffusive, geometry)
    dt = 0.5 * fused.suggest_dt()
    for _ in range(3):
        fused.step(dt)
        arrays._array_step(dt)
        np.testing.assert_allclose(fused.eta, arrays.eta, rtol=0, atol=1e-14)
        np.testing.assert_allclose(fused.c, arrays.c, rtol=0, atol=1e-13)
        if scheme == "explicit":
            assert fused.last_max_rate == pytest.approx(arrays.last_max_rate, rel=1e-14)


@pytest.mark.parametrize(("scheme", "prescribed"), CASES)
def test_parallel_fused_step_equals_the_array_step(scheme, prescribed):
    """A grid above PARALLEL_MIN_CELLS runs the threaded kernel; no diffusive cell."""
    shape = (330, 310)
    assert shape[0] * shape[1] >= PARALLEL_MIN_CELLS
    fused = _model(shape, scheme, prescribed, diffusive=False, phases=3)
    arrays = _model(shape, scheme, prescribed, diffusive=False, phases=3)
    dt = 0.5 * fused.suggest_dt()
    for _ in range(2):
        fused.step(dt)
        arrays._array_step(dt)
    np.testing.assert_allclose(fused.eta, arrays.eta, rtol=0, atol=1e-14)
    np.testing.assert_allclose(fused.c, arrays.c, rtol=0, atol=1e-13)
    assert fused.conserved_mass() == pytest.approx(arrays.conserved_mass(), rel=1e-14)


def test_max_rate_propagates_nan():
    """A NaN rate is the row maximum (the integer max over |r|'s bits ranks NaN above inf),
    so the step control sees it instead of a finite maximum of the other cells."""
    model = _model((4, 5), "explicit", False, diffusive=False)
    model.eta[0, 2, 3] = np.nan
    model.step(1e-3)
    assert np.isnan(model.last_max_rate)


def test_max_abs_coupled_tilt_and_state_check_match_numpy():
    """The four-way maximum is the maximum of the array formula, for every length mod 4;
    the one-pass state check says what min/max of η and finite sums say."""
    from pfdem.phasefield.kernels import max_abs_coupled_tilt, state_is_sound
    from pfdem.phasefield.tilt import coupled_tilt

    rng = np.random.default_rng(5)
    for size in (1, 2, 3, 4, 5, 103):
        c = rng.random(size) * 2.0
        a_s = 1.0 + rng.random(size)
        expected = float(np.max(np.abs(coupled_tilt(c, a_s, 0.7, 0.2))))
        assert max_abs_coupled_tilt(c, a_s, 0.7, 0.2) == expected
        eta = rng.random((2, size))
        assert state_is_sound(eta, a_s, c, -0.5, 1.5)
        for bad in (np.nan, 1.6, -0.6, np.inf):
            broken = eta.copy()
            broken[1, size - 1] = bad
            assert not state_is_sound(broken, a_s, c, -0.5, 1.5)
        for array in (a_s, c):
            keep = array[0]
            array[0] = np.inf
            assert not state_is_sound(eta, a_s, c, -0.5, 1.5)
            array[0] = np.nan
            assert not state_is_sound(eta, a_s, c, -0.5, 1.5)
            array[0] = keep
