"""The compiled BM7 passes equal the NumPy formulas they replace (source, ghosts, steps)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfdem.phasefield.implicit_allen_cahn import DELTA, GAMMA
from pfdem.verification import pfhub_bm7 as bm7
from pfdem.verification import pfhub_bm7_kernels as kernels


def _coordinates(nx: int) -> tuple[np.ndarray, np.ndarray, float]:
    dx = 1.0 / nx
    return (np.arange(nx) + 0.5) * dx, (np.arange(nx // 2) + 0.5) * dx, dx


def _ghosts(x: np.ndarray, dx: float, ny: int, t: float) -> np.ndarray:
    return bm7.exact_solution(x, np.array([-0.5 * dx, (ny + 0.5) * dx]), t)


@pytest.mark.parametrize("nx", [16, 64, 200])
@pytest.mark.parametrize("t", [0.0, 3.3, 8.0])
def test_column_source_and_ghosts_equal_the_per_cell_formulas(nx: int, t: float) -> None:
    x, y, dx = _coordinates(nx)
    reference = bm7.source_term(x, y, t)
    ghosts = _ghosts(x, dx, y.size, t)
    alpha = bm7.interface_height(x, t)
    out = np.empty(y.size)
    for i in range(nx):
        low, high = kernels.column_source(
            *(a[i] for a in alpha), dx, math.exp(-2.0 * dx / kernels.S2K), out
        )
        np.testing.assert_allclose(out, reference[i], rtol=0, atol=1e-13)
        assert low == pytest.approx(ghosts[i, 0], abs=1e-15)
        assert high == pytest.approx(ghosts[i, 1], abs=1e-15)


@pytest.mark.parametrize("alpha", [-0.2, -0.01, 0.0, 0.26, 0.5, 0.52, 0.9])
def test_column_source_with_the_interface_anywhere(alpha: float) -> None:
    """Interface below, on, inside and above the column (ghost rows included)."""
    nx = 40
    _, y, dx = _coordinates(nx)
    a_t, a_x, a_xx = 0.01, 0.3, -2.0
    out = np.empty(y.size)
    low, high = kernels.column_source(
        alpha, a_t, a_x, a_xx, dx, math.exp(-2.0 * dx / kernels.S2K), out
    )
    u = (y - alpha) / kernels.S2K
    tanh = np.tanh(u)
    drive = (a_t - bm7.KAPPA * a_xx) / kernels.S2K
    np.testing.assert_allclose(out, 0.5 * (1 - tanh**2) * (drive - tanh * a_x**2), atol=1e-13)
    exact = 0.5 * (1 - np.tanh((np.array([-0.5, y.size + 0.5]) * dx - alpha) / kernels.S2K))
    np.testing.assert_allclose([low, high], exact, atol=1e-15)


def _numpy_euler(eta: np.ndarray, x: np.ndarray, dx: float, dt: float, steps: int) -> np.ndarray:
    """Forward Euler with padded arrays: periodic copies in x, exact ghost rows in y."""
    nx, ny = eta.shape
    y = (np.arange(ny) + 0.5) * dx
    for n in range(steps):
        t = n * dt
        padded = np.empty((nx + 2, ny + 2))
        padded[1:-1, 1:-1] = eta
        padded[1:-1, [0, -1]] = _ghosts(x, dx, ny, t)
        padded[0], padded[-1] = padded[-2], padded[1]
        c = padded[1:-1, 1:-1]
        lap = padded[2:, 1:-1] + padded[:-2, 1:-1] + padded[1:-1, 2:] + padded[1:-1, :-2] - 4 * c
        well = 2 * c * (1 - c) * (1 - 2 * c)
        eta = c + dt * (bm7.KAPPA * lap / dx**2 - well + bm7.source_term(x, y, t))
    return eta


def test_explicit_run_equals_the_numpy_step() -> None:
    x, y, dx = _coordinates(32)
    eta0 = bm7.exact_solution(x, y, 0.0)
    dt, steps = 0.02, 7
    reference = _numpy_euler(eta0.copy(), x, dx, dt, steps)
    final = kernels.explicit_run(eta0.copy(), np.empty_like(eta0), x, dx, 1.0 / dx**2, dt, steps)
    np.testing.assert_allclose(final, reference, rtol=0, atol=1e-13)


def test_imex_stage_passes_equal_the_numpy_formulas() -> None:
    x, y, dx = _coordinates(24)
    t, dt = 1.7, 0.3
    b = GAMMA * dt * bm7.KAPPA
    rng = np.random.default_rng(3)
    eta = bm7.exact_solution(x, y, t) + 0.01 * rng.normal(size=(24, 12))
    stage = eta + 0.01 * rng.normal(size=eta.shape)

    def rate(e: np.ndarray, time: float) -> np.ndarray:
        return -2 * e * (1 - e) * (1 - 2 * e) + bm7.source_term(x, y, time)

    def ghost_term(time: float) -> np.ndarray:
        out = np.zeros_like(eta)
        g = _ghosts(x, dx, y.size, time)
        out[:, 0], out[:, -1] = g[:, 0] / dx**2, g[:, 1] / dx**2
        return out

    rate0, rhs = np.empty_like(eta), np.empty_like(eta)
    kernels.imex_first_stage(eta, x, dx, t, GAMMA * dt, b, rate0, rhs)
    np.testing.assert_allclose(rate0, rate(eta, t), atol=1e-13)
    np.testing.assert_allclose(
        rhs, eta + GAMMA * dt * rate(eta, t) + b * ghost_term(t + GAMMA * dt), atol=1e-13
    )
    kernels.imex_second_stage(eta, stage, rate0, x, dx, t, GAMMA, DELTA, dt, b, rhs)
    diffusion = (stage - eta) / (GAMMA * dt) - rate0
    expected = eta + dt * (
        (1 - GAMMA) * diffusion + DELTA * rate0 + (1 - DELTA) * rate(stage, t + GAMMA * dt)
    )
    np.testing.assert_allclose(rhs, expected + b * ghost_term(t + dt), atol=1e-12)
