r"""Phase fields of many grains in a few shared order parameters, each grain in its own box.

Memory must not grow as (grains × cells): grain j lives in order parameter :math:`k_j`
(graph colouring: grains whose boxes come closer than ``separation`` cells get different
order parameters, as polycrystal phase-field codes do), inside its own box of cells that
follows it (its polygon's bounding box widened by a pad); when grains rearrange so that two
boxes of one order parameter touch, one of them moves to a free order parameter. Within its
box, order parameter :math:`k_j` holds grain j only, so every per-grain operation (polygon,
rigid motion, contact zone) works on that box: its cost grows with the grain's size, not with
the domain. Memory is (order parameters × cells); the solute c lives on the whole domain.

Initial profile: :math:`\eta_j = \tfrac12[1 - \tanh(d_j/\sqrt{2\kappa/h})]` with
:math:`d_j` the signed distance (cells; > 0 outside) to the grain's polygon.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import shapely
from numpy.typing import NDArray

from pfdem.coupling.dem_to_pf import move_phase_map
from pfdem.dem import Polygon
from pfdem.phasefield.free_energy import equilibrium_profile

__all__ = ["GrainBoxes", "colour_grains", "polygon_box", "raster_grain"]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]


def _boxes_touch(a: IntArray, b: IntArray, gap: int) -> bool:
    return bool(a[0] < b[1] + gap and b[0] < a[1] + gap and a[2] < b[3] + gap and b[2] < a[3] + gap)


def colour_grains(boxes: IntArray, separation: int, n_colours: int) -> IntArray:
    """Colouring: grains whose boxes come within ``separation`` cells differ in colour.

    Welsh-Powell order (most neighbours first), each grain the lowest free colour.

    Raises
    ------
    ValueError
        When ``n_colours`` order parameters are not enough.
    """
    n = boxes.shape[0]
    near = np.zeros((n, n), dtype=bool)
    for j in range(n):
        for i in range(j):
            near[i, j] = near[j, i] = _boxes_touch(boxes[i], boxes[j], separation)
    colours = np.full(n, -1, dtype=np.int64)
    for j in sorted(range(n), key=lambda k: (-int(near[k].sum()), k)):
        used = set(colours[near[j]].tolist())
        free = [k for k in range(n_colours) if k not in used]
        if not free:
            raise ValueError(
                f"packing.order_parameters = {n_colours} is too few: grain {j} has neighbours "
                f"in all of them; raise it"
            )
        colours[j] = free[0]
    return colours


def polygon_box(vertices_cells: FloatArray, shape: tuple[int, ...], pad: int) -> IntArray:
    """[i0, i1, j0, j1]: the cells of the polygon's bounding box widened by ``pad``, clipped."""
    lo = np.floor(vertices_cells.min(axis=0)).astype(np.int64) - pad
    hi = np.ceil(vertices_cells.max(axis=0)).astype(np.int64) + pad
    return np.array(
        [max(lo[0], 0), min(hi[0], shape[0]), max(lo[1], 0), min(hi[1], shape[1])],
        dtype=np.int64,
    )


def raster_grain(
    polygon_cells: Polygon, shape: tuple[int, ...], pad: int, kappa: float, barrier: float
) -> tuple[IntArray, FloatArray]:
    """Box [i0, i1) x [j0, j1) (cells) around a polygon in cell units, and η_j on it."""
    box = polygon_box(polygon_cells.vertices, shape, pad)
    i0, i1, j0, j1 = (int(v) for v in box)
    x, y = np.meshgrid(np.arange(i0, i1) + 0.5, np.arange(j0, j1) + 0.5, indexing="ij")
    poly = polygon_cells.to_shapely()
    d = shapely.distance(poly.boundary, shapely.points(x.ravel(), y.ravel())).reshape(x.shape)
    inside = shapely.contains_xy(poly, x, y)
    eta = equilibrium_profile(np.where(inside, -d, d), kappa, barrier)
    return box, eta


@dataclass
class GrainBoxes:
    """Where each grain lives: order parameter ``colour[j]`` and box ``box[j]`` (cells)."""

    colour: IntArray
    box: IntArray
    separation: int

    def view(self, eta: FloatArray, j: int) -> FloatArray:
        """η_j on its box (a view into the shared order parameter)."""
        i0, i1, j0, j1 = self.box[j]
        return eta[self.colour[j], i0:i1, j0:j1]

    def move(
        self,
        eta: FloatArray,
        j: int,
        translation_cells: FloatArray,
        rotation: float,
        centre_cells: FloatArray,
        new_box: IntArray,
    ) -> None:
        """Move grain j rigidly (bilinear, :func:`move_phase_map`) into its ``new_box``.

        The map is resampled on the union of the old box and the new one; the other grains
        of its order parameter stay out of that union (:meth:`separate`).
        """
        old = self.box[j].copy()
        u = np.array(
            [min(old[0], new_box[0]), max(old[1], new_box[1]),
             min(old[2], new_box[2]), max(old[3], new_box[3])]
        )  # fmt: skip
        k = self.colour[j]
        region = eta[k, u[0] : u[1], u[2] : u[3]]
        local = np.zeros_like(region)
        inner = (slice(old[0] - u[0], old[1] - u[0]), slice(old[2] - u[2], old[3] - u[2]))
        local[inner] = region[inner]
        centre = np.asarray(centre_cells, dtype=float) - np.array([u[0], u[2]])
        moved = move_phase_map(local, translation_cells, rotation, centre=centre)
        region -= local
        region += moved
        self.box[j] = new_box

    def prepare_moves(self, eta: FloatArray, new_boxes: IntArray) -> int:
        """Recolour, before the moves, every grain whose footprint (the union of its old and
        new box, where :meth:`move` resamples it) would touch the footprint of a grain of its
        own order parameter. The old boxes of one order parameter are apart, so the η moved
        to the free order parameter is the grain's own; afterwards every move resamples a
        region that holds its grain only. Returns the number of grains recoloured.
        """
        old = self.box
        foot = np.column_stack([np.minimum(old[:, 0], new_boxes[:, 0]),
                                np.maximum(old[:, 1], new_boxes[:, 1]),
                                np.minimum(old[:, 2], new_boxes[:, 2]),
                                np.maximum(old[:, 3], new_boxes[:, 3])])  # fmt: skip
        moved = 0
        for j in range(old.shape[0]):
            near = _touching_boxes(foot, j, 1)
            if not np.any(self.colour[near] == self.colour[j]):
                continue
            used = set(self.colour[_touching_boxes(foot, j, self.separation)].tolist())
            self._recolour(eta, j, used)
            moved += 1
        return moved

    def _recolour(self, eta: FloatArray, j: int, used: set[int]) -> None:
        free = [k for k in range(eta.shape[0]) if k not in used]
        if not free:
            raise RuntimeError(
                f"grain {j} has neighbours in all {eta.shape[0]} order parameters; raise "
                "packing.order_parameters"
            )
        i0, i1, j0, j1 = self.box[j]
        eta[free[0], i0:i1, j0:j1] += eta[self.colour[j], i0:i1, j0:j1]
        eta[self.colour[j], i0:i1, j0:j1] = 0.0
        self.colour[j] = free[0]

    def _touching(self, j: int, gap: int) -> NDArray[np.bool_]:
        return _touching_boxes(self.box, j, gap)

    def separate(self, eta: FloatArray) -> int:
        """Give a free order parameter to every grain whose box touches one of its own colour.

        The grain's box is moved from one order parameter to the other (η added there, removed
        here; the sum is unchanged). Returns the number of grains recoloured.

        Raises
        ------
        RuntimeError
            When no order parameter is free around a grain (raise ``order_parameters``).
        """
        moved = 0
        for j in range(self.box.shape[0]):
            near = self._touching(j, 1)
            if not np.any(self.colour[near] == self.colour[j]):
                continue
            self._recolour(eta, j, set(self.colour[self._touching(j, self.separation)].tolist()))
            moved += 1
        return moved


def _touching_boxes(boxes: IntArray, j: int, gap: int) -> NDArray[np.bool_]:
    """Boxes that come within ``gap`` cells of box j (j itself excluded)."""
    b, a = boxes, boxes[j]
    out = (b[:, 0] < a[1] + gap) & (a[0] < b[:, 1] + gap)
    out &= (b[:, 2] < a[3] + gap) & (a[2] < b[:, 3] + gap)
    out[j] = False
    return np.asarray(out)
