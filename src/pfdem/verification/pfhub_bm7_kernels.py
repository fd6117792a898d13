"""Compiled passes of the PFHub BM7a schemes (:mod:`pfdem.verification.pfhub_bm7`).

Equation (h = 1, κ = 4·10⁻⁴, on [0, 1) × [0, ½], x periodic):

    ∂η/∂t = κ∇²η - 2η(1-η)(1-2η) + S(x, y, t),
    S = ½ (1 - T²) [(α_t - κ α_xx)/√(2κ) - T α_x²],   T = tanh u,   u = (y - α(x, t))/√(2κ),

with α = ¼ + A₁ t sin(B₁x) + A₂ sin(B₂x + C₂t) and the exact solution η = ½(1 - tanh u).

One column (fixed x) of cell centres y_j = (j + ½)Δx needs one exponential per side of the
interface, not one per cell: with d_j = exp(-2|u_j|), tanh|u_j| = (1 - d_j)/(1 + d_j) and
sech² u_j = 4d_j/(1 + d_j)², and d_j changes by the constant factor r = exp(-2Δx/√(2κ))
from one cell to the next away from the interface (:func:`column_source`). The relative
round-off of d after m cells is ~mε (< 10⁻¹³ at m ≤ 512): the L2 errors agree with a
per-cell exp to ~10⁻¹⁶. The same recurrence gives the exact η on the two ghost rows
(y = -Δx/2 and ½ + Δx/2).

The explicit run (:func:`explicit_run`) is the whole time loop in one compiled function:
per step one pass over the cells computes the source, the exact ghost rows, the periodic
neighbours (indices, no copies), the 5-point Laplacian and the forward-Euler update into a
second buffer; nothing is allocated per step. The IMEX passes (:func:`imex_first_stage`,
:func:`imex_second_stage`) build the two right-hand sides of ARS(2,2,2) in one pass each,
:func:`sbdf2_rhs` the one of an SBDF2 step (on ``(ny, nx)`` arrays, x contiguous, the
layout of the solve); the solves are :func:`tridiagonal_factor` /
:func:`tridiagonal_solve_rows` in the x-Fourier basis.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

KAPPA = 4e-4
"""Gradient coefficient κ [length²/time] (h = L = 1)."""
A1, B1 = 0.0075, 8.0 * math.pi
A2, B2, C2 = 0.03, 22.0 * math.pi, 0.0625 * math.pi
S2K = math.sqrt(2.0 * KAPPA)
"""√(2κ), the interface width [length]."""


@numba.njit(cache=True)
def column_alpha(sin1: float, cos1: float, x: float, t: float) -> tuple[float, float, float, float]:
    """α, α_t, α_x, α_xx at ``x`` and ``t`` (``sin1``, ``cos1``: sin B₁x, cos B₁x)."""
    s2, c2 = math.sin(B2 * x + C2 * t), math.cos(B2 * x + C2 * t)
    alpha = 0.25 + A1 * t * sin1 + A2 * s2
    alpha_t = A1 * sin1 + A2 * C2 * c2
    alpha_x = A1 * B1 * t * cos1 + A2 * B2 * c2
    alpha_xx = -A1 * B1**2 * t * sin1 - A2 * B2**2 * s2
    return alpha, alpha_t, alpha_x, alpha_xx


@numba.njit(cache=True)
def column_source(
    alpha: float,
    alpha_t: float,
    alpha_x: float,
    alpha_xx: float,
    dx: float,
    ratio: float,
    out: NDArray[np.float64],
) -> tuple[float, float]:
    """S at the cell centres y_j = (j + ½)Δx, j < ``out.size``, of one column, into ``out``.

    ``ratio`` is exp(-2Δx/√(2κ)). Returns the exact η at the ghost centres ``(y_{-1},
    y_{n})``, n = ``out.size``.
    """
    n = out.size
    drive = (alpha_t - KAPPA * alpha_xx) / S2K
    slope2 = alpha_x * alpha_x
    # first index at or above the interface, clamped to [-1, n + 1] (n + 1: none above)
    first = min(max(math.ceil(alpha / dx - 0.5), -1), n + 1)
    # d_j = exp(-2|u_j|), j = -1 .. n: two geometric sequences away from the interface
    decay_low = decay_high = 0.0
    decay = math.exp(-2.0 * ((first + 0.5) * dx - alpha) / S2K)
    for j in range(first, n + 1):
        if j == n:
            decay_high = decay
        elif j == -1:
            decay_low = decay
        else:
            out[j] = decay
        decay *= ratio
    decay = math.exp(-2.0 * (alpha - (first - 0.5) * dx) / S2K)
    for j in range(first - 1, -2, -1):
        if j == -1:
            decay_low = decay
        elif j == n:
            decay_high = decay
        else:
            out[j] = decay
        decay *= ratio
    # tanh u = ±(1 - d)/(1 + d) (+ at or above the interface), sech² u = 4d/(1 + d)²
    for j in range(n):  # branch-free: vectorisable
        d = out[j]
        inv = 1.0 / (1.0 + d)
        tanh_u = (1.0 - d) * inv if j >= first else (d - 1.0) * inv
        out[j] = 0.5 * (4.0 * d * inv * inv) * (drive - tanh_u * slope2)
    tanh_low = (1.0 - decay_low) / (1.0 + decay_low) * (1.0 if first <= -1 else -1.0)
    tanh_high = (1.0 - decay_high) / (1.0 + decay_high) * (1.0 if first <= n else -1.0)
    return 0.5 * (1.0 - tanh_low), 0.5 * (1.0 - tanh_high)


@numba.njit(cache=True)
def explicit_run(
    eta: NDArray[np.float64],
    spare: NDArray[np.float64],
    x: NDArray[np.float64],
    dx: float,
    weight: float,
    dt: float,
    steps: int,
) -> NDArray[np.float64]:
    """``steps`` forward-Euler steps η¹ = η + Δt (κ∇²η - 2η(1-η)(1-2η) + S) from t = 0.

    ``eta`` and ``spare`` are ``(nx, ny)`` buffers (both overwritten); x periodic, the exact
    solution in the ghost rows of y (at the start of each step); ``weight`` = 1/Δx² of the
    5-point Laplacian. Returns the buffer that holds η at t = steps Δt.
    """
    nx, ny = eta.shape
    ratio = math.exp(-2.0 * dx / S2K)
    sin1 = np.sin(B1 * x)
    cos1 = np.cos(B1 * x)
    source = np.empty(ny)
    for n in range(steps):
        t = n * dt
        for i in range(nx):
            a, a_t, a_x, a_xx = column_alpha(sin1[i], cos1[i], x[i], t)
            low, high = column_source(a, a_t, a_x, a_xx, dx, ratio, source)
            left = eta[i - 1] if i > 0 else eta[nx - 1]
            right = eta[i + 1] if i < nx - 1 else eta[0]
            for j in range(ny):
                e = eta[i, j]
                above = eta[i, j + 1] if j < ny - 1 else high
                below = eta[i, j - 1] if j > 0 else low
                lap = (
                    weight * (right[j] - e)
                    + weight * (left[j] - e)
                    + weight * (above - e)
                    + weight * (below - e)
                )
                well = 2.0 * e * (1.0 - e) * (1.0 - 2.0 * e)
                spare[i, j] = e + dt * (KAPPA * lap - well + source[j])
        eta, spare = spare, eta
    return eta


@numba.njit(cache=True)
def _exact_ghosts(sin1: float, x: float, t: float, dx: float, ny: int) -> tuple[float, float]:
    """Exact η at the ghost centres y = -Δx/2 and (ny + ½)Δx of one column at ``t``."""
    alpha = 0.25 + A1 * t * sin1 + A2 * math.sin(B2 * x + C2 * t)
    low = 0.5 * (1.0 - math.tanh((-0.5 * dx - alpha) / S2K))
    high = 0.5 * (1.0 - math.tanh(((ny + 0.5) * dx - alpha) / S2K))
    return low, high


@numba.njit(cache=True)
def imex_first_stage(
    eta: NDArray[np.float64],
    x: NDArray[np.float64],
    dx: float,
    t: float,
    gamma_dt: float,
    coefficient: float,
    rate0: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> None:
    """rate0 = N(ηⁿ, t); rhs = ηⁿ + γΔt rate0 + b G(t + γΔt) (one pass, ``b = coefficient``).

    N(η, t) = -2η(1-η)(1-2η) + S(t); G: the ghost rows' exact η / Δx² on the first and last
    rows (zero elsewhere).
    """
    nx, ny = eta.shape
    ratio = math.exp(-2.0 * dx / S2K)
    source = np.empty(ny)
    for i in range(nx):
        sin1, cos1 = math.sin(B1 * x[i]), math.cos(B1 * x[i])
        a, a_t, a_x, a_xx = column_alpha(sin1, cos1, x[i], t)
        column_source(a, a_t, a_x, a_xx, dx, ratio, source)
        low, high = _exact_ghosts(sin1, x[i], t + gamma_dt, dx, ny)
        for j in range(ny):
            e = eta[i, j]
            r = -2.0 * e * (1.0 - e) * (1.0 - 2.0 * e) + source[j]
            rate0[i, j] = r
            rhs[i, j] = e + gamma_dt * r
        rhs[i, 0] += coefficient * (low / dx**2)
        rhs[i, ny - 1] += coefficient * (high / dx**2)


@numba.njit(cache=True)
def imex_second_stage(
    eta: NDArray[np.float64],
    stage: NDArray[np.float64],
    rate0: NDArray[np.float64],
    x: NDArray[np.float64],
    dx: float,
    t: float,
    gamma: float,
    delta: float,
    dt: float,
    coefficient: float,
    rhs: NDArray[np.float64],
) -> None:
    """rhs = ηⁿ + Δt[(1-γ) D + δ rate0 + (1-δ) N(Y₁, t + γΔt)] + b G(t + Δt) (one pass),

    with D = (Y₁ - ηⁿ)/(γΔt) - rate0 (= κ∇²Y₁ including the ghost rows), Y₁ = ``stage``.
    """
    nx, ny = eta.shape
    ratio = math.exp(-2.0 * dx / S2K)
    source = np.empty(ny)
    gamma_dt = gamma * dt
    inv_gamma_dt = 1.0 / gamma_dt
    for i in range(nx):
        sin1, cos1 = math.sin(B1 * x[i]), math.cos(B1 * x[i])
        a, a_t, a_x, a_xx = column_alpha(sin1, cos1, x[i], t + gamma_dt)
        column_source(a, a_t, a_x, a_xx, dx, ratio, source)
        low, high = _exact_ghosts(sin1, x[i], t + dt, dx, ny)
        for j in range(ny):
            e, s, r0 = eta[i, j], stage[i, j], rate0[i, j]
            diffusion = (s - e) * inv_gamma_dt - r0
            r1 = -2.0 * s * (1.0 - s) * (1.0 - 2.0 * s) + source[j]
            rhs[i, j] = e + dt * ((1.0 - gamma) * diffusion + delta * r0 + (1.0 - delta) * r1)
        rhs[i, 0] += coefficient * (low / dx**2)
        rhs[i, ny - 1] += coefficient * (high / dx**2)


@numba.njit(cache=True)
def _eta_from_decay(decay: float, at_or_above: bool) -> float:
    """η = ½(1 - tanh u) from d = exp(-2|u|) and the sign of u (u ≥ 0 at or above α)."""
    tanh_abs = (1.0 - decay) / (1.0 + decay)
    return 0.5 * (1.0 - tanh_abs) if at_or_above else 0.5 * (1.0 + tanh_abs)


@numba.njit(cache=True)
def sbdf2_rhs(
    eta: NDArray[np.float64],
    history: NDArray[np.float64],
    x: NDArray[np.float64],
    dx: float,
    t_new: float,
    dt: float,
    coefficient: float,
    rhs: NDArray[np.float64],
) -> None:
    """Right-hand side of one SBDF2 step, in one pass; arrays ``(ny, nx)`` (x contiguous).

    rhs = (4ηⁿ - ηⁿ⁻¹)/3 + (2Δt/3)[2R(ηⁿ) - R(ηⁿ⁻¹) + S(tⁿ⁺¹)] + b G(tⁿ⁺¹),
    R(η) = -2η(1-η)(1-2η), b = ``coefficient`` = 2Δtκ/3, G: the ghost rows' exact η / Δx²
    on the first and last rows. ``history`` holds H = -(ηⁿ⁻¹ + 2Δt R(ηⁿ⁻¹))/3 on entry and
    -(ηⁿ + 2Δt R(ηⁿ))/3 (the next step's H) on return.

    The pass runs along the contiguous rows: S uses the recurrence of
    :func:`column_source` for all columns at once, d = exp(-2|u|) being, row after row,
    ``above`` = exp(-2(y_j - α)/√(2κ)) (multiplied by r = exp(-2Δx/√(2κ))) where y_j ≥ α
    and ``below`` = exp(2(y_j - α)/√(2κ)) (divided by r) where y_j < α, both started by one
    exp each at the ghost row y = -Δx/2.
    """
    ny, nx = eta.shape
    ratio = math.exp(-2.0 * dx / S2K)
    inverse_ratio = 1.0 / ratio
    alpha, drive, slope2 = np.empty(nx), np.empty(nx), np.empty(nx)
    above, below, low = np.empty(nx), np.empty(nx), np.empty(nx)
    for i in range(nx):
        a, a_t, a_x, a_xx = column_alpha(math.sin(B1 * x[i]), math.cos(B1 * x[i]), x[i], t_new)
        alpha[i] = a
        drive[i] = (a_t - KAPPA * a_xx) / S2K
        slope2[i] = a_x * a_x
        u_ghost = (-0.5 * dx - a) / S2K
        above[i] = math.exp(-2.0 * u_ghost) * ratio  # advanced to row j = 0
        below[i] = math.exp(2.0 * u_ghost) * inverse_ratio
        ghost_above = u_ghost >= 0.0
        low[i] = _eta_from_decay(math.exp(-2.0 * abs(u_ghost)), ghost_above)
    third = 1.0 / 3.0
    for j in range(ny):
        y = (j + 0.5) * dx
        for i in range(nx):  # branch-free: vectorisable
            at_or_above = y >= alpha[i]
            d = above[i] if at_or_above else below[i]
            inv = 1.0 / (1.0 + d)
            tanh_u = (1.0 - d) * inv if at_or_above else (d - 1.0) * inv
            source = 0.5 * (4.0 * d * inv * inv) * (drive[i] - tanh_u * slope2[i])
            e = eta[j, i]
            update = e + 2.0 * dt * (-2.0 * e * (1.0 - e) * (1.0 - 2.0 * e))
            rhs[j, i] = 2.0 * third * (update + e + dt * source) + history[j, i]
            history[j, i] = -third * update
            above[i] *= ratio
            below[i] *= inverse_ratio
    y_high = (ny + 0.5) * dx
    for i in range(nx):
        at_or_above = y_high >= alpha[i]
        high = _eta_from_decay(above[i] if at_or_above else below[i], at_or_above)
        rhs[0, i] += coefficient * (low[i] / dx**2)
        rhs[ny - 1, i] += coefficient * (high / dx**2)


@numba.njit(cache=True)
def tridiagonal_factor(
    diagonal: NDArray[np.float64], off: float, n: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Thomas factors of ``off x[j-1] + diagonal[k] x[j] + off x[j+1]`` (length ``n``, zero
    beyond both ends) for every k: ``(1/pivot, off/previous pivot)``, each ``(n, k)``."""
    inverse_pivot = np.empty((n, diagonal.size))
    ratio = np.zeros((n, diagonal.size))
    for k in range(diagonal.size):
        pivot = diagonal[k]
        inverse_pivot[0, k] = 1.0 / pivot
        for j in range(1, n):
            ratio[j, k] = off / pivot
            pivot = diagonal[k] - off * ratio[j, k]
            inverse_pivot[j, k] = 1.0 / pivot
    return inverse_pivot, ratio


@numba.njit(cache=True)
def tridiagonal_solve_rows(
    values: NDArray[np.float64],
    inverse_pivot: NDArray[np.float64],
    ratio: NDArray[np.float64],
    off: float,
) -> None:
    """In place, per column k of ``values`` ``(n, m)``, the solve along j factored by
    :func:`tridiagonal_factor` (factors of the shape of ``values``). The sweeps along j run
    over all k at once on contiguous rows (no dependency chain in the inner loop)."""
    n, m = values.shape
    for k in range(m):
        values[0, k] *= inverse_pivot[0, k]
    for j in range(1, n):
        for k in range(m):
            values[j, k] = (values[j, k] - off * values[j - 1, k]) * inverse_pivot[j, k]
    for j in range(n - 2, -1, -1):
        for k in range(m):
            values[j, k] -= ratio[j + 1, k] * values[j + 1, k]
