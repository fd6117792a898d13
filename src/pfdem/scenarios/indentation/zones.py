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


def build_zones(cells: IndentationCells, film_start: NDArray[np.int64]) -> Zones:
    nr, nz = cells.shape
    rows = np.arange(nz)[None, :]
    cols = np.arange(nr)[:, None]
    under = cols < cells.radius
    start = np.zeros(nr, dtype=np.int64)
    start[: cells.radius] = film_start
    start_b = start[:, None]
    well = np.broadcast_to(rows >= cells.well_start, (nr, nz))
    film = under & (rows >= start_b) & (rows < start_b + cells.film) & ~well
    indenter = under & (rows >= start_b + cells.film) & ~well
    tube = np.broadcast_to(~under, (nr, nz)) & ~well
    material = ~(film | indenter | tube | well)
    return Zones(material, film, indenter, tube, np.array(well), film_start.copy())


def diffusivity_map(
    zones: Zones, film_diffusivity: float, pore_factor: float
) -> NDArray[np.float64]:
    """κ_c: film value in the film, ``pore_factor`` × that in tube and well, 0 elsewhere."""
    out = np.zeros(zones.film.shape)
    out[zones.film] = film_diffusivity
    out[zones.tube | zones.well] = pore_factor * film_diffusivity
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
