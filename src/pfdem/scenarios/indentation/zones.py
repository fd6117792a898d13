"""Zones of the indenter test, in cells, from the geometry and the current front.

Axis 0 is r (or x in the plane variant), axis 1 is z (up). Columns ``< radius`` lie under
the indenter, the ``tube`` columns outside it. From the bottom up:

- material: the dissolving layer (κ_c = 0);
- film: under the indenter, a band of ``film`` cells centred on each column's front
  (``round(front - film/2)`` is its first row, so the band moves one cell at a time);
- indenter: under the indenter, from the film to the well (κ_c = 0, does not dissolve);
- tube: outside the indenter, every row below the well (pore fluid: the gap between the
  indenter's side and the material it sinks into, connected to the film at any depth);
- well: the top ``well`` rows (pore fluid, evacuated).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class IndentationCells:
    """Geometry in cells."""

    radius: int
    tube: int
    film: int
    well: int
    material: int
    indenter_height: int

    @cached_property  # read a few times every step
    def shape(self) -> tuple[int, int]:
        return (self.radius + self.tube, self.material + self.indenter_height + self.well)

    @cached_property
    def well_start(self) -> int:
        return self.shape[1] - self.well


@dataclass(frozen=True)
class Zones:
    """Boolean masks of the grid's shape, and the film band's first row per column."""

    material: NDArray[np.bool_]
    film: NDArray[np.bool_]
    indenter: NDArray[np.bool_]
    tube: NDArray[np.bool_]
    well: NDArray[np.bool_]
    film_start: NDArray[np.int64]


def film_start_rows(
    cells: IndentationCells,
    front: NDArray[np.float64],
    previous: NDArray[np.int64] | None = None,
    hysteresis: float = 1.0,
) -> NDArray[np.int64]:
    """First row of the film band per indenter column, from the front positions (cells).

    The bands are re-centred on the fronts (all columns at once) only once some column's
    front is more than ``hysteresis`` cells from its band's centre, so that the κ_c map (and
    the solute matrix's factorisation) changes a few times per cell of front travel, not at
    every step in which one column crosses a cell boundary.
    """
    target = np.rint(front[: cells.radius] - cells.film / 2.0).astype(np.int64)
    target = np.clip(target, 0, cells.well_start - cells.film)
    if previous is None:
        return target
    centre = previous + cells.film / 2.0
    off = np.abs(front[: cells.radius] - centre)
    return target if bool(np.nanmax(off) > hysteresis) else previous


@numba.njit(cache=True)
def _zone_masks(
    nr: int, nz: int, radius: int, film: int, well_start: int, start: NDArray[np.int64]
) -> tuple[
    NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]
]:
    """(material, film, indenter, tube, well) of the module doc, in one pass over the cells
    (``start[r]`` the film band's first row of indenter column ``r < radius``)."""
    material = np.zeros((nr, nz), dtype=np.bool_)
    band = np.zeros((nr, nz), dtype=np.bool_)
    indenter = np.zeros((nr, nz), dtype=np.bool_)
    tube = np.zeros((nr, nz), dtype=np.bool_)
    well = np.zeros((nr, nz), dtype=np.bool_)
    for r in range(nr):
        for z in range(well_start, nz):
            well[r, z] = True
        if r >= radius:
            for z in range(min(well_start, nz)):
                tube[r, z] = True
            continue
        for z in range(min(well_start, nz)):
            if z < start[r]:
                material[r, z] = True
            elif z < start[r] + film:
                band[r, z] = True
            else:
                indenter[r, z] = True
    return material, band, indenter, tube, well


def build_zones(cells: IndentationCells, film_start: NDArray[np.int64]) -> Zones:
    """The zones of the module doc for the film band's first rows ``film_start`` (one per
    indenter column)."""
    nr, nz = cells.shape
    start = np.ascontiguousarray(film_start, dtype=np.int64)
    if start.shape != (cells.radius,):
        raise ValueError(f"film_start must have {cells.radius} entries, got {start.shape}")
    material, film, indenter, tube, well = _zone_masks(
        nr, nz, cells.radius, cells.film, cells.well_start, start
    )
    return Zones(material, film, indenter, tube, well, film_start.copy())


def diffusivity_map(
    zones: Zones, film_diffusivity: float, pore_factor: float
) -> NDArray[np.float64]:
    """κ_c: film value in the film, ``pore_factor`` × that in tube and well, 0 elsewhere."""
    return _fill_map(zones.film, zones.tube, zones.well, film_diffusivity, pore_factor)


@numba.njit(cache=True)
def _fill_map(
    film: NDArray[np.bool_],
    tube: NDArray[np.bool_],
    well: NDArray[np.bool_],
    film_diffusivity: float,
    pore_factor: float,
) -> NDArray[np.float64]:
    pore = pore_factor * film_diffusivity
    out = np.zeros(film.shape)
    for r in range(film.shape[0]):
        for z in range(film.shape[1]):
            if tube[r, z] or well[r, z]:
                out[r, z] = pore
            elif film[r, z]:
                out[r, z] = film_diffusivity
    return out


def activity_map(
    cells: IndentationCells,
    zones: Zones,
    base_activity: float,
    front: NDArray[np.float64],
    control_per_cell: float,
) -> NDArray[np.float64]:
    """a_s in the film under the indenter with front control, 1 elsewhere.

    a_s,i = a_s (1 + f (z_i - mean z)) per indenter column i (paper eq. 10 as the reference
    implements it; the printed equation omits the ``1 +``), floored at 1 (no tension).
    """
    out = np.ones(zones.film.shape)
    under_front = front[: cells.radius]
    correction = 1.0 + control_per_cell * (under_front - np.nanmean(under_front))
    column = np.maximum(base_activity * correction, 1.0)
    loaded = zones.film.copy()
    loaded[cells.radius :, :] = False
    out[: cells.radius, :] = np.where(loaded[: cells.radius, :], column[:, None], 1.0)
    return out
