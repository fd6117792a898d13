"""Lagged-reaction preconditioner of the reactive solve: the drift bound, the refactorisation
rule, the shifted operator and the refactorised envelope factor."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from pfdem.envelope_cholesky import EnvelopeCholesky
from pfdem.grid import Grid
from pfdem.lagged_factor import LaggedFactors, ShiftedMatrix, reaction_drift
from pfdem.operators import diffusion_matrix


def _operator(grid: Grid) -> tuple[sp.csr_matrix, np.ndarray]:
    """``K`` of a two-region map (every cell diffusive) and the cell volumes."""
    rng = np.random.default_rng(11)
    kappa = np.where(rng.random(grid.shape) > 0.5, 1.0, 30.0)
    return diffusion_matrix(grid, kappa).tocsr(), grid.cell_volumes.ravel()


def _diagonal_positions(matrix: sp.csr_matrix) -> np.ndarray:
    rows = np.repeat(np.arange(matrix.shape[0]), np.diff(matrix.indptr))
    return np.flatnonzero(matrix.indices == rows)


def _reactive(k: sp.csr_matrix, volumes: np.ndarray, dt: float, a: np.ndarray) -> ShiftedMatrix:
    return ShiftedMatrix(k, -dt, volumes * (1.0 + a), _diagonal_positions(k))


@pytest.mark.parametrize("step_ratio", [1.0, math.sqrt(2.0), 0.6])
def test_drift_bounds_the_spectrum_of_the_preconditioned_system(step_ratio):
    """Every generalised eigenvalue of A x = λ M x lies in [min(r, ρ_min), max(r, ρ_max)]."""
    grid = Grid((9, 7), geometry="axisymmetric")
    k, volumes = _operator(grid)
    rng = np.random.default_rng(2)
    lagged = np.where(rng.random(volumes.size) > 0.5, 3.0 * rng.random(volumes.size), 0.0)
    reaction = lagged * (1.0 + 0.4 * rng.normal(size=volumes.size)).clip(0.0)
    dt_lagged = 0.7
    a = _reactive(k, volumes, dt_lagged * step_ratio, reaction).tocsr().toarray()
    m = _reactive(k, volumes, dt_lagged, lagged).tocsr().toarray()
    eigenvalues = sla.eigh(a, m, eigvals_only=True)
    rho = (1.0 + reaction) / (1.0 + lagged)
    low, high = min(step_ratio, rho.min()), max(step_ratio, rho.max())
    assert eigenvalues.min() >= low * (1 - 1e-10)
    assert eigenvalues.max() <= high * (1 + 1e-10)
    drift = reaction_drift(reaction, lagged, step_ratio)
    assert eigenvalues.max() / eigenvalues.min() <= drift * (1 + 1e-10)
    assert drift == pytest.approx(high / low)
    assert reaction_drift(lagged, lagged) == 1.0


def test_shifted_matrix_is_scaled_base_plus_diagonal():
    grid = Grid((8, 6))
    k, volumes = _operator(grid)
    diagonal = volumes * (1.0 + np.linspace(0.0, 2.0, volumes.size))
    shifted = ShiftedMatrix(k, -0.3, diagonal, _diagonal_positions(k))
    explicit = (-0.3 * k + sp.diags(diagonal)).tocsr()
    x = np.random.default_rng(0).normal(size=volumes.size)
    np.testing.assert_allclose(shifted @ x, explicit @ x, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(shifted.tocsr().toarray(), explicit.toarray(), rtol=1e-14)
    with pytest.raises(ValueError, match="one entry per row"):
        ShiftedMatrix(k, -0.3, diagonal[:-1], _diagonal_positions(k))


def test_refactorised_envelope_factor_solves_the_new_matrix_and_refuses_other_patterns():
    grid = Grid((20, 9), geometry="axisymmetric")
    k, volumes = _operator(grid)
    first = _reactive(k, volumes, 2.0, np.zeros(volumes.size)).tocsr()
    second = _reactive(k, volumes, 0.5, np.linspace(0.0, 4.0, volumes.size)).tocsr()
    factor = EnvelopeCholesky(first)
    b = np.random.default_rng(1).normal(size=volumes.size)
    again = factor.refactorised(second)
    assert again is not None
    np.testing.assert_allclose(again.solve(b), EnvelopeCholesky(second).solve(b), rtol=1e-12)
    np.testing.assert_allclose(factor.solve(b), EnvelopeCholesky(first).solve(b), rtol=0)
    band = -1e-3 * np.ones(volumes.size - 3)
    other = (second + sp.diags([band, band], [3, -3])).tocsr()  # two more stored diagonals
    assert factor.refactorised(other) is None


def test_refactorisation_rule_counts():
    """Reuse within the drift limit, one factor per step size, refresh on demand."""
    calls: list[int] = []

    def factorise() -> object:
        calls.append(1)
        return object()

    factors = LaggedFactors(size=3, drift_limit=1.3, iteration_limit=1)
    a = np.array([0.0, 1.0, 2.0])
    first = factors.factor_for(1.0, a, factorise)
    assert len(calls) == 1 and first.reaction is not a
    assert factors.factor_for(1.0, a * 1.1, factorise) is first  # drift ≤ 1.1/1.0·... < 1.3
    assert len(calls) == 1
    other_step = factors.factor_for(math.sqrt(2.0), a, factorise)  # r = √2 > 1.3
    assert len(calls) == 2 and other_step is not first
    assert factors.factor_for(1.0, a, factorise) is first  # kept: back to the first step
    drifted = factors.factor_for(1.0, a * 1.6, factorise)  # ρ = (1 + 3.2)/(1 + 2) = 1.4
    assert len(calls) == 3 and drifted is not first
    assert factors.factor_for(1.0, a * 1.6, factorise, fresh=True) is not drifted
    assert len(calls) == 4 and factors.factorisations == 4
    assert factors.factor_for(1.0, np.zeros(2), factorise) is not None  # new size: new factor
    assert len(calls) == 5
    factors.clear()
    factors.factor_for(1.0, a, factorise)
    assert len(calls) == 6
    with pytest.raises(ValueError, match="drift_limit"):
        LaggedFactors(3, 1.0, 1)
    with pytest.raises(ValueError, match="iteration_limit"):
        LaggedFactors(3, 1.3, 0)
