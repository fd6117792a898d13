"""Case ``pfhub_bm7``: PFHub benchmark 7a, the Allen-Cahn manufactured solution.

Equation on Ω = [0, 1] × [0, ½], t ∈ [0, 8] (h = L = 1, κ = 4·10⁻⁴):

    ∂η/∂t = -(∂f/∂η - κ∇²η) + S(x, y, t),   f = η²(1-η)²,   ∂f/∂η = 2η(1-η)(1-2η).

Manufactured solution (REFERENCE §4):

    η = ½[1 - tanh(u)],   u = (y - α(x, t))/√(2κ),
    α = ¼ + A₁ t sin(B₁x) + A₂ sin(B₂x + C₂t),
    A₁ = 0.0075, B₁ = 8π, A₂ = 0.03, B₂ = 22π, C₂ = 0.0625π.

Source term, derived by hand. With T = tanh u: ∂η/∂u = -½(1-T²), ∂²η/∂u² = T(1-T²),
∂f/∂η = ½T(1-T²) and ∇²η = T(1-T²)(1 + α_x²)/(2κ) + (1-T²) α_xx/(2√(2κ)); hence

    S = ∂η/∂t + ∂f/∂η - κ∇²η = ½ (1 - T²) [(α_t - κ α_xx)/√(2κ) - T α_x²],

with α_t = A₁ sin(B₁x) + A₂C₂ cos(B₂x + C₂t), α_x = A₁B₁t cos(B₁x) + A₂B₂ cos(B₂x + C₂t),
α_xx = -A₁B₁²t sin(B₁x) - A₂B₂² sin(B₂x + C₂t). (This is PFHub's published S.)

Discretisation: the model's scheme, i.e. the 5-point finite-volume Laplacian of
:class:`pfdem.operators.Laplacian` and forward Euler with the model's step rule
Δt = 0.8 × 2/(8κ/Δx² + 2h) ≈ 0.2 Δx²/κ (so the time error is O(Δx²) too).

Boundaries: α is 1-periodic in x (sin 8πx, sin 22πx), so x is periodic. In y the benchmark
fixes η = 1 at y = 0 and η = 0 at y = ½; here the ghost rows at y = -Δx/2 and ½ + Δx/2 hold
the exact solution instead (within 2·10⁻⁵ of 1 and 0), which keeps the boundary from adding
a resolution-independent error. The Laplacian is that of the padded (ghost-cell) grid, whose
interior rows are exactly the model's stencil. The whole time loop is one compiled function
(:func:`pfdem.verification.pfhub_bm7_kernels.explicit_run`: one pass per step, source, ghost
rows and periodic neighbours inside it, nothing allocated per step).

Error: ``L2 = (Σ (η_h - η)² Δx Δy)^½`` at t = 8 on the cell centres, for nx = 96, 192, 384
(full: 128, 256, 512), ny = nx/2; coarser grids (√(2κ) = 1.8 Δx at nx = 64) are
pre-asymptotic.

Schemes: the case runs forward Euler (above) and two second-order IMEX schemes with the
Laplacian implicit and the step from an accuracy target (Δt ∝ Δx): "imex_rk2"
(:func:`l2_error_imex`, two solves per step, half a cell of interface advance per step) and
"sbdf2" (:func:`l2_error_sbdf2`, one solve per step, one cell per step), described next.

Same equation, source and boundaries; the step is ARS(2,2,2) as in
:mod:`pfdem.phasefield.implicit_allen_cahn`, with the explicit part
N(η, t) = -2η(1-η)(1-2η) + S(x, y, t) taken at the stage times tⁿ and tⁿ + γΔt:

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

SBDF2 (semi-implicit backward differentiation, e.g. Ascher, Ruuth & Wetton 1995), one
Helmholtz solve per step: the Laplacian and the known parts (the source S and the ghost
rows G, functions of t alone) at tⁿ⁺¹, the double well R(η) = -2η(1-η)(1-2η) extrapolated,

    (3ηⁿ⁺¹ - 4ηⁿ + ηⁿ⁻¹)/(2Δt) = κ∇²₀ηⁿ⁺¹ + κG(tⁿ⁺¹) + 2R(ηⁿ) - R(ηⁿ⁻¹) + S(tⁿ⁺¹),

i.e. (I - (2Δtκ/3)∇²₀) ηⁿ⁺¹ = rhs (:func:`pfdem.verification.pfhub_bm7_kernels.sbdf2_rhs`,
one pass). Taking S at tⁿ⁺¹ rather than extrapolating it is what makes one cell per step
accurate: extrapolating S as well (plain SBDF2) gives 11 % more error than forward Euler at
half a cell per step on nx = 128. The first step is ARS(2,2,2) (local error O(Δt³): the
order stays 2; measured 2.0 in Δt on a fixed grid, ``tests/unit/test_pfhub_bm7_sbdf2.py``).
Step: Δt = Δx/(A₁ + A₂C₂), at most :data:`SBDF2_REACTION_STEP_LIMIT` (the extrapolated
well's stability: it binds at nx < 140). Error against forward Euler's: +1.8, +3.2, +3.7,
+4.2, +4.2 % at nx = 128, 192, 384, 512, 768 (−0.2 % at half a cell per step).

Thresholds: observed order ≥ 1.8 (issue 2) for every scheme; and, as a sanity bound fixed a
priori (not from the issue), L2 ≤ 1e-2 on the finest grid (3 % of ‖η‖₂ ≈ 0.35).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.fft
from numpy.typing import NDArray

from pfdem.grid import Grid
from pfdem.operators import Laplacian
from pfdem.phasefield.implicit_allen_cahn import DELTA, GAMMA
from pfdem.verification import pfhub_bm7_kernels as kernels
from pfdem.verification.convergence import ORDER_THRESHOLD, CaseResult, convergence_record
from pfdem.verification.pfhub_bm7_kernels import A1, A2, B1, B2, C2, KAPPA

__all__ = ["A1", "A2", "B1", "B2", "C2", "KAPPA"]  # re-exported: the problem's constants

END_TIME = 8.0
STABILITY_SAFETY = 0.8
"""Δt = 0.8 × 2/(ρκ + 2h), ρ = 8/Δx² (the model's own step rule, ≈ 0.2 Δx²/κ)."""

L2_THRESHOLD = 1e-2
"""Sanity bound on the finest-grid L2 error (a priori, not from the issue)."""

_S2K = math.sqrt(2.0 * KAPPA)


def interface_height(
    x: NDArray[np.float64], t: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """α(x, t) and its derivatives ``(α, α_t, α_x, α_xx)``, each of the shape of ``x``."""
    s1, c1 = np.sin(B1 * x), np.cos(B1 * x)
    s2, c2 = np.sin(B2 * x + C2 * t), np.cos(B2 * x + C2 * t)
    alpha = 0.25 + A1 * t * s1 + A2 * s2
    alpha_t = A1 * s1 + A2 * C2 * c2
    alpha_x = A1 * B1 * t * c1 + A2 * B2 * c2
    alpha_xx = -A1 * B1**2 * t * s1 - A2 * B2**2 * s2
    return alpha, alpha_t, alpha_x, alpha_xx


def exact_solution(x: NDArray[np.float64], y: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """η(x, y, t) on the tensor grid of 1-D ``x`` and ``y``, shape ``(x.size, y.size)``."""
    alpha = interface_height(x, t)[0]
    return 0.5 * (1.0 - np.tanh((y[None, :] - alpha[:, None]) / _S2K))


def source_term(x: NDArray[np.float64], y: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """S(x, y, t) = ½(1-T²)[(α_t - κα_xx)/√(2κ) - T α_x²], shape ``(x.size, y.size)``."""
    out = np.empty((x.size, y.size))
    _source_kernel(*interface_height(x, t), y, out)
    return out


@numba.njit(cache=True)  # serial: thread start-up costs more than it saves here
def _source_kernel(
    alpha: NDArray[np.float64],
    alpha_t: NDArray[np.float64],
    alpha_x: NDArray[np.float64],
    alpha_xx: NDArray[np.float64],
    y: NDArray[np.float64],
    out: NDArray[np.float64],
) -> None:
    for i in range(alpha.size):
        drive = (alpha_t[i] - KAPPA * alpha_xx[i]) / _S2K
        slope2 = alpha_x[i] * alpha_x[i]
        for j in range(y.size):
            # tanh u and sech² u from one exp(-2|u|) (cheaper than tanh, exact in floating point)
            u = (y[j] - alpha[i]) / _S2K
            decay = math.exp(-2.0 * abs(u))
            tanh_u = math.copysign((1.0 - decay) / (1.0 + decay), u)
            sech2_u = 4.0 * decay / (1.0 + decay) ** 2
            out[i, j] = 0.5 * sech2_u * (drive - tanh_u * slope2)


def explicit_steps(nx: int, end_time: float = END_TIME) -> int:
    """Forward-Euler steps of :func:`l2_error` to ``end_time`` on ``nx × nx/2`` cells: the
    fewest with Δt ≤ 0.8 × 2/(8κ/Δx² + 2h), the explicit limit of the Laplacian and the
    double well."""
    dx = 1.0 / nx
    return math.ceil(end_time / (STABILITY_SAFETY * 2.0 / (8.0 * KAPPA / dx**2 + 2.0)))


def l2_error(nx: int, end_time: float = END_TIME) -> float:
    """L2 error at ``end_time`` on an ``nx × nx/2`` grid (forward Euler, Δt ≈ 0.2 Δx²/κ)."""
    if nx % 2:
        raise ValueError(f"nx must be even (ny = nx/2), got {nx}")
    ny = nx // 2
    dx = 1.0 / nx
    weight = Laplacian(Grid((nx, ny), spacing=dx)).w_other
    x = (np.arange(nx, dtype=np.float64) + 0.5) * dx
    y = (np.arange(ny, dtype=np.float64) + 0.5) * dx
    steps = explicit_steps(nx, end_time)
    dt = end_time / steps
    eta0 = exact_solution(x, y, 0.0)
    final = kernels.explicit_run(eta0, np.empty_like(eta0), x, dx, weight, dt, steps)
    if not np.all(np.isfinite(final)):
        raise FloatingPointError(f"BM7 explicit run diverged at nx = {nx}, dt = {dt:.3g}")
    difference = final - exact_solution(x, y, steps * dt)
    return float(np.sqrt(np.sum(difference**2) * dx * dx))


INTERFACE_CELLS_PER_STEP = 0.5
"""Accuracy target of the IMEX step: largest interface advance per step [cells]."""

MAX_INTERFACE_SPEED = A1 + A2 * C2
"""Bound on |∂α/∂t| [length per time] (α_t = A₁ sin(B₁x) + A₂C₂ cos(B₂x + C₂t))."""


REACTION_STEP_LIMIT = STABILITY_SAFETY * 2.0 / 2.0
"""Stability limit of the explicit double well, 0.8 × 2/(2h) (binds only below nx ≈ 48; at
nx ≤ 32, an interface under one cell wide, the run diverges and raises)."""


def imex_step_size(
    nx: int,
    cells_per_step: float = INTERFACE_CELLS_PER_STEP,
    reaction_limit: float = REACTION_STEP_LIMIT,
) -> float:
    """Δt = min(c Δx / max|α_t|, ``reaction_limit``) (before rounding to whole steps to t = 8)."""
    return min(cells_per_step / nx / MAX_INTERFACE_SPEED, reaction_limit)


class _PeriodicDirichletSolver:
    """(I - b∇²₀) u = r on ``(ny, nx)`` arrays (x contiguous): a real FFT along x (periodic),
    then per Fourier mode a tridiagonal solve along y (zero ghost rows), O(n_x n_y). The
    layout puts the FFT on contiguous rows and the tridiagonal sweeps over all modes on
    contiguous rows too (real and imaginary parts as one real array); a DST-I along y would
    need FFTs of the length 2(n_y + 1), which is prime-factor-unfriendly at n_y = 96, 192."""

    def __init__(self, nx: int, ny: int, dx: float) -> None:
        kx = np.arange(nx // 2 + 1, dtype=float)
        self.lam_x = -4.0 / dx**2 * np.sin(np.pi * kx / nx) ** 2
        self.nx, self.ny = nx, ny
        self.dx = dx
        self._factors: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def solve(self, rhs: NDArray[np.float64], coefficient: float) -> NDArray[np.float64]:
        """u with (I - b∇²₀) u = ``rhs`` (``(ny, nx)``), b = ``coefficient``."""
        off = -coefficient / self.dx**2
        factors = self._factors.get(coefficient)
        if factors is None:  # once per coefficient b (one or two per run: the step is fixed)
            diagonal = 1.0 - coefficient * self.lam_x - 2.0 * off
            pivots, ratios = kernels.tridiagonal_factor(diagonal, off, self.ny)
            # one factor per real and per imaginary part of each mode
            factors = (np.repeat(pivots, 2, axis=1), np.repeat(ratios, 2, axis=1))
            self._factors[coefficient] = factors
        modes = scipy.fft.rfft(rhs, axis=1)
        kernels.tridiagonal_solve_rows(modes.view(np.float64), *factors, off)
        result: NDArray[np.float64] = scipy.fft.irfft(modes, n=self.nx, axis=1, overwrite_x=True)
        return result


def _grid(nx: int) -> tuple[int, float, NDArray[np.float64], NDArray[np.float64]]:
    if nx % 2:
        raise ValueError(f"nx must be even (ny = nx/2), got {nx}")
    dx = 1.0 / nx
    x = (np.arange(nx, dtype=np.float64) + 0.5) * dx
    y = (np.arange(nx // 2, dtype=np.float64) + 0.5) * dx
    return nx // 2, dx, x, y


def _ars_step(
    eta: NDArray[np.float64],
    t: float,
    dt: float,
    x: NDArray[np.float64],
    dx: float,
    solver: _PeriodicDirichletSolver,
) -> NDArray[np.float64]:
    """One ARS(2,2,2) step from ``eta`` ``(nx, ny)`` at ``t`` (the passes work on ``(nx, ny)``,
    the solver on ``(ny, nx)``: two transposed copies per solve)."""
    b = GAMMA * dt * KAPPA
    rate0, rhs = np.empty_like(eta), np.empty_like(eta)
    kernels.imex_first_stage(eta, x, dx, t, GAMMA * dt, b, rate0, rhs)
    stage = np.ascontiguousarray(solver.solve(np.ascontiguousarray(rhs.T), b).T)
    kernels.imex_second_stage(eta, stage, rate0, x, dx, t, GAMMA, DELTA, dt, b, rhs)
    return np.ascontiguousarray(solver.solve(np.ascontiguousarray(rhs.T), b).T)


def imex_final(nx: int, steps: int, end_time: float = END_TIME) -> NDArray[np.float64]:
    """η ``(nx, nx/2)`` at ``end_time`` after ``steps`` equal ARS(2,2,2) steps from t = 0."""
    ny, dx, x, y = _grid(nx)
    dt = end_time / steps
    solver = _PeriodicDirichletSolver(nx, ny, dx)
    eta = exact_solution(x, y, 0.0)
    for n in range(steps):
        eta = _ars_step(eta, n * dt, dt, x, dx, solver)
    return eta


def _final_error(eta: NDArray[np.float64], nx: int, end_time: float, name: str) -> float:
    if not np.all(np.isfinite(eta)):
        raise FloatingPointError(f"BM7 {name} run diverged at nx = {nx}")
    _, dx, x, y = _grid(nx)
    difference = eta - exact_solution(x, y, end_time)
    return float(np.sqrt(np.sum(difference**2) * dx * dx))


def l2_error_imex(
    nx: int, cells_per_step: float = INTERFACE_CELLS_PER_STEP, end_time: float = END_TIME
) -> tuple[float, int]:
    """L2 error at ``end_time`` on ``nx × nx/2`` cells with ARS(2,2,2); returns (error, steps)."""
    steps = max(1, math.ceil(end_time / imex_step_size(nx, cells_per_step)))
    return _final_error(imex_final(nx, steps, end_time), nx, end_time, "imex_rk2"), steps


SBDF2_CELLS_PER_STEP = 1.0
"""Accuracy target of the SBDF2 step: largest interface advance per step [cells]."""

SBDF2_REACTION_STEP_LIMIT = STABILITY_SAFETY * (4.0 / 3.0) / 2.0
"""Stability limit of SBDF2's extrapolated double well, 0.8 × (4/3)/(2h): the explicit part
2Rⁿ - Rⁿ⁻¹ of y' = λy is stable for λΔt ≥ -4/3 (root ζ = -1 of
3ζ² - 4ζ + 1 = 2λΔt(2ζ - 1)), and R' = -2h in the bulk (η = 0, 1)."""


def sbdf2_final(nx: int, steps: int, end_time: float = END_TIME) -> NDArray[np.float64]:
    """η ``(nx, nx/2)`` at ``end_time`` after ``steps`` equal SBDF2 steps from t = 0.

    The first step is ARS(2,2,2) (local error O(Δt³), so the global order stays 2); the
    loop runs on ``(ny, nx)`` arrays, the layout of the solve, transposed back at the end.
    """
    ny, dx, x, y = _grid(nx)
    dt = end_time / steps
    solver = _PeriodicDirichletSolver(nx, ny, dx)
    eta0 = exact_solution(x, y, 0.0)
    if steps == 1:
        return _ars_step(eta0, 0.0, dt, x, dx, solver)
    eta1 = _ars_step(eta0, 0.0, dt, x, dx, solver)
    # H = -(η⁰ + 2Δt R(η⁰))/3 for the first SBDF2 step
    history = np.ascontiguousarray(
        (-(eta0 - 4.0 * dt * eta0 * (1.0 - eta0) * (1.0 - 2.0 * eta0)) / 3.0).T
    )
    eta = np.ascontiguousarray(eta1.T)
    rhs = np.empty_like(eta)
    b = 2.0 * dt * KAPPA / 3.0
    for n in range(1, steps):
        kernels.sbdf2_rhs(eta, history, x, dx, (n + 1) * dt, dt, b, rhs)
        eta = solver.solve(rhs, b)
    return np.ascontiguousarray(eta.T)


def l2_error_sbdf2(
    nx: int, cells_per_step: float = SBDF2_CELLS_PER_STEP, end_time: float = END_TIME
) -> tuple[float, int]:
    """L2 error at ``end_time`` on ``nx × nx/2`` cells with SBDF2; returns (error, steps)."""
    step = imex_step_size(nx, cells_per_step, SBDF2_REACTION_STEP_LIMIT)
    steps = max(1, math.ceil(end_time / step))
    return _final_error(sbdf2_final(nx, steps, end_time), nx, end_time, "sbdf2"), steps


def _scheme_record(resolutions: list[int], errors: list[float]) -> CaseResult:
    record = convergence_record(resolutions, errors, "nx")
    error = errors[-1]
    passed = error <= L2_THRESHOLD and record["order"] >= ORDER_THRESHOLD
    return {"error": error, "passed": bool(passed), **record}


def case_pfhub_bm7(quick: bool) -> CaseResult:
    """PFHub BM7a (Allen-Cahn MMS) L2 error at t = 8; observed order ≥ 1.8 for every scheme.

    Parameters
    ----------
    quick : nx = 96, 192, 384 if True, else 128, 256, 512 (ny = nx/2)

    Returns
    -------
    record : the explicit scheme's ``error`` (L2 on the finest grid), ``order`` and
        per-resolution errors at the top level, ``threshold`` (sanity bound 1e-2);
        ``schemes`` holds the record of "explicit", "imex_rk2" and "sbdf2" (with their step
        counts); ``passed`` only if all three passed
    """
    resolutions = [96, 192, 384] if quick else [128, 256, 512]
    explicit = _scheme_record(resolutions, [l2_error(nx) for nx in resolutions])
    imex_runs = [l2_error_imex(nx) for nx in resolutions]
    imex = _scheme_record(resolutions, [error for error, _ in imex_runs])
    imex["steps"] = [steps for _, steps in imex_runs]
    imex["interface_cells_per_step"] = INTERFACE_CELLS_PER_STEP
    sbdf2_runs = [l2_error_sbdf2(nx) for nx in resolutions]
    sbdf2 = _scheme_record(resolutions, [error for error, _ in sbdf2_runs])
    sbdf2["steps"] = [steps for _, steps in sbdf2_runs]
    sbdf2["interface_cells_per_step"] = SBDF2_CELLS_PER_STEP
    schemes = {"explicit": explicit, "imex_rk2": imex, "sbdf2": sbdf2}
    return {
        **explicit,
        "threshold": L2_THRESHOLD,
        "passed": all(record["passed"] for record in schemes.values()),
        "metric": "L2 error at t = 8 on the finest grid",
        "end_time": END_TIME,
        "schemes": schemes,
    }
