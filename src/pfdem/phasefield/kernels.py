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

from pfdem.jit_variants import parallel_and_serial
from pfdem.operators import laplacian_at_2d
from pfdem.reductions import pairwise_sum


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


allen_cahn_rate, allen_cahn_rate_serial = parallel_and_serial(allen_cahn_rate_py)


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


allen_cahn_rate_2d, allen_cahn_rate_2d_serial = parallel_and_serial(allen_cahn_rate_2d_py)


ABS_BITS = 0x7FFFFFFFFFFFFFFF
"""Mask clearing the sign bit of an IEEE double: on the bit patterns of ``|x|``, integer order
is the order of the values (NaN above +inf), and an integer max reduction vectorises where a
float max without fast-math flags does not."""


@numba.njit(cache=True, inline="always")
def _edge_laplacian(
    u: NDArray[np.float64],
    up: NDArray[np.float64],
    down: NDArray[np.float64],
    j: int,
    n1: int,
    w_plus: float,
    w_minus: float,
    w_other: float,
) -> float:
    """∇²u at column ``j`` of a row ``u`` with rows ``up`` (i+1) and ``down`` (i-1), terms in
    the order of :func:`pfdem.operators.laplacian_at_2d`; a missing row is ``u`` itself with
    weight 0, a missing column is skipped."""
    e = u[j]
    acc = w_plus * (up[j] - e)
    acc += w_minus * (down[j] - e)
    if j + 1 < n1:
        acc += w_other * (u[j + 1] - e)
    if j > 0:
        acc += w_other * (u[j - 1] - e)
    return acc


@numba.njit(cache=True, inline="always")
def _explicit_row(
    u: NDArray[np.float64],
    up: NDArray[np.float64],
    down: NDArray[np.float64],
    out: NDArray[np.float64],
    source: NDArray[np.float64],
    tilt6: NDArray[np.float64],
    rate_bits: NDArray[np.int64],
    w_plus: float,
    w_minus: float,
    w_other: float,
    barrier_height: float,
    kappa: float,
    dt: float,
    scale: float,
) -> int:
    """One phase on one row: r = κ∇²η - 2hη(1-η)(1-2η) - (6e_d)η(1-η), η¹ = η + Δt r,
    ``source += scale r``; returns max |r| of the row as the bits of the double.

    The interior columns run without branches (so the loop vectorises); the two edge columns
    after it. ``rate_bits`` is a row of scratch (the rates' bit patterns)."""
    n1 = u.size
    rates = rate_bits.view(np.float64)
    for j in range(1, n1 - 1):
        e = u[j]
        acc = w_plus * (up[j] - e)
        acc += w_minus * (down[j] - e)
        acc += w_other * (u[j + 1] - e)
        acc += w_other * (u[j - 1] - e)
        one_minus = 1.0 - e
        well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        rate = kappa * acc - well - tilt6[j] * e * one_minus
        out[j] = e + dt * rate
        source[j] += scale * rate
        rates[j] = rate
    for edge in range(2 if n1 > 1 else 1):  # columns 0 and n1 - 1
        j = edge * (n1 - 1)
        e = u[j]
        acc = _edge_laplacian(u, up, down, j, n1, w_plus, w_minus, w_other)
        one_minus = 1.0 - e
        well = 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        rate = kappa * acc - well - tilt6[j] * e * one_minus
        out[j] = e + dt * rate
        source[j] += scale * rate
        rates[j] = rate
    largest = 0
    for j in range(n1):
        largest = max(largest, rate_bits[j] & ABS_BITS)
    return largest


@numba.njit(cache=True, inline="always")
def _tilt_free_row(
    u: NDArray[np.float64],
    up: NDArray[np.float64],
    down: NDArray[np.float64],
    out: NDArray[np.float64],
    source: NDArray[np.float64],
    weight: NDArray[np.float64],
    w_plus: float,
    w_minus: float,
    w_other: float,
    barrier_height: float,
    kappa: float,
    dt: float,
    scale: float,
) -> None:
    """One phase on one row of the semi-implicit step: r = κ∇²η - 2hη(1-η)(1-2η) (no tilt),
    ``out`` = Δt r, ``source += scale r``, ``weight += 6η(1-η)``."""
    n1 = u.size
    for j in range(1, n1 - 1):
        e = u[j]
        acc = w_plus * (up[j] - e)
        acc += w_minus * (down[j] - e)
        acc += w_other * (u[j + 1] - e)
        acc += w_other * (u[j - 1] - e)
        one_minus = 1.0 - e
        rate = kappa * acc - 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        out[j] = dt * rate
        source[j] += scale * rate
        weight[j] += 6.0 * e * one_minus
    for edge in range(2 if n1 > 1 else 1):  # columns 0 and n1 - 1
        j = edge * (n1 - 1)
        e = u[j]
        acc = _edge_laplacian(u, up, down, j, n1, w_plus, w_minus, w_other)
        one_minus = 1.0 - e
        rate = kappa * acc - 2.0 * barrier_height * e * one_minus * (1.0 - 2.0 * e)
        out[j] = dt * rate
        source[j] += scale * rate
        weight[j] += 6.0 * e * one_minus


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
    c_next: NDArray[np.float64],
    solute_update: bool,
) -> float:
    """One step of every phase in one pass (2D): tilt, rate, update and solute source;
    returns max_j |r_j| over the grid (explicit; 0 for the semi-implicit part).

    Explicit (``implicit_exchange`` False or a prescribed tilt): per cell, with u = a_s - c,
    e_d = k u (or the prescribed map) and g_j = 6η_j(1-η_j), r_j = κ∇²η_j - 2hη_j(1-η_j)(1-2η_j)
    - e_d g_j; writes η_j + Δt r_j into ``eta_next``, ``source`` = -β Δt Σ_j r_j and
    max_j |r_j| of each row into ``row_max_rate``.

    Semi-implicit (coupled tilt): writes the tilt-free part Δt(κ∇²η_j - 2hη_j(1-η_j)(1-2η_j))
    into ``eta_next``, k into ``rate_factor``, ``reaction`` = a = βΔt k Σ_j g_j and
    ``source`` = -β Δt Σ_j (tilt-free r_j) + a a_s; :func:`finish_exchange_py` completes η.

    ``solute_update`` (explicit only: for a solute without diffusive cells, hence without a
    linear system): writes c¹ = c + source into ``c_next`` instead of the source.

    Per row: 6e_d (or k) once for all phases into a row of scratch, then each phase's row
    without branches in its interior (:func:`_explicit_row`, :func:`_tilt_free_row`); the
    sums run phase by phase in the order of the formulas, so the result is that of the
    per-cell formulas bit for bit (up to the sign of a zero).
    """
    n_phases, n0, n1 = eta.shape
    implicit = coupled and implicit_exchange
    scale = -beta * dt
    for i in numba.prange(n0):
        up = min(i + 1, n0 - 1)  # a missing neighbour row has weight 0 (zero flux)
        down = max(i - 1, 0)
        source_row = source[i]
        for j in range(n1):
            source_row[j] = 0.0
        if implicit:
            weight = reaction[i]
            factor = rate_factor[i]
            for j in range(n1):
                drive = solid_activity[i, j] - c[i, j]
                factor[j] = k_diss if drive > 0.0 else k_prec
                weight[j] = 0.0
            for p in range(n_phases):
                field = eta[p]
                _tilt_free_row(
                    field[i],
                    field[up],
                    field[down],
                    eta_next[p, i],
                    source_row,
                    weight,
                    w_plus[i],
                    w_minus[i],
                    w_other,
                    barrier_height,
                    kappa,
                    dt,
                    scale,
                )
            for j in range(n1):
                a = beta * dt * factor[j] * weight[j]
                weight[j] = a
                source_row[j] += a * solid_activity[i, j]
            row_max_rate[i] = 0.0
        else:
            tilt6 = np.empty(n1)
            if coupled:
                for j in range(n1):
                    drive = solid_activity[i, j] - c[i, j]
                    tilt6[j] = (k_diss if drive > 0.0 else k_prec) * drive * 6.0
            else:
                for j in range(n1):
                    tilt6[j] = prescribed_tilt[i, j] * 6.0
            rate_bits = np.empty(n1, dtype=np.int64)
            largest = 0
            for p in range(n_phases):
                field = eta[p]
                bits = _explicit_row(
                    field[i],
                    field[up],
                    field[down],
                    eta_next[p, i],
                    source_row,
                    tilt6,
                    rate_bits,
                    w_plus[i],
                    w_minus[i],
                    w_other,
                    barrier_height,
                    kappa,
                    dt,
                    scale,
                )
                largest = max(largest, bits)
            rate_bits[0] = largest
            row_max_rate[i] = rate_bits.view(np.float64)[0]
        if solute_update:
            for j in range(n1):
                c_next[i, j] = c[i, j] + source_row[j]
    # the rows' maxima as bits (NaN above +inf, as in the rows): NumPy's max, NaN kept
    row_bits = row_max_rate.view(np.int64)
    grid_max = np.zeros(1, dtype=np.int64)
    for i in range(n0):
        grid_max[0] = max(grid_max[0], row_bits[i])
    return grid_max.view(np.float64)[0]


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


finish_exchange, finish_exchange_serial = parallel_and_serial(finish_exchange_py)


fused_step_2d, fused_step_2d_serial = parallel_and_serial(fused_step_2d_py)


@numba.njit(cache=True)
def max_abs_coupled_tilt(
    c: NDArray[np.float64], solid_activity: NDArray[np.float64], k_diss: float, k_prec: float
) -> float:
    """max |k (a_s - c)| without temporaries (see :func:`pfdem.phasefield.tilt.coupled_tilt`)."""
    flat_c = c.ravel()
    flat_a = solid_activity.ravel()
    # four running maxima (the maximum is exact in any order): no chain of dependent
    # comparisons through every cell
    m0 = m1 = m2 = m3 = 0.0
    size = flat_c.size
    full = size - size % 4
    for n in range(0, full, 4):
        d0 = flat_a[n] - flat_c[n]
        d1 = flat_a[n + 1] - flat_c[n + 1]
        d2 = flat_a[n + 2] - flat_c[n + 2]
        d3 = flat_a[n + 3] - flat_c[n + 3]
        m0 = max(m0, abs((k_diss if d0 > 0.0 else k_prec) * d0))
        m1 = max(m1, abs((k_diss if d1 > 0.0 else k_prec) * d1))
        m2 = max(m2, abs((k_diss if d2 > 0.0 else k_prec) * d2))
        m3 = max(m3, abs((k_diss if d3 > 0.0 else k_prec) * d3))
    for n in range(full, size):
        drive = flat_a[n] - flat_c[n]
        m0 = max(m0, abs((k_diss if drive > 0.0 else k_prec) * drive))
    return max(max(m0, m1), max(m2, m3))


@numba.njit(cache=True)
def state_is_sound(
    eta: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    c: NDArray[np.float64],
    eta_low: float,
    eta_high: float,
) -> bool:
    """Every η in ``[eta_low, eta_high]`` (NaN is not) and every a_s and c finite: one pass,
    no branch per cell (``v - v`` is 0 for a finite v, NaN otherwise)."""
    sound = True
    flat = eta.ravel()
    for n in range(flat.size):
        v = flat[n]
        sound &= (v >= eta_low) & (v <= eta_high)
    flat = solid_activity.ravel()
    for n in range(flat.size):
        sound &= flat[n] - flat[n] == 0.0
    flat = c.ravel()
    for n in range(flat.size):
        sound &= flat[n] - flat[n] == 0.0
    return sound


@numba.njit(cache=True)
def state_is_sound_with_tilt(
    eta: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    c: NDArray[np.float64],
    eta_low: float,
    eta_high: float,
    k_diss: float,
    k_prec: float,
) -> tuple[bool, float]:
    """:func:`state_is_sound` and :func:`max_abs_coupled_tilt` of the same state in one
    call (the state check after a step, and the max |e_d| the next step's size needs)."""
    sound = state_is_sound(eta, solid_activity, c, eta_low, eta_high)
    return sound, max_abs_coupled_tilt(c, solid_activity, k_diss, k_prec)


@numba.njit(cache=True)
def conserved_mass(
    c: NDArray[np.float64],
    eta: NDArray[np.float64],
    beta: float,
    volumes: NDArray[np.float64],
) -> float:
    """∫(c + β Σ_j η_j) dV of C-contiguous arrays (``eta`` of shape ``(n_phases, *c.shape)``)
    as ``np.sum((c + beta * eta.sum(axis=0)) * volumes)`` computes it, to the last bit: the
    phases added in order per cell, then NumPy's pairwise sum (:mod:`pfdem.reductions`);
    one call instead of four NumPy operations (~25 µs a series row on the main job's grid)."""
    n_phases = eta.shape[0]
    flat_c = c.ravel()
    flat_v = volumes.ravel()
    phases = eta.reshape(n_phases, flat_c.size)
    total = np.zeros(flat_c.size)  # Σ_j η_j, phase after phase (NumPy's axis-0 sum)
    for p in range(n_phases):
        row = phases[p]
        for n in range(flat_c.size):
            total[n] += row[n]
    for n in range(flat_c.size):
        total[n] = (flat_c[n] + beta * total[n]) * flat_v[n]
    return pairwise_sum(total)
