"""Cell geometry of the packing box: wall thickness, grain-box pad and grid shape.

The grid holds, from bottom to top, the floor (``wall_cells`` thick), the grains up to their
highest point, a pad of ``grain_pad`` cells and the piston (``wall_cells``); across, the two
side walls around the inner width W.
"""

from __future__ import annotations

import math

__all__ = ["grain_pad", "grid_shape", "wall_cells"]


def wall_cells(interface_width_cells: float) -> int:
    """Thickness (cells) of the side walls, floor and piston: 2w + 2."""
    return math.ceil(2 * interface_width_cells) + 2


def grain_pad(interface_width_cells: float) -> int:
    """Pad (cells) of a grain's box around its polygon: w + 3."""
    return math.ceil(interface_width_cells) + 3


def grid_shape(w: float, dx: float, width_m: float, top_m: float) -> tuple[int, int]:
    """(nx, ny) of a box of inner width ``width_m`` with grains up to ``top_m`` (m)."""
    nw = wall_cells(w)
    nx = 2 * nw + math.ceil(width_m / dx - 1e-9)
    ny = nw + math.ceil(top_m / dx) + grain_pad(w) + nw
    return nx, ny
