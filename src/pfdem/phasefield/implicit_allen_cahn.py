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
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numpy.typing import NDArray

from pfdem.diffusion import DiffusionSolver
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix

FACTOR_CACHE_SIZE = 8
"""Factors kept, one per distinct (d, b): sparse LU (axisymmetric) or the inverse DCT symbol
(Cartesian)."""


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
    cached per (d, b); on Cartesian grids the inverse symbol 1/(d - bλ) is cached likewise, so
    a solve is the two transforms and one in-place product.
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
        """x with ``diagonal x - coefficient ∇²x = rhs`` (``rhs`` of the grid's shape, not
        modified)."""
        key = (float(diagonal), float(coefficient))
        cached = self._factors.get(key)
        if cached is None:
            cached = self._factorise(diagonal, coefficient)
            self._factors[key] = cached
            if len(self._factors) > FACTOR_CACHE_SIZE:
                self._factors.popitem(last=False)
        else:
            self._factors.move_to_end(key)
        if self.spectral:  # cached: 1/(d - bλ_k) of every DCT mode
            import scipy.fft  # here: with scipy.special it costs ~0.1 s to import, needed only here

            modes = scipy.fft.dctn(rhs, type=2, norm="ortho")
            modes *= cached
            return scipy.fft.idctn(modes, type=2, norm="ortho", overwrite_x=True)
        return cached.solve(self._volumes * rhs.ravel()).reshape(rhs.shape)

    def _factorise(self, diagonal: float, coefficient: float) -> Any:
        """The inverse DCT symbol (Cartesian) or the sparse LU factor (axisymmetric)."""
        if self.spectral:
            return 1.0 / (diagonal - coefficient * self._eigenvalues)
        system = sp.diags(diagonal * self._volumes) - coefficient * self._stiffness
        return spla.splu(system.tocsc())


GAMMA = 1.0 - 1.0 / np.sqrt(2.0)
"""γ of ARS(2,2,2)."""

DELTA = 1.0 - 1.0 / (2.0 * GAMMA)
"""δ of ARS(2,2,2)."""


@numba.njit(cache=True)
def _first_stage(
    eta: NDArray[np.float64],
    tilt: NDArray[np.float64],
    barrier_height: float,
    gamma_dt: float,
    rate0: NDArray[np.float64],
    rhs: NDArray[np.float64],
) -> None:
    """Over flat arrays: ``rate0 = N(ηⁿ) = -f'(ηⁿ) - e_d g(ηⁿ)``, ``rhs = ηⁿ + γΔt rate0``."""
    for n in range(eta.size):
        e = eta[n]
        one_minus = 1.0 - e
        well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        rate = -well - tilt[n] * 6.0 * e * one_minus
        rate0[n] = rate
        rhs[n] = e + gamma_dt * rate


@numba.njit(cache=True)
def _second_stage(
    eta: NDArray[np.float64],
    stage: NDArray[np.float64],
    rate0: NDArray[np.float64],
    tilt: NDArray[np.float64],
    barrier_height: float,
    dt: float,
    rhs: NDArray[np.float64],
) -> None:
    """Over flat arrays: ``rhs = ηⁿ + Δt[(1-γ)D + δ rate0 + (1-δ) N(Y₁)]``, with
    ``D = (Y₁ - ηⁿ)/(γΔt) - rate0`` (= κ∇²Y₁) and Y₁ = ``stage``."""
    gamma_dt = GAMMA * dt
    for n in range(eta.size):
        e, s = eta[n], stage[n]
        one_minus = 1.0 - s
        well = 2.0 * barrier_height * s * one_minus * (1.0 - 2.0 * s)
        rate1 = -well - tilt[n] * 6.0 * s * one_minus
        diffusion = (s - e) / gamma_dt - rate0[n]
        rhs[n] = e + dt * ((1.0 - GAMMA) * diffusion + DELTA * rate0[n] + (1.0 - DELTA) * rate1)


@numba.njit(cache=True)
def _exchange_terms(
    eta: NDArray[np.float64],
    increment: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    c: NDArray[np.float64],
    kinetics: tuple[float, float, float],
    dt: float,
    rate_constant: NDArray[np.float64],
    reaction: NDArray[np.float64],
    source: NDArray[np.float64],
) -> None:
    """Per cell (``eta``, ``increment``: ``(n_phases, cells)``): k = k_diss if a_s > c else
    k_prec, a = βΔt k Σ_j g(η_j), source = -β Σ_j b_j + a a_s (module docstring)."""
    k_diss, k_prec, beta = kinetics
    for n in range(c.size):
        k = k_diss if solid_activity[n] - c[n] > 0.0 else k_prec
        weight_sum = 0.0
        increment_sum = 0.0
        for j in range(eta.shape[0]):
            e = eta[j, n]
            weight_sum += 6.0 * e * (1.0 - e)
            increment_sum += increment[j, n]
        rate_constant[n] = k
        reaction[n] = beta * dt * k * weight_sum
        source[n] = -beta * increment_sum + reaction[n] * solid_activity[n]


@numba.njit(cache=True)
def _finish_exchange(
    eta: NDArray[np.float64],
    increment: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    c_new: NDArray[np.float64],
    rate_constant: NDArray[np.float64],
    dt: float,
    eta_new: NDArray[np.float64],
) -> float:
    """η_j¹ = ηⁿ_j + b_j - Δt k g(ηⁿ_j)(a_s - c¹) into ``eta_new``; returns max|η¹ - ηⁿ|
    (NaN if any change is NaN)."""
    largest = 0.0
    for j in range(eta.shape[0]):
        for n in range(c_new.size):
            e = eta[j, n]
            change = increment[j, n] - dt * rate_constant[n] * (solid_activity[n] - c_new[n]) * (
                6.0 * e * (1.0 - e)
            )
            eta_new[j, n] = e + change
            size = abs(change)
            if size > largest or size != size:  # a NaN stays (no silent NaNs)
                largest = size
    return largest


def imex_rk2_increment(
    solver: HelmholtzSolver,
    eta: NDArray[np.float64],
    tilt: NDArray[np.float64],
    barrier_height: float,
    kappa: float,
    dt: float,
) -> NDArray[np.float64]:
    """η¹ - ηⁿ of one ARS(2,2,2) step for every phase (``eta``: ``(n_phases, *grid)``).

    ``tilt`` is the explicit e_d (zeros for the tilt-free part of the coupled scheme). Per
    phase: one compiled pass for each right-hand side, two Helmholtz solves.
    """
    eta = np.ascontiguousarray(eta, dtype=float)
    increment = np.empty_like(eta)
    flat_tilt = np.ascontiguousarray(np.broadcast_to(tilt, eta.shape[1:]), dtype=float).ravel()
    rate0 = np.empty(flat_tilt.size)
    rhs = np.empty(eta.shape[1:])
    flat_rhs = rhs.reshape(-1)
    coefficient = GAMMA * dt * kappa
    for j in range(eta.shape[0]):
        field = eta[j]
        flat_field = field.reshape(-1)
        _first_stage(flat_field, flat_tilt, barrier_height, GAMMA * dt, rate0, flat_rhs)
        stage = np.ascontiguousarray(solver.solve(rhs, 1.0, coefficient), dtype=float)
        _second_stage(flat_field, stage.reshape(-1), rate0, flat_tilt, barrier_height, dt, flat_rhs)
        np.subtract(solver.solve(rhs, 1.0, coefficient), field, out=increment[j])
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
    beta = kinetics[2]
    eta = np.ascontiguousarray(eta, dtype=float)
    if prescribed_tilt is not None:
        increment = imex_rk2_increment(solver, eta, prescribed_tilt, barrier_height, kappa, dt)
        c_new = diffusion.step(c, dt, -beta * increment.sum(axis=0))
        return eta + increment, c_new, float(np.max(np.abs(increment))) / dt
    increment = imex_rk2_increment(solver, eta, np.zeros(c.shape), barrier_height, kappa, dt)
    cells = c.size
    flat_eta, flat_increment = eta.reshape(eta.shape[0], cells), increment.reshape(-1, cells)
    activity = np.ascontiguousarray(solid_activity, dtype=float).reshape(-1)
    rate_constant, reaction, source = np.empty(cells), np.empty(cells), np.empty(cells)
    flat_c = np.ascontiguousarray(c, dtype=float).reshape(-1)
    _exchange_terms(
        flat_eta, flat_increment, activity, flat_c, kinetics, dt, rate_constant, reaction, source
    )
    shape = c.shape
    c_new = diffusion.step(c, dt, source.reshape(shape), reaction=reaction.reshape(shape))
    eta_new = np.empty_like(eta)
    largest = _finish_exchange(
        flat_eta,
        flat_increment,
        activity,
        np.ascontiguousarray(c_new, dtype=float).reshape(-1),
        rate_constant,
        dt,
        eta_new.reshape(eta.shape[0], cells),
    )
    return eta_new, c_new, largest / dt
