"""The walls of the packing box in the DEM, and the check that no grain went through one.

The DEM's floor, side walls and piston have their faces where the grid's walls begin, and a
depth max(wall cells · Δx, 2R̄) that reaches out of the grid: a grain's overlap with a wall
cannot pass through it (the volume law's force F_n = k_n t A stops growing once the overlap
spans a thin plate, and the grain would then sink through it). The grid's walls hold overlaps
up to the reserve δ_r of :mod:`.box`; :meth:`BoxWalls.first_penetration` finds a grain whose
outline comes closer to the grid's edge than its interface tail needs, so that the scenario
stops (never clips the grain's phase map at the edge).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.scenarios.packing.box import RESERVE_FORCE_FACTOR, grain_outside_grid

__all__ = ["BoxWalls", "Penetration"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Penetration:
    """Grain ``grain`` is ``depth_m`` (m) into ``wall``, ``excess_cells`` too deep."""

    grain: int
    wall: str
    depth_m: float
    excess_cells: float

    def describe(self, wall_cells: int, reserve_m: float) -> str:
        return (
            f"grain {self.grain} went {self.depth_m:.3g} m into the {self.wall}, "
            f"{self.excess_cells:.3g} cells more than the grid's {wall_cells}-cell walls hold "
            f"with its interface (they hold overlaps up to {reserve_m:.3g} m, that of a "
            f"contact carrying {RESERVE_FORCE_FACTOR:g} × σ·2R̄·t)"
        )


@dataclass(frozen=True)
class BoxWalls:
    """Walls of a grid of ``shape`` cells of ``cell_size_m`` (m), ``wall_cells`` thick.

    ``tail_cells``: cells kept between a grain's outline and the grid's edge;
    ``mean_radius_m``: R̄ (m), for the depth of the DEM walls.
    """

    shape: tuple[int, int]
    wall_cells: int
    tail_cells: int
    cell_size_m: float
    mean_radius_m: float

    def dem_bodies(self, piston_y_m: float, force_n: float, density_kg_per_m3: float) -> list[Any]:
        """Floor, left, right and the piston (lower face at ``piston_y_m``, pushed down by
        ``force_n``), the piston with the mass of a wall-cells-thick plate of that density."""
        from pfdem.dem import plate

        nx, ny = self.shape
        nw, dx = self.wall_cells, self.cell_size_m
        x0, x1 = nw * dx, (nx - nw) * dx
        depth = max(nw * dx, 2.0 * self.mean_radius_m)
        bottom, top = nw * dx - depth, ny * dx + depth
        density = density_kg_per_m3 * nw * dx / depth
        return [
            plate(x0 - depth, x1 + depth, bottom, nw * dx, name="floor"),
            plate(x0 - depth, x0, nw * dx, top, name="left"),
            plate(x1, x1 + depth, nw * dx, top, name="right"),
            plate(x0, x1, piston_y_m, piston_y_m + depth, density=density,
                  blocked_dofs=("x", "rotation"), applied_force=(0.0, -force_n), name="piston"),
        ]  # fmt: skip

    def masks(self, piston_y_m: float) -> dict[str, NDArray[np.bool_]]:
        """Cells of the floor, left and right walls and of the piston (cell centres at or
        above its lower face ``piston_y_m``, m), on the grid."""
        nx, _ny = self.shape
        nw, dx = self.wall_cells, self.cell_size_m
        i, j = np.indices(self.shape)
        inner = (i >= nw) & (i < nx - nw)
        y = (j + 0.5) * dx
        return {
            "floor": (j < nw) & inner,
            "left": i < nw,
            "right": i >= nx - nw,
            "piston": (y >= piston_y_m) & inner,
        }

    def first_penetration(
        self, polygons_m: list[FloatArray], piston_y_m: float
    ) -> Penetration | None:
        """The first grain (outline in m, domain frame) too deep in a wall, or None."""
        nx, _ny = self.shape
        nw, dx = self.wall_cells, self.cell_size_m
        for j, v in enumerate(polygons_m):
            out = grain_outside_grid(v / dx, self.shape, self.tail_cells)
            if out is None:
                continue
            wall = "piston" if out[0] == "top" else out[0]
            depth = {
                "floor": nw * dx - v[:, 1].min(),
                "left": nw * dx - v[:, 0].min(),
                "right": v[:, 0].max() - (nx - nw) * dx,
                "piston": v[:, 1].max() - piston_y_m,
            }[wall]
            return Penetration(j, wall, float(depth), out[1])
        return None
