"""Compiled per-step bookkeeping of the indenter test: a_s with front control, and the film
and well saturations, each one pass over the cells that matter (the film bands and a_s in one
call, :func:`bands_and_activity`: a fresh process loads each compiled entry point from the
cache, 3-9 ms apiece).

Same quantities as :func:`pfdem.scenarios.indentation.zones.activity_map` and the scenario's
saturation measures (the array versions stay the reference: the tests compare them); on the
main job's 215 × 53 grid the array versions cost more per step than the Allen-Cahn kernel
(docs/performance.md).
"""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from pfdem.reductions import nan_mean_std, pairwise_sum


@numba.njit(cache=True)
def activity_with_control(
    shape: tuple[int, int],
    radius: int,
    film: int,
    well_start: int,
    film_start: NDArray[np.int64],
    front: NDArray[np.float64],
    base_activity: float,
    control_per_cell: float,
) -> NDArray[np.float64]:
    """a_s: ``max(a (1 + f (z_i - z̄)), 1)`` in the film band of each indenter column i, 1
    elsewhere (paper eq. 10 as the reference implements it); z̄ is the mean front over the
    indenter columns (NaN columns left out).

    Parameters
    ----------
    shape : grid shape (r or x, z)
    radius, film, well_start : indenter columns, film band height, first well row [cells]
    film_start : first film row per indenter column
    front : front position per column [cells]
    base_activity : applied a_s = exp(P V_m / RT)
    control_per_cell : front control f [1/cell]
    """
    total = 0.0
    count = 0
    for i in range(radius):
        if not np.isnan(front[i]):
            total += front[i]
            count += 1
    front_mean = total / count if count else np.nan
    out = np.ones(shape)
    for i in range(radius):
        column = max(base_activity * (1.0 + control_per_cell * (front[i] - front_mean)), 1.0)
        lo = max(film_start[i], 0)
        hi = min(film_start[i] + film, well_start)
        for j in range(lo, hi):
            out[i, j] = column
    return out


@numba.njit(cache=True)
def film_start_update(
    front: NDArray[np.float64],
    previous: NDArray[np.int64],
    film: int,
    well_start: int,
    hysteresis: float,
) -> NDArray[np.int64]:
    """:func:`pfdem.scenarios.indentation.zones.film_start_rows` with ``previous``: the
    bands re-centred on the fronts, ``clip(rint(z_i - film/2), 0, well_start - film)``, once
    some column's front is more than ``hysteresis`` cells from its band's centre; else
    ``previous`` itself (the same object, so a caller can test identity)."""
    radius = previous.size
    moved = False
    for i in range(radius):
        if abs(front[i] - (previous[i] + film / 2.0)) > hysteresis:
            moved = True
            break
    if not moved:
        return previous
    out = np.empty(radius, dtype=np.int64)
    top = well_start - film
    for i in range(radius):
        target = np.rint(front[i] - film / 2.0)
        out[i] = 0 if np.isnan(target) else min(max(int(target), 0), top)
    return out


@numba.njit(cache=True)
def bands_and_activity(
    front: NDArray[np.float64],
    previous: NDArray[np.int64],
    shape: tuple[int, int],
    film: int,
    well_start: int,
    hysteresis: float,
    base_activity: float,
    control_per_cell: float,
) -> tuple[NDArray[np.int64], bool, NDArray[np.float64]]:
    """:func:`film_start_update` then :func:`activity_with_control` on its bands, in one
    call: ``(film_start, changed, a_s)``, ``changed`` whether ``film_start`` differs from
    ``previous`` in any column (``radius`` = ``previous.size``). One cache load in a fresh
    process instead of two (5.0 against 3.7 + 3.1 ms) and one dispatch a step
    (docs/performance.md)."""
    start = film_start_update(front, previous, film, well_start, hysteresis)
    changed = False
    for i in range(previous.size):
        if start[i] != previous[i]:
            changed = True
            break
    activity = activity_with_control(
        shape, previous.size, film, well_start, start, front, base_activity, control_per_cell
    )
    return start, changed, activity


@numba.njit(cache=True)
def saturations(
    c: NDArray[np.float64],
    eta: NDArray[np.float64],
    solid_activity: NDArray[np.float64],
    volumes: NDArray[np.float64],
    radius: int,
    film: int,
    well_start: int,
    film_start: NDArray[np.int64],
    applied_activity: float,
) -> tuple[float, float]:
    """(sat_well, sat_film), ``sat = (c - 1)/(a_s - 1)`` (c in units of c_eq).

    Well: volume mean of c over rows ``>= well_start``, against the applied a_s. Film: volume
    mean over the fluid side (η < 1/2) of each indenter column's band where a_s > 1 (where
    front control floored a_s at 1 there is no drive); NaN when no such cell.
    """
    n0, n1 = c.shape
    excess = 0.0
    volume = 0.0
    for i in range(n0):
        for j in range(well_start, n1):
            excess += (c[i, j] - 1.0) * volumes[i, j]
            volume += volumes[i, j]
    sat_well = excess / volume / (applied_activity - 1.0)
    weighted = 0.0
    fluid = 0.0
    for i in range(radius):
        lo = max(film_start[i], 0)
        hi = min(film_start[i] + film, well_start)
        for j in range(lo, hi):
            a = solid_activity[i, j]
            if eta[i, j] < 0.5 and a > 1.0:
                weighted += (c[i, j] - 1.0) / (a - 1.0) * volumes[i, j]
                fluid += volumes[i, j]
    sat_film = weighted / fluid if fluid > 0.0 else np.nan
    return sat_well, sat_film


@numba.njit(cache=True)
def lowest_front(front: NDArray[np.float64], radius: int) -> float:
    """``nanmin(front[:radius])`` (NaN when every column is NaN), without NumPy's
    per-call overhead (~6 µs a step)."""
    lowest = np.nan
    for i in range(radius):
        z = front[i]
        if z < lowest or (np.isnan(lowest) and not np.isnan(z)):
            lowest = z
    return lowest


@numba.njit(cache=True)
def front_measures(
    eta: NDArray[np.float64],
    volumes: NDArray[np.float64],
    front: NDArray[np.float64],
    radius: int,
) -> tuple[float, float, float]:
    """``(∫_{r<d/2} η dV, nanmean, nanstd)`` of the first ``radius`` columns: the solid
    volume under the indenter (``np.sum(eta[:radius] * volumes[:radius])``) and the mean and
    spread of their front crossings, each the NumPy value to the last bit
    (:mod:`pfdem.reductions`) in one call instead of four NumPy reductions (~80 µs a series
    row)."""
    solid = pairwise_sum(eta[:radius] * volumes[:radius])
    mean, spread = nan_mean_std(front[:radius])
    return solid, mean, spread


@numba.njit(cache=True)
def reset_well(c: NDArray[np.float64], volumes: NDArray[np.float64], well_start: int) -> float:
    """Set the well (rows ``>= well_start`` of every column) to c = 1 (c_eq) in place and
    return the solute removed, ``np.sum((c[:, w:] - 1) * volumes[:, w:])`` to the last bit
    (:mod:`pfdem.reductions`: the excess in the slice's C order, then NumPy's pairwise sum)."""
    n0, n1 = c.shape
    width = n1 - well_start
    excess = np.empty(n0 * width)
    k = 0
    for i in range(n0):
        for j in range(well_start, n1):
            excess[k] = (c[i, j] - 1.0) * volumes[i, j]
            c[i, j] = 1.0
            k += 1
    return pairwise_sum(excess)
