"""Compiled kernels of the 2D/3D Allen-Cahn step (:mod:`pfdem.phasefield.model`).

Internal units (mobility 1, c in c_eq). For phases η_j with tilt e_d and g(η) = 6η(1-η):

    r_j = κ ∇²η_j - 2h η_j(1-η_j)(1-2η_j) - e_d g(η_j)

the explicit rate of every phase; the fused 2D step writes η_j + Δt r_j and the solute source
``-β Δt Σ_j r_j`` in one pass. Each kernel exists parallel (``numba.prange`` over rows) and
serial (grids below :data:`pfdem.operators.PARALLEL_MIN_CELLS`).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from pfdem.operators import laplacian_at_2d


def allen_cahn_rate_py(
    eta: NDArray[np.float64],
    lap: NDArray[np.float64],
    tilt: NDArray[np.float64],
    barrier_height: float,
    kappa: float,
    out: NDArray[np.float64],
) -> None:
    flat_eta = eta.ravel()
    flat_lap = lap.ravel()
    flat_tilt = tilt.ravel()
    flat_out = out.ravel()
    for n in numba.prange(flat_eta.size):
        e = flat_eta[n]
        one_minus = 1.0 - e
        well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        flat_out[n] = kappa * flat_lap[n] - well - flat_tilt[n] * 6.0 * e * one_minus


allen_cahn_rate = numba.njit(parallel=True, cache=True)(allen_cahn_rate_py)
allen_cahn_rate_serial = numba.njit(cache=True)(allen_cahn_rate_py)


def allen_cahn_rate_2d_py(
    eta: NDArray[np.float64],
    tilt: NDArray[np.float64],
    w_plus: NDArray[np.float64],
    w_minus: NDArray[np.float64],
    w_other: float,
    barrier_height: float,
    kappa: float,
    out: NDArray[np.float64],
) -> None:
    """Fused 2D rate: the zero-flux Laplacian (weights of pfdem.operators) and the local
    terms in one pass over η, so η is read once per step instead of twice."""
    n0, n1 = eta.shape
    for i in numba.prange(n0):
        for j in range(n1):
            e = eta[i, j]
            lap = laplacian_at_2d(eta, i, j, n0, n1, w_plus, w_minus, w_other)
            one_minus = 1.0 - e
            well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
            out[i, j] = kappa * lap - well - tilt[i, j] * 6.0 * e * one_minus


allen_cahn_rate_2d = numba.njit(parallel=True, cache=True)(allen_cahn_rate_2d_py)
allen_cahn_rate_2d_serial = numba.njit(cache=True)(allen_cahn_rate_2d_py)


def fused_step_2d_py(
    eta: NDArray[np.float64],
    eta_next: NDArray[np.float64],
    c: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    prescribed_tilt: NDArray[np.float64],
    coupled: bool,
    implicit_exchange: bool,
    k_diss: float,
    k_prec: float,
    w_plus: NDArray[np.float64],
    w_minus: NDArray[np.float64],
    w_other: float,
    barrier_height: float,
    kappa: float,
    dt: float,
    beta: float,
    source: NDArray[np.float64],
    reaction: NDArray[np.float64],
    rate_factor: NDArray[np.float64],
    row_max_rate: NDArray[np.float64],
) -> None:
    """One step of every phase in one pass (2D): tilt, rate, update and solute source.

    Explicit (``implicit_exchange`` False or a prescribed tilt): per cell, with u = a_s - c,
    e_d = k u (or the prescribed map) and g_j = 6η_j(1-η_j), r_j = κ∇²η_j - 2hη_j(1-η_j)(1-2η_j)
    - e_d g_j; writes η_j + Δt r_j into ``eta_next``, ``source`` = -β Δt Σ_j r_j and
    max_j |r_j| of each row into ``row_max_rate``.

    Semi-implicit (coupled tilt): writes the tilt-free part Δt(κ∇²η_j - 2hη_j(1-η_j)(1-2η_j))
    into ``eta_next``, k into ``rate_factor``, ``reaction`` = a = βΔt k Σ_j g_j and
    ``source`` = -β Δt Σ_j (tilt-free r_j) + a a_s; :func:`finish_exchange` completes η.
    """
    n_phases, n0, n1 = eta.shape
    implicit = coupled and implicit_exchange
    scale = -beta * dt
    for i in numba.prange(n0):
        largest = 0.0
        for p in range(n_phases):
            field = eta[p]
            target = eta_next[p]
            for j in range(n1):
                k = 0.0
                tilt = 0.0
                if coupled:
                    drive = solid_activity[i, j] - c[i, j]
                    k = k_diss if drive > 0.0 else k_prec
                    if not implicit:
                        tilt = k * drive
                else:
                    tilt = prescribed_tilt[i, j]
                e = field[i, j]
                lap = laplacian_at_2d(field, i, j, n0, n1, w_plus, w_minus, w_other)
                one_minus = 1.0 - e
                well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
                rate = kappa * lap - well - tilt * 6.0 * e * one_minus
                if p == 0:
                    source[i, j] = scale * rate
                else:
                    source[i, j] += scale * rate
                if implicit:
                    target[i, j] = dt * rate
                    weight = 6.0 * e * one_minus
                    if p == 0:
                        reaction[i, j] = weight
                        rate_factor[i, j] = k
                    else:
                        reaction[i, j] += weight
                else:
                    target[i, j] = e + dt * rate
                    largest = max(largest, abs(rate))
        if implicit:
            for j in range(n1):
                a = beta * dt * rate_factor[i, j] * reaction[i, j]
                reaction[i, j] = a
                source[i, j] += a * solid_activity[i, j]
        row_max_rate[i] = largest


def finish_exchange_py(
    eta: NDArray[np.float64],
    eta_next: NDArray[np.float64],
    c_new: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    rate_factor: NDArray[np.float64],
    dt: float,
) -> float:
    """η_j¹ = η_j + (tilt-free Δη_j in ``eta_next``) - Δt k g_j (a_s - c¹); returns max|Δη|/Δt.

    Arrays are flattened over the cells: ``eta`` and ``eta_next`` ``(n_phases, n_cells)``.
    """
    n_phases, n_cells = eta.shape
    largest = np.zeros(n_cells)
    for n in numba.prange(n_cells):
        tilt = rate_factor[n] * (solid_activity[n] - c_new[n])
        m = 0.0
        for p in range(n_phases):
            e = eta[p, n]
            change = eta_next[p, n] - dt * tilt * 6.0 * e * (1.0 - e)
            eta_next[p, n] = e + change
            m = max(m, abs(change))
        largest[n] = m
    return largest.max() / dt if n_cells else 0.0


finish_exchange = numba.njit(parallel=True, cache=True)(finish_exchange_py)
finish_exchange_serial = numba.njit(cache=True)(finish_exchange_py)


fused_step_2d = numba.njit(parallel=True, cache=True)(fused_step_2d_py)
fused_step_2d_serial = numba.njit(cache=True)(fused_step_2d_py)


@numba.njit(cache=True)
def max_abs_coupled_tilt(
    c: NDArray[np.float64], solid_activity: NDArray[np.float64], k_diss: float, k_prec: float
) -> float:
    """max |k (a_s - c)| without temporaries (see :func:`pfdem.phasefield.tilt.coupled_tilt`)."""
    flat_c = c.ravel()
    flat_a = solid_activity.ravel()
    largest = 0.0
    for n in range(flat_c.size):
        drive = flat_a[n] - flat_c[n]
        largest = max(largest, abs((k_diss if drive > 0.0 else k_prec) * drive))
    return largest
