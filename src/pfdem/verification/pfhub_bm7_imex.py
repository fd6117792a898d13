"""PFHub BM7a with the second-order IMEX scheme ``imex_rk2`` (Laplacian implicit).

The equation, manufactured solution, source S and boundaries are those of
:mod:`pfdem.verification.pfhub_bm7` (x periodic, ghost rows in y holding the exact solution).
The step is ARS(2,2,2) as in :mod:`pfdem.phasefield.implicit_allen_cahn`, with the explicit
part N(η, t) = -2η(1-η)(1-2η) + S(x, y, t) taken at the stage times tⁿ and tⁿ + γΔt:

    (I - γΔtκ∇²₀) Y₁ = ηⁿ + γΔt [N(ηⁿ, tⁿ) + κ G(tⁿ + γΔt)]
    (I - γΔtκ∇²₀) η¹ = ηⁿ + Δt [(1-γ) κ∇²Y₁ + δ N(ηⁿ, tⁿ) + (1-δ) N(Y₁, tⁿ + γΔt)]
                       + γΔt κ G(tⁿ + Δt)

with ∇²₀ the 5-point Laplacian with zero ghost rows and G the ghost rows' contribution
(g/Δx² on the first and last rows). ∇²₀ is diagonal in x in the basis of the FFT (periodic,
λ = -(4/Δx²) sin²(πk/n_x)); per Fourier mode the y part is tridiagonal: one solve is a real
FFT pair and n_x/2 + 1 tridiagonal solves, O(n_x n_y).

Step rule (accuracy target, not stability): the interface, whose height moves at most at
max|α_t| ≤ A₁ + A₂C₂, advances at most :data:`INTERFACE_CELLS_PER_STEP` cells per step,
Δt = c Δx / (A₁ + A₂C₂), at most the explicit double well's own limit 0.8 × 2/(2h).
Δt ∝ Δx and the scheme is second order in time, so the error is O(Δx²) as with the explicit
step Δt ≈ 0.2Δx²/κ, at far fewer steps (42 against 600 at n_x = 192 for c = 0.5).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft
from numpy.typing import NDArray

from pfdem.phasefield.implicit_allen_cahn import DELTA, GAMMA
from pfdem.verification.pfhub_bm7 import (
    A1,
    A2,
    C2,
    END_TIME,
    KAPPA,
    STABILITY_SAFETY,
    exact_solution,
    source_term,
)

INTERFACE_CELLS_PER_STEP = 0.5
"""Accuracy target of the IMEX step: largest interface advance per step [cells]."""

MAX_INTERFACE_SPEED = A1 + A2 * C2
"""Bound on |∂α/∂t| [length per time] (α_t = A₁ sin(B₁x) + A₂C₂ cos(B₂x + C₂t))."""


REACTION_STEP_LIMIT = STABILITY_SAFETY * 2.0 / 2.0
"""Stability limit of the explicit double well, 0.8 × 2/(2h) (binds only below nx ≈ 48; at
nx ≤ 32, an interface under one cell wide, the run diverges and raises)."""


def imex_step_size(nx: int, cells_per_step: float = INTERFACE_CELLS_PER_STEP) -> float:
    """Δt = min(c Δx / max|α_t|, 0.8 × 2/(2h)) (before rounding to whole steps to t = 8)."""
    return min(cells_per_step / nx / MAX_INTERFACE_SPEED, REACTION_STEP_LIMIT)


@numba.njit(cache=True)
def _tridiagonal_modes(
    modes: NDArray[np.complex128], diagonal: NDArray[np.float64], off: float
) -> None:
    """In place, per row k: solve ``off x[j-1] + diagonal[k] x[j] + off x[j+1] = modes[k, j]``
    (zero beyond both ends; Thomas algorithm, diagonally dominant so no pivoting)."""
    n_modes, n = modes.shape
    scratch = np.empty(n)
    for k in range(n_modes):
        pivot = diagonal[k]
        modes[k, 0] /= pivot
        for j in range(1, n):
            scratch[j] = off / pivot
            pivot = diagonal[k] - off * scratch[j]
            modes[k, j] = (modes[k, j] - off * modes[k, j - 1]) / pivot
        for j in range(n - 2, -1, -1):
            modes[k, j] -= scratch[j + 1] * modes[k, j + 1]


class _PeriodicDirichletSolver:
    """(I - b∇²₀) x = r on ``(nx, ny)``: FFT in x (periodic), a tridiagonal solve in y (zero
    ghost rows) per Fourier mode (O(n_x n_y); a DST-I in y would need FFTs of the length
    2(n_y + 1), which is prime-factor-unfriendly at n_y = 96, 192)."""

    def __init__(self, nx: int, ny: int, dx: float) -> None:
        kx = np.arange(nx // 2 + 1, dtype=float)
        self.lam_x = -4.0 / dx**2 * np.sin(np.pi * kx / nx) ** 2
        self.nx = nx
        self.dx = dx

    def solve(self, rhs: NDArray[np.float64], coefficient: float) -> NDArray[np.float64]:
        modes = np.ascontiguousarray(scipy.fft.rfft(rhs, axis=0))
        off = -coefficient / self.dx**2
        diagonal = 1.0 - coefficient * self.lam_x - 2.0 * off
        _tridiagonal_modes(modes, diagonal, off)
        result: NDArray[np.float64] = scipy.fft.irfft(modes, n=self.nx, axis=0)
        return result


def l2_error_imex(
    nx: int, cells_per_step: float = INTERFACE_CELLS_PER_STEP, end_time: float = END_TIME
) -> tuple[float, int]:
    """L2 error at ``end_time`` on ``nx × nx/2`` cells with ARS(2,2,2); returns (error, steps)."""
    if nx % 2:
        raise ValueError(f"nx must be even (ny = nx/2), got {nx}")
    ny = nx // 2
    dx = 1.0 / nx
    x = (np.arange(nx, dtype=np.float64) + 0.5) * dx
    y = (np.arange(ny, dtype=np.float64) + 0.5) * dx
    y_ghost = np.array([-0.5 * dx, 0.5 + 0.5 * dx])
    steps = max(1, math.ceil(end_time / imex_step_size(nx, cells_per_step)))
    dt = end_time / steps
    solver = _PeriodicDirichletSolver(nx, ny, dx)
    b = GAMMA * dt * KAPPA

    def ghost_term(t: float) -> NDArray[np.float64]:
        g = exact_solution(x, y_ghost, t)
        out = np.zeros((nx, ny))
        out[:, 0] = g[:, 0] / dx**2
        out[:, -1] += g[:, 1] / dx**2
        return out

    def rate(eta: NDArray[np.float64], t: float) -> NDArray[np.float64]:
        return -2.0 * eta * (1.0 - eta) * (1.0 - 2.0 * eta) + source_term(x, y, t)

    eta = exact_solution(x, y, 0.0)
    for n in range(steps):
        t = n * dt
        rate0 = rate(eta, t)
        stage = solver.solve(eta + GAMMA * dt * rate0 + b * ghost_term(t + GAMMA * dt), b)
        diffusion = (stage - eta) / (GAMMA * dt) - rate0
        rate1 = rate(stage, t + GAMMA * dt)
        rhs = eta + dt * ((1.0 - GAMMA) * diffusion + DELTA * rate0 + (1.0 - DELTA) * rate1)
        eta = solver.solve(rhs + b * ghost_term(t + dt), b)
    if not np.all(np.isfinite(eta)):
        raise FloatingPointError(f"BM7 IMEX run diverged at nx = {nx}, dt = {dt:.3g}")
    difference = eta - exact_solution(x, y, steps * dt)
    return float(np.sqrt(np.sum(difference**2) * dx * dx)), steps
