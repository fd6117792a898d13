r"""Cell geometry of the packing box: wall thickness, grain-box pad, grid shape, and the check
that every grain's phase map stays on the grid.

The grid holds, from bottom to top, the floor (``wall_cells`` thick), the grains up to their
highest point, a pad of ``grain_pad`` cells and the piston (``wall_cells``); across, the two
side walls around the inner width W.

The walls of the grid must hold the grains' DEM overlaps with them. The volume law
(k_n = 2σ/(f π R̄), :func:`~pfdem.scenarios.packing.grains.contact_law`) gives a contact of
normal force F the overlap area A = F/(k_n t); that is a length in metres, set by the load
and the stiffness, not by the cell size, while 2w + 2 cells shrink with Δx (8 µm at
Δx = R̄/62.5 against ~6 µm of overlap of the floor grains of the 50-grain packing: the bug of
issue 9). The reserve δ_r (:func:`overlap_reserve_m`) is the depth of the circular segment
of a grain of radius R̄ whose area is the overlap of a contact carrying
:data:`RESERVE_FORCE_FACTOR` × σ·2R̄·t,

.. math::

    R̄^2 \arccos(1 - δ_r/R̄) - (R̄ - δ_r)\sqrt{2R̄δ_r - δ_r^2} = m\, f \pi R̄^2,

(m = :data:`RESERVE_FORCE_FACTOR`, δ_r capped at R̄), and a wall is
max(2w + 2, ⌈δ_r/Δx⌉ + w + 1) cells thick: the overlap plus w + 1 cells in which the
grain's tanh tail falls below 0.4 %. A deeper overlap is refused by
:func:`grain_outside_grid` (the scenario stops the run) rather than clipped.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from pfdem.scenarios.packing.config import PackingSection

__all__ = [
    "PACKED_POROSITY_BOUND",
    "RESERVE_FORCE_FACTOR",
    "grain_outside_grid",
    "grain_pad",
    "grid_shape",
    "overlap_reserve_m",
    "packing_grid_cells",
    "tail_cells",
    "wall_cells",
]

#: contact force, in units of the mean σ·2R̄·t, whose wall overlap the walls hold
RESERVE_FORCE_FACTOR = 8.0
#: porosity (pore area / box area below the piston) above which no packed sample is expected
PACKED_POROSITY_BOUND = 0.45


def overlap_reserve_m(overlap_fraction: float, mean_radius_m: float) -> float:
    """δ_r (m): depth of the segment of a disc of radius R̄ of area m f π R̄² (module doc)."""
    target = min(RESERVE_FORCE_FACTOR * overlap_fraction * math.pi, 0.5 * math.pi)
    lo, hi = 0.0, 1.0  # h / R̄; the segment area / R̄² grows monotonically from 0 to π/2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        area = math.acos(1.0 - mid) - (1.0 - mid) * math.sqrt(2.0 * mid - mid * mid)
        lo, hi = (mid, hi) if area < target else (lo, mid)
    return 0.5 * (lo + hi) * mean_radius_m


def tail_cells(interface_width_cells: float) -> int:
    """Cells kept between a grain's outline and the grid's edge: w + 1 (η < 0.4 % there)."""
    return math.ceil(interface_width_cells) + 1


def wall_cells(interface_width_cells: float, dx: float, reserve_m: float) -> int:
    """Thickness (cells) of the side walls, floor and piston: max(2w + 2, ⌈δ_r/Δx⌉ + w + 1)."""
    base = math.ceil(2 * interface_width_cells) + 2
    return max(base, math.ceil(reserve_m / dx - 1e-9) + tail_cells(interface_width_cells))


def grain_pad(interface_width_cells: float) -> int:
    """Pad (cells) of a grain's box around its polygon: w + 3."""
    return math.ceil(interface_width_cells) + 3


def grid_shape(
    w: float, dx: float, width_m: float, top_m: float, reserve_m: float
) -> tuple[int, int]:
    """(nx, ny) of a box of inner width ``width_m`` with grains up to ``top_m`` (m)."""
    nw = wall_cells(w, dx, reserve_m)
    nx = 2 * nw + math.ceil(width_m / dx - 1e-9)
    ny = nw + math.ceil(top_m / dx) + grain_pad(w) + nw
    return nx, ny


def grain_outside_grid(
    vertices_cells: NDArray[np.float64], shape: tuple[int, ...], margin_cells: int
) -> tuple[str, float] | None:
    """The side ("floor", "left", "right", "top") where a grain's outline (cells) comes
    closer than ``margin_cells`` to the grid's edge, and by how many cells; None if nowhere."""
    lo, hi = vertices_cells.min(axis=0), vertices_cells.max(axis=0)
    excess = {
        "floor": margin_cells - lo[1],
        "left": margin_cells - lo[0],
        "right": hi[0] - (shape[0] - margin_cells),
        "top": hi[1] - (shape[1] - margin_cells),
    }
    side = max(excess, key=lambda k: excess[k])
    return (side, float(excess[side])) if excess[side] > 0.0 else None


def packing_grid_cells(s: PackingSection, interface_width_cells: float) -> int:
    """Cells of the grid, without packing or allocating (for the memory preflight).

    File grains: exact (their highest vertex). Generated grains: their packed height is
    taken as ∫ grains / (W (1 - φ_b)) with the porosity bound φ_b =
    :data:`PACKED_POROSITY_BOUND` (capped by the height of their initial grid,
    :func:`pfdem.dem.generator.irregular_grains`, no DEM): an estimate from above for
    packings under stress (measured porosities 0.25-0.33).
    """
    from pfdem.scenarios.packing.grains import mean_equivalent_radius_m

    if s.source == "file":
        from pfdem.scenarios.packing.grains import read_grains_file

        grains = read_grains_file(s.grains_file)
        width = s.box_width_m
        top = max(float(g.vertices[:, 1].max()) for g in grains) if grains else 0.0
        radius = mean_equivalent_radius_m(grains) if grains else s.mean_radius_m
    else:
        from pfdem.dem import PackingSpec
        from pfdem.dem.generator import irregular_grains

        spec = PackingSpec(
            n_grains=s.n_grains, mean_radius_m=s.mean_radius_m, radius_cv=s.radius_cv,
            irregularity=s.irregularity, n_vertices=s.n_vertices, seed=s.seed,
        )  # fmt: skip
        grains, width, grid_top = irregular_grains(spec)
        area = sum(g.area for g in grains)
        top = min(grid_top, area / (width * (1.0 - PACKED_POROSITY_BOUND)))
        radius = mean_equivalent_radius_m(grains)  # packing moves them rigidly
    reserve = overlap_reserve_m(s.dem_overlap_fraction, radius)
    nx, ny = grid_shape(interface_width_cells, s.cell_size_m, width, top, reserve)
    return nx * ny
