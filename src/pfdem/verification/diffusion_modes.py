"""Cases ``diffusion_cartesian`` and ``diffusion_axisymmetric``: a two-layer eigenmode.

Equation, on x ∈ [0, 1] (Cartesian x, or radius r), z ∈ [0, ½], zero flux everywhere:

    ∂u/∂t = ∇·(D ∇u),   D = D₁ = 1 for x < a = 0.4,   D = D₂ = 0.1 for x > a.

Separable eigenmode ``u = e^{-λt} φ(x) cos(m z)``, m = π/½ = 2π, with k_i² = λ/D_i - m²:

- Cartesian: φ = cos(k₁x) for x < a, φ = B cos(k₂(1-x)) for x > a;
- axisymmetric: φ = J₀(k₁r) for r < a, φ = C ψ(r) for r > a with
  ψ(r) = Y₁(k₂R) J₀(k₂r) - J₁(k₂R) Y₀(k₂r) (ψ'(R) = 0, R = 1);

B (or C) makes φ continuous at a, and λ is the first root above D₁m² of the flux match
D₁φ'(a⁻) = D₂φ'(a⁺), found with :func:`scipy.optimize.brentq`:

    Cartesian:     D₁k₁ sin(k₁a) cos(k₂(1-a)) + D₂k₂ sin(k₂(1-a)) cos(k₁a) = 0,
    axisymmetric:  D₁k₁ J₁(k₁a) ψ(a) - D₂k₂ χ(a) J₀(k₁a) = 0,
                   χ(r) = Y₁(k₂R) J₁(k₂r) - J₁(k₂R) Y₁(k₂r).

The layer boundary a lies on a cell face for every n (n a multiple of 5), where the harmonic
face average of :func:`pfdem.operators.diffusion_matrix` is the exact series resistance.
The real :class:`~pfdem.diffusion.DiffusionSolver` is stepped to t = 1/λ, for every
registered solver ("lu", "amg") and two schemes: backward Euler (θ = 1) with n²/16 steps
(Δt ∝ Δx²) and Crank-Nicolson (θ = ½) with n/4 steps (Δt ∝ Δx). AMG-CG runs at
:data:`AMG_TOLERANCE` = 1e-12 rather than the run default 1e-4, so that both solvers solve
the same linear systems and the case measures the discretisation alone (with the rule before
issue 11, 1e-8 of ‖b‖ on the residual, the accumulated solver error shifted the n = 80 error
by 1e-5 of itself). Error: relative L2,
``‖u_h - u‖_V / ‖u‖_V`` over the cell volumes, on n × n/2 grids, n = 20, 40, 80 (full adds 160).

Thresholds: observed order ≥ 1.8 for every solver and scheme (issue 2); and, as a sanity bound
fixed a priori (not from the issue), a relative L2 error ≤ 1e-2 on the finest grid.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import special
from scipy.optimize import brentq

from pfdem.diffusion import DiffusionSolver, make_diffusion_solver
from pfdem.grid import Geometry, Grid
from pfdem.verification.convergence import ORDER_THRESHOLD, CaseResult, convergence_record

AMG_TOLERANCE = 1e-12
"""CG tolerance of the AMG runs here (see the module docstring)."""

INNER_DIFFUSIVITY = 1.0
OUTER_DIFFUSIVITY = 0.1
LAYER_BOUNDARY = 0.4
HEIGHT = 0.5
AXIAL_WAVENUMBER = math.pi / HEIGHT
RELATIVE_L2_THRESHOLD = 1e-2
"""Sanity bound on the finest-grid relative L2 error (a priori, not from the issue)."""

SCHEMES: dict[str, float] = {"backward_euler": 1.0, "crank_nicolson": 0.5}


def _wavenumbers(eigenvalue: float) -> tuple[float, float]:
    m2 = AXIAL_WAVENUMBER**2
    return (
        math.sqrt(eigenvalue / INNER_DIFFUSIVITY - m2),
        math.sqrt(eigenvalue / OUTER_DIFFUSIVITY - m2),
    )


def _outer_bessel(k2: float, r: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """ψ(r) = Y₁(k₂R) J₀(k₂r) - J₁(k₂R) Y₀(k₂r), R = 1."""
    return np.asarray(special.y1(k2) * special.j0(k2 * r) - special.j1(k2) * special.y0(k2 * r))


def _outer_bessel_slope(k2: float, r: float) -> float:
    """χ(r) = Y₁(k₂R) J₁(k₂r) - J₁(k₂R) Y₁(k₂r) (so that ψ'(r) = -k₂ χ(r))."""
    return float(special.y1(k2) * special.j1(k2 * r) - special.j1(k2) * special.y1(k2 * r))


def flux_mismatch(geometry: Geometry, eigenvalue: float) -> float:
    """The matching function whose roots are the eigenvalues λ (see the module docstring)."""
    k1, k2 = _wavenumbers(eigenvalue)
    a = LAYER_BOUNDARY
    d1, d2 = INNER_DIFFUSIVITY, OUTER_DIFFUSIVITY
    if geometry == "cartesian":
        return float(
            d1 * k1 * math.sin(k1 * a) * math.cos(k2 * (1 - a))
            + d2 * k2 * math.sin(k2 * (1 - a)) * math.cos(k1 * a)
        )
    psi_a = float(_outer_bessel(k2, a))
    return float(
        d1 * k1 * special.j1(k1 * a) * psi_a
        - d2 * k2 * _outer_bessel_slope(k2, a) * special.j0(k1 * a)
    )


def eigenvalue(geometry: Geometry) -> float:
    """First root λ > D₁m² of :func:`flux_mismatch` (both k_i real there)."""
    lowest = INNER_DIFFUSIVITY * AXIAL_WAVENUMBER**2 * (1.0 + 1e-9)

    def mismatch(lam: float) -> float:
        return flux_mismatch(geometry, lam)

    step = 0.01 * lowest
    lo, f_lo = lowest, mismatch(lowest)
    for _ in range(100_000):
        hi = lo + step
        f_hi = mismatch(hi)
        if f_lo == 0.0 or f_lo * f_hi < 0.0:
            return float(brentq(mismatch, lo, hi, xtol=1e-14, rtol=1e-15))
        lo, f_lo = hi, f_hi
    raise RuntimeError(f"no eigenvalue found for the {geometry} two-layer problem")


def mode_shape(
    geometry: Geometry, eigenvalue: float, x: NDArray[np.float64]
) -> NDArray[np.float64]:
    """φ(x) of the module docstring at the coordinates ``x`` (x or r)."""
    k1, k2 = _wavenumbers(eigenvalue)
    a = LAYER_BOUNDARY
    inner = x < a
    if geometry == "cartesian":
        scale = math.cos(k1 * a) / math.cos(k2 * (1 - a))
        return np.where(inner, np.cos(k1 * x), scale * np.cos(k2 * (1 - x)))
    scale = float(special.j0(k1 * a)) / float(_outer_bessel(k2, a))
    outer_x = np.where(inner, a, x)  # keep Y₀ away from r = 0 on the unused branch
    return np.where(inner, special.j0(k1 * x), scale * _outer_bessel(k2, outer_x))


def relative_l2_error(
    geometry: Geometry, cells: int, solver_name: str, theta: float, lam: float
) -> float:
    """Relative L2 error at t = 1/λ on a ``cells × cells/2`` grid."""
    if cells % 10:
        raise ValueError(f"cells must be a multiple of 10 (face at x = 0.4, n/2 even), got {cells}")
    grid = Grid((cells, cells // 2), spacing=1.0 / cells, geometry=geometry)
    x, z = grid.centers(0), grid.centers(1)
    diffusivity = np.broadcast_to(
        np.where(x < LAYER_BOUNDARY, INNER_DIFFUSIVITY, OUTER_DIFFUSIVITY)[:, None], grid.shape
    ).copy()
    initial = mode_shape(geometry, lam, x)[:, None] * np.cos(AXIAL_WAVENUMBER * z)[None, :]
    end_time = 1.0 / lam
    steps = cells * cells // 16 if theta == 1.0 else cells // 4
    dt = end_time / steps
    solver: DiffusionSolver = make_diffusion_solver(
        solver_name, grid, theta=theta, amg_tolerance=AMG_TOLERANCE
    )
    solver.set_diffusivity(diffusivity)
    u = initial
    for _ in range(steps):
        u = solver.step(u, dt)
    exact = initial * math.exp(-lam * steps * dt)
    volumes = grid.cell_volumes
    return float(np.sqrt(np.sum(volumes * (u - exact) ** 2) / np.sum(volumes * exact**2)))


def _diffusion_case(geometry: Geometry, quick: bool) -> CaseResult:
    resolutions = [20, 40, 80] if quick else [20, 40, 80, 160]
    lam = eigenvalue(geometry)
    runs: dict[str, dict[str, object]] = {}
    finest: list[float] = []
    orders: list[float] = []
    for solver_name in DiffusionSolver.registry:
        for scheme, theta in SCHEMES.items():
            errors = [relative_l2_error(geometry, n, solver_name, theta, lam) for n in resolutions]
            record = convergence_record(resolutions, errors, "cells_per_unit_length")
            runs[f"{solver_name}/{scheme}"] = record
            finest.append(errors[-1])
            orders.append(record["order"])
    error = max(finest)
    order = min(orders)
    passed = error <= RELATIVE_L2_THRESHOLD and order >= ORDER_THRESHOLD
    return {
        "error": error,
        "threshold": RELATIVE_L2_THRESHOLD,
        "passed": bool(passed),
        "metric": "relative L2 error at t = 1/lambda on the finest grid (worst solver/scheme)",
        "order": order,
        "order_threshold": ORDER_THRESHOLD,
        "resolution_name": "cells_per_unit_length",
        "resolutions": [float(n) for n in resolutions],
        "eigenvalue": lam,
        "runs": runs,
    }


def case_diffusion_cartesian(quick: bool) -> CaseResult:
    """Two-layer Cartesian eigenmode e^{-λt} φ(x) cos(2πz) through every solver; order ≥ 1.8.

    Parameters
    ----------
    quick : n = 20, 40, 80 if True, else 20, 40, 80, 160 (grids n × n/2)

    Returns
    -------
    record : ``error`` (worst finest-grid relative L2), ``order`` (worst observed order),
        ``runs`` keyed ``"solver/scheme"`` with per-resolution errors
    """
    return _diffusion_case("cartesian", quick)


def case_diffusion_axisymmetric(quick: bool) -> CaseResult:
    """Two-layer radial eigenmode (J₀ inside, J₀/Y₀ outside) through every solver; order ≥ 1.8.

    Parameters
    ----------
    quick : n = 20, 40, 80 if True, else 20, 40, 80, 160 (grids n_r × n_z = n × n/2)

    Returns
    -------
    record : as :func:`case_diffusion_cartesian`
    """
    return _diffusion_case("axisymmetric", quick)
