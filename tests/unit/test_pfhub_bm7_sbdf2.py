"""SBDF2 on PFHub BM7: its pass, its order in Δt, its step rule and its accuracy at that step."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfdem.verification import pfhub_bm7 as bm7
from pfdem.verification import pfhub_bm7_kernels as kernels
from pfdem.verification.convergence import ORDER_THRESHOLD, observed_order


def _well(e: np.ndarray) -> np.ndarray:
    return -2 * e * (1 - e) * (1 - 2 * e)


@pytest.mark.parametrize(("nx", "t_new"), [(24, 2.3), (400, 8.0)])
def test_sbdf2_pass_equals_the_numpy_formula(nx: int, t_new: float) -> None:
    """The row-wise recurrence of S and the ghost rows equal the per-cell tanh formulas."""
    ny = nx // 2
    dx = 1.0 / nx
    x, y = (np.arange(nx) + 0.5) * dx, (np.arange(ny) + 0.5) * dx
    dt = 0.4
    b = 2 * dt * bm7.KAPPA / 3
    rng = np.random.default_rng(5)
    eta = bm7.exact_solution(x, y, t_new - dt) + 0.01 * rng.normal(size=(nx, ny))
    previous = eta + 0.01 * rng.normal(size=eta.shape)
    ghosts = bm7.exact_solution(x, np.array([-0.5 * dx, (ny + 0.5) * dx]), t_new)
    expected = (4 * eta - previous) / 3 + 2 * dt / 3 * (
        2 * _well(eta) - _well(previous) + bm7.source_term(x, y, t_new)
    )
    expected[:, 0] += b * ghosts[:, 0] / dx**2
    expected[:, -1] += b * ghosts[:, 1] / dx**2

    history = np.ascontiguousarray((-(previous + 2 * dt * _well(previous)) / 3).T)
    rhs = np.empty((ny, nx))
    kernels.sbdf2_rhs(np.ascontiguousarray(eta.T), history, x, dx, t_new, dt, b, rhs)
    np.testing.assert_allclose(rhs.T, expected, rtol=0, atol=1e-13)
    np.testing.assert_allclose(history.T, -(eta + 2 * dt * _well(eta)) / 3, rtol=0, atol=1e-15)


def test_sbdf2_is_second_order_in_time() -> None:
    """Same grid (nx = 48), t = 1: the error against a 256-step ARS(2,2,2) reference."""
    nx, end_time = 48, 1.0
    reference = bm7.imex_final(nx, 256, end_time)
    steps = [4, 8, 16]
    errors = [
        float(np.sqrt(np.mean((bm7.sbdf2_final(nx, n, end_time) - reference) ** 2))) for n in steps
    ]
    order = observed_order(steps, errors)
    assert order >= ORDER_THRESHOLD
    assert order < 2.5  # the scheme's order, not a lucky cancellation


def test_sbdf2_step_rule_and_accuracy_at_equal_error() -> None:
    """One cell of interface advance per step, capped by the extrapolated well's stability."""
    assert pytest.approx(0.8 * 4 / 3 / 2) == bm7.SBDF2_REACTION_STEP_LIMIT
    # nx = 128: the cap binds (Δx/max|α_t| = 0.58); nx = 192: the accuracy target does
    assert bm7.imex_step_size(128, 1.0, bm7.SBDF2_REACTION_STEP_LIMIT) == pytest.approx(
        bm7.SBDF2_REACTION_STEP_LIMIT
    )
    error, steps = bm7.l2_error_sbdf2(128)
    assert steps == math.ceil(8.0 / bm7.SBDF2_REACTION_STEP_LIMIT)
    explicit = bm7.l2_error(128)
    assert explicit < error <= 1.05 * explicit  # "equal error" of the imex_bm7 bench
    assert steps < 0.1 * math.ceil(8.0 / (0.8 * 2 / (8 * bm7.KAPPA * 128**2 + 2)))


@pytest.mark.parametrize(("z", "stable"), [(-1.3, True), (-4.0 / 3.0 + 1e-9, True), (-1.4, False)])
def test_sbdf2_extrapolated_well_stability_bound(z: float, stable: bool) -> None:
    """y' = λy with λ explicit: 3ζ² - 4ζ + 1 = 2z(2ζ - 1), z = λΔt; |ζ| ≤ 1 iff z ≥ -4/3."""
    roots = np.roots([3.0, -(4.0 + 4.0 * z), 1.0 + 2.0 * z])
    assert (np.abs(roots).max() <= 1.0) == stable
    # the step limit keeps z = -2hΔt inside: -2 × 0.8 × (4/3)/2 = -1.07
    assert -2.0 * bm7.SBDF2_REACTION_STEP_LIMIT > -4.0 / 3.0
