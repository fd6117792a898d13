r"""Overlap geometry of two polygons, for reports and tests (the step uses the stage kernels).

:func:`overlap_geometry` gives the total overlap of two bodies: area :math:`A`, centroid
:math:`\mathbf{x}_o`, :math:`\mathbf{S} = \partial A/\partial\mathbf{u}_j` and
:math:`M = \partial A/\partial\theta_j` (:mod:`pfdem.dem.regions`); :func:`overlap_regions`
the same per connected overlap region, which is what the contact law acts on;
:func:`overlap_polygons` the overlap as disjoint convex polygons, and
:func:`region_polygons` those polygons grouped by region.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pfdem.dem.clip import clip_buffers, clip_convex
from pfdem.dem.pieces import pack_pieces, piece_edge_neighbors
from pfdem.dem.polygon import Polygon
from pfdem.dem.regions import pair_regions, parts_touch, region_scratch

__all__ = [
    "OverlapGeometry",
    "overlap_geometry",
    "overlap_polygons",
    "overlap_regions",
    "region_polygons",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class OverlapGeometry:
    """Overlap of two bodies i and j (or one region of it), all in the world frame.

    Attributes
    ----------
    area : float
        Overlap area A (m²); the overlap volume is V = t A.
    centroid : ndarray, shape (2,)
        Overlap centroid (m); NaN when ``area == 0``.
    area_gradient : ndarray, shape (2,)
        S = ∂A/∂u_j (m): A grows when body j moves along S.
    area_moment : float
        M = ∂A/∂θ_j (m²), rotation of body j about ``pivot``.
    pivot : ndarray, shape (2,)
        The centroid of body j used for M (m).
    """

    area: float
    centroid: FloatArray
    area_gradient: FloatArray
    area_moment: float
    pivot: FloatArray


def _regions(poly_i: Polygon, poly_j: Polygon, pivot: FloatArray) -> FloatArray:
    pieces = list(poly_i.convex_pieces) + list(poly_j.convex_pieces)
    n_i, n_j = len(poly_i.convex_pieces), len(poly_j.convex_pieces)
    vx, vy, start, cx, cy, r = pack_pieces(pieces)
    neighbors = piece_edge_neighbors(pieces, np.array([0] * n_i + [1] * n_j, dtype=np.int64))
    stride = max(n_i, n_j)
    cap = 4 * int(np.diff(start).max()) + 8
    buffers, owners, parts, part_index, regions = region_scratch(stride, cap)
    n = pair_regions(
        vx, vy, start, cx, cy, r, neighbors, 0, n_i, n_i, n_i + n_j, stride,
        float(pivot[0]), float(pivot[1]), buffers, owners, parts, part_index, regions,
    )  # fmt: skip
    if n < 0:
        raise RuntimeError("overlap clipping overflowed its work buffers")
    return regions[:n].copy()


def _geometry(row: FloatArray, pivot: FloatArray) -> OverlapGeometry:
    area = float(row[0])
    centroid = np.array([row[1] / area, row[2] / area]) if area > 0.0 else np.full(2, np.nan)
    return OverlapGeometry(
        area=max(area, 0.0),
        centroid=centroid,
        area_gradient=np.array([row[3], row[4]]),
        area_moment=float(row[5]),
        pivot=pivot.copy(),
    )


def overlap_regions(
    poly_i: Polygon, poly_j: Polygon, pivot_j: FloatArray | None = None
) -> list[OverlapGeometry]:
    """Geometry of each connected overlap region of two polygons, ordered by region code.

    Examples
    --------
    A bar across both arms of a U touches it in two places, pushed apart along ±x:

    >>> u = Polygon([[0, 0], [3, 0], [3, 2], [2, 2], [2, 1], [1, 1], [1, 2], [0, 2]])
    >>> bar = Polygon([[0.8, 1.5], [2.2, 1.5], [2.2, 1.8], [0.8, 1.8]])
    >>> sorted(g.area_gradient.round(6).tolist() for g in overlap_regions(u, bar))
    [[-0.3, 0.0], [0.3, 0.0]]
    """
    pivot = poly_j.centroid if pivot_j is None else np.asarray(pivot_j, dtype=np.float64)
    return [_geometry(row, pivot) for row in _regions(poly_i, poly_j, pivot)]


def overlap_geometry(
    poly_i: Polygon, poly_j: Polygon, pivot_j: FloatArray | None = None
) -> OverlapGeometry:
    """Exact total overlap geometry of two polygons (convex or not): the sum of the regions.

    Parameters
    ----------
    poly_i, poly_j : Polygon
        The two polygons (m), world frame.
    pivot_j : ndarray, shape (2,), optional
        Point about which body j rotates for M (m); its centroid by default.

    Examples
    --------
    >>> a = Polygon([[0, 0], [2, 0], [2, 2], [0, 2]])
    >>> b = Polygon([[1, 1], [3, 1], [3, 3], [1, 3]])
    >>> g = overlap_geometry(a, b)
    >>> g.area, g.centroid.tolist(), g.area_gradient.tolist()
    (1.0, [1.5, 1.5], [-1.0, -1.0])
    """
    pivot = poly_j.centroid if pivot_j is None else np.asarray(pivot_j, dtype=np.float64)
    rows = _regions(poly_i, poly_j, pivot)
    return _geometry(rows[:, :6].sum(axis=0) if rows.shape[0] else np.zeros(6), pivot)


def _parts(
    pieces_i: list[FloatArray], pieces_j: list[FloatArray]
) -> list[tuple[int, int, FloatArray]]:
    out: list[tuple[int, int, FloatArray]] = []
    if not pieces_i or not pieces_j:
        return out
    buf, own = clip_buffers(max(len(p) for p in [*pieces_i, *pieces_j]))
    for a, p in enumerate(pieces_i):
        for b, q in enumerate(pieces_j):
            n = clip_convex(
                np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]),
                np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1]),
                buf[0], buf[1], own[0], buf[2], buf[3], own[1],
            )  # fmt: skip
            if n < 0:
                raise RuntimeError("overlap clipping overflowed its work buffers")
            if n >= 3:
                poly = np.column_stack([buf[0, :n], buf[1, :n]])
                x, y = poly[:, 0], poly[:, 1]
                if 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) > 0.0:
                    out.append((a, b, poly))
    return out


def overlap_polygons(pieces_i: list[FloatArray], pieces_j: list[FloatArray]) -> list[FloatArray]:
    """The overlap of two bodies as convex polygons (one per overlapping pair of pieces).

    Parameters
    ----------
    pieces_i, pieces_j : list of ndarray, each shape (k, 2)
        Convex CCW pieces of the two bodies, world frame (m).

    Returns
    -------
    list of ndarray, each shape (m, 2)
        Disjoint convex polygons whose union is the overlap (empty list when none).
    """
    return [poly for _, _, poly in _parts(pieces_i, pieces_j)]


def region_polygons(
    pieces_i: list[FloatArray], pieces_j: list[FloatArray], code_stride: int | None = None
) -> dict[int, list[FloatArray]]:
    """The overlap polygons grouped by region, keyed by region code (:mod:`pfdem.dem.regions`).

    Parameters
    ----------
    pieces_i, pieces_j : list of ndarray, each shape (k, 2)
        Convex CCW pieces of the two bodies (each body's pieces cut from one vertex array),
        world frame (m).
    code_stride : int, optional
        m of the region code (>= both piece counts); the larger piece count by default.
    """
    parts = _parts(pieces_i, pieces_j)
    if not parts:
        return {}
    n_i = len(pieces_i)
    pieces = list(pieces_i) + list(pieces_j)
    vx, vy, start, _, _, _ = pack_pieces(pieces)
    neighbors = piece_edge_neighbors(
        pieces, np.array([0] * n_i + [1] * len(pieces_j), dtype=np.int64)
    )
    stride = max(n_i, len(pieces_j)) if code_stride is None else int(code_stride)
    parent = list(range(len(parts)))

    def find(a: int) -> int:
        while parent[a] != a:
            a = parent[a]
        return a

    for a, (pa, qa, _) in enumerate(parts):
        for b in range(a + 1, len(parts)):
            pb, qb, _ = parts[b]
            ra, rb = find(a), find(b)
            if ra != rb and parts_touch(vx, vy, start, neighbors, pa, n_i + qa, pb, n_i + qb):
                parent[max(ra, rb)] = min(ra, rb)
    out: dict[int, list[FloatArray]] = {}
    labels: dict[int, int] = {}
    for a, (pa, qa, poly) in enumerate(parts):
        root = find(a)
        if root not in labels:
            labels[root] = pa * stride + qa
        out.setdefault(labels[root], []).append(poly)
    return out
