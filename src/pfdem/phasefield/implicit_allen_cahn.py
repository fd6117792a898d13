"""Second-order IMEX Allen-Cahn step (``allen_cahn_scheme = "imex_rk2"``).

For every phase η (internal units, mobility 1), ∂η/∂t = κ∇²η + N(η) with the explicit part
N(η) = -f'(η) - e_d g(η), f'(η) = 2hη(1-η)(1-2η), g(η) = 6η(1-η) and a prescribed tilt e_d.
One step Δt is the two-stage IMEX Runge-Kutta scheme ARS(2,2,2) of Ascher, Ruuth & Spiteri
(1997), γ = 1 - 1/√2, δ = 1 - 1/(2γ):

    (I - γΔt κ∇²) Y₁ = ηⁿ + γΔt N(ηⁿ)
    (I - γΔt κ∇²) η¹ = ηⁿ + (1-γ)Δt κ∇²Y₁ + Δt [δ N(ηⁿ) + (1-δ) N(Y₁)]

(κ∇²Y₁ = (Y₁ - ηⁿ)/(γΔt) - N(ηⁿ), so no Laplacian is evaluated). It is second order in Δt for
both parts, and L-stable in the implicit part (stiffly accurate: grid-scale modes are damped,
not reflected as with Crank-Nicolson); the diffusion limit ρ(∇²)κΔt < 2 of forward Euler is
gone, only the explicit reaction keeps a mild limit Δt ≲ 1/h, far above what accuracy allows.
A first-order linearly stabilised step ((1 + SΔt) I - Δtκ∇²) was measured first and rejected:
its O(SΔt) error slowed the front-velocity case by 34 % at the accuracy target 0.05 (11 %
with S = 0, 4 % at 0.02), where forward Euler is within 1.5 %.

With the coupled tilt e_d = k (a_s - c), the two stages are taken without tilt, giving the
tilt-free increment b_j = η_j¹ - η_jⁿ, and the η-c exchange is then taken with the
end-of-step solute c¹, as in the ``semi_implicit`` scheme (:mod:`pfdem.phasefield.model`):
with a = βΔt k Σ_j g(η_jⁿ),

    (1 + a) c¹ - Δt ∇·(κ_c∇c¹) = cⁿ - β Σ_j b_j + a a_s,    η_j¹ = ηⁿ_j + b_j - Δt k g_j (a_s - c¹),

so c¹ - cⁿ = -β Σ_j (η_j¹ - η_jⁿ) + Δt ∇·(κ_c∇c¹) exactly and ``∫(c + β Σ_j η_j)`` is
conserved to round-off, whatever the step. This splitting (and the backward-Euler solute) is
first order in Δt: the coupled problem is first order, the prescribed-tilt one second order.
No term is left in a stability limit: the step is chosen from the accuracy target
``max_eta_change`` (largest |Δη| of any cell in one step, see
:meth:`pfdem.phasefield.model.PhaseFieldModel.suggest_dt`).

The constant-coefficient operator ``d I - b ∇²`` is solved by :class:`HelmholtzSolver`: on
Cartesian grids the zero-flux cell-centred Laplacian is diagonal in the orthonormal DCT-II
basis (eigenvalues ``-(4/Δx²) Σ_axes sin²(πk/(2n))``), so a solve is two real transforms
(``scipy.fft.dctn``/``idctn``) and a division, for any (d, b); on axisymmetric grids the
symmetric system ``V (d I - b L)`` (V the cell volumes) is factorised once per (d, b) by
sparse LU (a small cache: the step ladder keeps the number of distinct steps small).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numba
import numpy as np
import scipy.fft
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pfdem.diffusion import DiffusionSolver
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix

FACTOR_CACHE_SIZE = 8
"""Sparse LU factors kept (one per distinct (d, b)) on axisymmetric grids."""


def dct_laplacian_eigenvalues(shape: tuple[int, ...], spacing: float) -> NDArray[np.float64]:
    """Eigenvalues of the zero-flux cell-centred Laplacian in the DCT-II basis, shape ``shape``.

    ``λ_k = -(4/Δx²) Σ_axes sin²(π k_axis / (2 n_axis))`` [1/length²]; λ_0 = 0 (constants).
    """
    total = np.zeros(shape)
    for axis, n in enumerate(shape):
        k = np.arange(n, dtype=float)
        along = -4.0 / spacing**2 * np.sin(0.5 * np.pi * k / n) ** 2
        view = [1] * len(shape)
        view[axis] = n
        total = total + along.reshape(view)
    return total


class HelmholtzSolver:
    """Solve ``(d I - b ∇²) x = r`` (scalars d > 0, b ≥ 0) with the grid's zero-flux Laplacian.

    Cartesian grids: DCT-II diagonalisation (:func:`dct_laplacian_eigenvalues`), no
    factorisation. Axisymmetric grids: sparse LU of ``d V - b K`` (K from
    :func:`pfdem.operators.diffusion_matrix` with unit diffusivity, so ``L = V⁻¹K``),
    cached per (d, b).
    """

    def __init__(self, grid: Grid) -> None:
        self.grid = grid
        self.spectral = grid.geometry != "axisymmetric"
        self._factors: OrderedDict[tuple[float, float], Any] = OrderedDict()
        if self.spectral:
            self._eigenvalues = dct_laplacian_eigenvalues(grid.shape, grid.spacing)
        else:
            self._volumes = np.broadcast_to(grid.cell_volumes, grid.shape).astype(float).ravel()
            self._stiffness = diffusion_matrix(grid, np.ones(grid.shape)).tocsc()

    def solve(self, rhs: NDArray[np.float64], diagonal: float, coefficient: float) -> Any:
        """x with ``diagonal x - coefficient ∇²x = rhs`` (``rhs`` of the grid's shape)."""
        if self.spectral:
            modes = scipy.fft.dctn(rhs, type=2, norm="ortho")
            modes /= diagonal - coefficient * self._eigenvalues
            return scipy.fft.idctn(modes, type=2, norm="ortho")
        key = (float(diagonal), float(coefficient))
        factor = self._factors.get(key)
        if factor is None:
            system = sp.diags(diagonal * self._volumes) - coefficient * self._stiffness
            factor = spla.splu(system.tocsc())
            self._factors[key] = factor
            if len(self._factors) > FACTOR_CACHE_SIZE:
                self._factors.popitem(last=False)
        else:
            self._factors.move_to_end(key)
        return factor.solve(self._volumes * rhs.ravel()).reshape(rhs.shape)


GAMMA = 1.0 - 1.0 / np.sqrt(2.0)
"""γ of ARS(2,2,2)."""

DELTA = 1.0 - 1.0 / (2.0 * GAMMA)
"""δ of ARS(2,2,2)."""


@numba.njit(cache=True)
def _explicit_rate(
    eta: NDArray[np.float64],
    tilt: NDArray[np.float64],
    barrier_height: float,
    out: NDArray[np.float64],
) -> None:
    """``out = N(η) = -f'(η) - e_d g(η)`` over flat arrays (``tilt`` may be zeros)."""
    for n in range(eta.size):
        e = eta[n]
        one_minus = 1.0 - e
        well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        out[n] = -well - tilt[n] * 6.0 * e * one_minus


def imex_rk2_increment(
    solver: HelmholtzSolver,
    eta: NDArray[np.float64],
    tilt: NDArray[np.float64],
    barrier_height: float,
    kappa: float,
    dt: float,
) -> NDArray[np.float64]:
    """η¹ - ηⁿ of one ARS(2,2,2) step for every phase (``eta``: ``(n_phases, *grid)``).

    ``tilt`` is the explicit e_d (zeros for the tilt-free part of the coupled scheme).
    """
    increment = np.empty_like(eta)
    flat_tilt = np.ascontiguousarray(np.broadcast_to(tilt, eta.shape[1:]), dtype=float).ravel()
    rate0 = np.empty(eta.shape[1:])
    rate1 = np.empty(eta.shape[1:])
    diagonal, coefficient = 1.0, GAMMA * dt * kappa
    for j in range(eta.shape[0]):
        field = np.ascontiguousarray(eta[j])
        _explicit_rate(field.ravel(), flat_tilt, barrier_height, rate0.reshape(-1))
        stage = solver.solve(field + GAMMA * dt * rate0, diagonal, coefficient)
        diffusion = (stage - field) / (GAMMA * dt) - rate0
        _explicit_rate(stage.ravel(), flat_tilt, barrier_height, rate1.reshape(-1))
        rhs = field + dt * ((1.0 - GAMMA) * diffusion + DELTA * rate0 + (1.0 - DELTA) * rate1)
        increment[j] = solver.solve(rhs, diagonal, coefficient) - field
    return increment


def imex_rk2_step(
    solver: HelmholtzSolver,
    diffusion: DiffusionSolver,
    eta: NDArray[np.float64],
    c: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    prescribed_tilt: NDArray[np.float64] | None,
    barrier_height: float,
    kappa: float,
    kinetics: tuple[float, float, float],
    dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """One ``"imex_rk2"`` step of η (all phases) and c; returns ``(η¹, c¹, max|Δη|/Δt)``.

    With ``prescribed_tilt`` the tilt is explicit in the two stages and c takes the source
    -β Σ_j Δη_j; without, the stages are tilt-free and the exchange with
    ``kinetics = (k_diss, k_prec, β)`` is taken with the end-of-step solute c¹ (module
    docstring), a linear sink of the solute solve. Either way c¹ - cⁿ = -β Σ_j Δη_j +
    Δt ∇·(κ_c∇c¹), so ∫(c + β Σ_j η_j) is conserved to round-off.
    """
    k_diss, k_prec, beta = kinetics
    coupled = prescribed_tilt is None
    tilt = np.zeros(c.shape) if prescribed_tilt is None else prescribed_tilt
    increment = imex_rk2_increment(solver, eta, tilt, barrier_height, kappa, dt)
    if coupled:
        drive = solid_activity - c
        k = np.where(drive > 0.0, k_diss, k_prec)
        weight = 6.0 * eta * (1.0 - eta)
        reaction = beta * dt * k * weight.sum(axis=0)
        source = -beta * increment.sum(axis=0) + reaction * solid_activity
        c_new = diffusion.step(c, dt, source, reaction=reaction)
        increment -= dt * k * (solid_activity - c_new) * weight
    else:
        c_new = diffusion.step(c, dt, -beta * increment.sum(axis=0))
    return eta + increment, c_new, float(np.max(np.abs(increment))) / dt
