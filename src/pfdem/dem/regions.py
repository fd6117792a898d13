r"""Overlap regions of two bodies: the connected parts of their overlap, each with its geometry.

The overlap O of bodies i and j is the union of the parts :math:`O_{pq} = P_p \cap Q_q` cut by
every convex piece :math:`P_p` of i from every convex piece :math:`Q_q` of j
(:func:`~pfdem.dem.clip.clip_convex`). Two parts belong to one *region* when they share a
boundary segment of positive length; since pieces tile their body, that happens only across an
internal diagonal: parts :math:`O_{pq}` and :math:`O_{pq'}` (q, q' neighbours through the diagonal
e) touch iff :math:`e \cap P_p` has positive length (both parts meet e in exactly that set), and
alike with the roles of i and j swapped. A region is a connected component of this relation.

Each region r carries, exactly (sums over its parts, relative to the centroid
:math:`\mathbf{c}_j` of body j):

.. math::

    A_r,\quad \int_{O_r} \mathbf{x}\, dA,\quad
    \mathbf{S}_r = \int_{\partial O_r \cap \partial B_j} \mathbf{n}_j\, ds,\quad
    M_r = \int_{\partial O_r \cap \partial B_j}
        (\mathbf{x} - \mathbf{c}_j) \times \mathbf{n}_j\, ds,

(m², m³, m, m²): :math:`\mathbf{S}_r = \partial A_r / \partial \mathbf{u}_j` and
:math:`M_r = \partial A_r / \partial \theta_j` (docs/dem.md), the internal diagonals cancelling
inside a region. A non-convex body that touches another in several places gets one region, hence
one contact with its own normal, per place; the sum over regions is the pair's total.

Every region is labelled by the smallest *part code* :math:`(p - p_0)\,m + (q - q_0)` among its
parts (:math:`p_0, q_0` the first pieces of the two bodies, :math:`m` the largest piece count of
a body), which stays the same from one step to the next while that part persists; the contact
keys (and the friction history) use it.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from pfdem.dem.clip import clip_convex, segment_fraction_inside

__all__ = ["REGION_COLUMNS", "pair_regions", "part_sums", "parts_touch", "region_scratch"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: columns of a region row: area, first moments, area gradient, area moment, part code
REGION_COLUMNS = ("area", "first_x", "first_y", "s_x", "s_y", "moment", "code")

#: a diagonal shared over less than this fraction of its length does not join two parts
_TOUCH_FRACTION = 1e-9


@nb.njit(cache=True)
def region_scratch(
    max_pieces_per_body: int, capacity: int
) -> tuple[FloatArray, NDArray[np.int8], FloatArray, IntArray, FloatArray]:
    """Work arrays of :func:`pair_regions`: clip buffers, owners, parts, part indices, regions."""
    m = max_pieces_per_body * max_pieces_per_body
    return (
        np.empty((4, capacity)),
        np.empty((2, capacity), dtype=np.int8),
        np.empty((m, 6)),
        np.empty((m, 4), dtype=np.int64),
        np.empty((m, 7)),
    )


@nb.njit(cache=True)
def _find(parent: IntArray, a: int) -> int:
    while parent[a] != a:
        parent[a] = parent[parent[a]]
        a = parent[a]
    return a


@nb.njit(cache=True)
def _shared_edge(edge_neighbor: IntArray, piece_start: IntArray, p: int, p_other: int) -> int:
    """First vertex index of the edge of piece p that borders piece p_other (-1: none)."""
    for k in range(piece_start[p], piece_start[p + 1]):
        if edge_neighbor[k] == p_other:
            return k
    return -1


@nb.njit(cache=True)
def _edge_fraction(
    vx: FloatArray, vy: FloatArray, piece_start: IntArray, p: int, k: int, q: int
) -> float:
    """Fraction of edge k of piece p that lies inside piece q."""
    k1 = k + 1 if k + 1 < piece_start[p + 1] else piece_start[p]
    return segment_fraction_inside(
        vx[k], vy[k], vx[k1], vy[k1], vx, vy, piece_start[q], piece_start[q + 1]
    )


@nb.njit(cache=True)
def parts_touch(
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    edge_neighbor: IntArray,
    pa: int,
    qa: int,
    pb: int,
    qb: int,
) -> bool:
    """True when parts P_pa ∩ Q_qa and P_pb ∩ Q_qb share a boundary segment (module doc)."""
    if pa == pb:
        e = _shared_edge(edge_neighbor, piece_start, qa, qb)
        return e >= 0 and _edge_fraction(vx, vy, piece_start, qa, e, pa) > _TOUCH_FRACTION
    if qa == qb:
        e = _shared_edge(edge_neighbor, piece_start, pa, pb)
        return e >= 0 and _edge_fraction(vx, vy, piece_start, pa, e, qa) > _TOUCH_FRACTION
    # both bodies change piece: the two diagonals must run along each other
    e = _shared_edge(edge_neighbor, piece_start, pa, pb)
    f = _shared_edge(edge_neighbor, piece_start, qa, qb)
    if e < 0 or f < 0:
        return False
    return (
        _edge_fraction(vx, vy, piece_start, pa, e, qa) > _TOUCH_FRACTION
        and _edge_fraction(vx, vy, piece_start, pa, e, qb) > _TOUCH_FRACTION
    )


@nb.njit(cache=True, inline="always")
def part_sums(
    ox: FloatArray, oy: FloatArray, oo: NDArray[np.int8], n: int, cjx: float, cjy: float
) -> tuple[float, float, float, float, float, float]:
    """A, 6 ∫(x - c_j) dA, S, M of one clipped part (n vertices, owners ``oo``), about c_j."""
    area = 0.0
    fx = 0.0
    fy = 0.0
    s_x = 0.0
    s_y = 0.0
    mom = 0.0
    # relative to c_j: better round-off, and M is taken about c_j
    for k in range(n):
        x0 = ox[k] - cjx
        y0 = oy[k] - cjy
        k1 = k + 1 if k + 1 < n else 0
        x1 = ox[k1] - cjx
        y1 = oy[k1] - cjy
        c = x0 * y1 - x1 * y0
        area += 0.5 * c
        fx += (x0 + x1) * c
        fy += (y0 + y1) * c
        if oo[k] == 1:
            ex = x1 - x0
            ey = y1 - y0
            # outward normal times length of a CCW edge: (ey, -ex)
            s_x += ey
            s_y -= ex
            mom -= 0.5 * ((x0 + x1) * ex + (y0 + y1) * ey)
    return area, fx, fy, s_x, s_y, mom


@nb.njit(cache=True)
def pair_regions(
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    pieces_i0: int,
    pieces_i1: int,
    pieces_j0: int,
    pieces_j1: int,
    code_stride: int,
    cjx: float,
    cjy: float,
    buffers: FloatArray,
    owners: NDArray[np.int8],
    parts: FloatArray,
    part_index: IntArray,
    regions: FloatArray,
) -> int:
    """Overlap regions of body i (pieces [i0, i1)) and body j (pieces [j0, j1)).

    Parameters
    ----------
    vx, vy, piece_start, piece_cx, piece_cy, piece_r : ndarray
        World-frame convex pieces of all bodies (:func:`pfdem.dem.pieces.pack_pieces`).
    edge_neighbor : ndarray, shape (n_vertices_total,)
        :func:`pfdem.dem.pieces.piece_edge_neighbors`.
    code_stride : int
        m of the part code, >= the piece count of every body.
    cjx, cjy : float
        Centroid of body j (m), the pivot of M.
    buffers, owners, parts, part_index, regions : ndarray
        Work arrays from :func:`region_scratch`; on return ``regions[:n]`` holds the regions,
        columns :data:`REGION_COLUMNS` (first moments in the world frame), sorted by code.

    Returns
    -------
    int
        Number of regions n (0: no overlap; -1: the clip buffers overflowed).
    """
    n_parts = 0
    for p in range(pieces_i0, pieces_i1):
        a0, a1 = piece_start[p], piece_start[p + 1]
        for q in range(pieces_j0, pieces_j1):
            dx = piece_cx[q] - piece_cx[p]
            dy = piece_cy[q] - piece_cy[p]
            rr = piece_r[p] + piece_r[q]
            if dx * dx + dy * dy >= rr * rr:
                continue
            b0, b1 = piece_start[q], piece_start[q + 1]
            n = clip_convex(
                vx[a0:a1], vy[a0:a1], vx[b0:b1], vy[b0:b1],
                buffers[0], buffers[1], owners[0], buffers[2], buffers[3], owners[1],
            )  # fmt: skip
            if n < 0:
                return -1
            if n == 0:
                continue
            area, fx, fy, s_x, s_y, mom = part_sums(buffers[0], buffers[1], owners[0], n, cjx, cjy)
            if not area > 0.0:
                continue
            parts[n_parts, 0] = area
            parts[n_parts, 1] = fx / 6.0
            parts[n_parts, 2] = fy / 6.0
            parts[n_parts, 3] = s_x
            parts[n_parts, 4] = s_y
            parts[n_parts, 5] = mom
            part_index[n_parts, 0] = p
            part_index[n_parts, 1] = q
            part_index[n_parts, 2] = n_parts  # union-find parent
            part_index[n_parts, 3] = -1  # region label of a root
            n_parts += 1
    if n_parts == 0:
        return 0
    parent = part_index[:n_parts, 2]
    if n_parts > 1:
        for a in range(n_parts):
            for b in range(a + 1, n_parts):
                ra, rb = _find(parent, a), _find(parent, b)
                if ra == rb:
                    continue
                if parts_touch(
                    vx, vy, piece_start, edge_neighbor, part_index[a, 0], part_index[a, 1],
                    part_index[b, 0], part_index[b, 1],
                ):  # fmt: skip
                    parent[max(ra, rb)] = min(ra, rb)
    n_regions = 0
    for a in range(n_parts):  # parts come in increasing code: a region's first part labels it
        root = _find(parent, a)
        r = part_index[root, 3]
        if r < 0:
            r = n_regions
            part_index[root, 3] = r
            regions[r, :6] = 0.0
            regions[r, 6] = (part_index[a, 0] - pieces_i0) * code_stride + (
                part_index[a, 1] - pieces_j0
            )
            n_regions += 1
        for col in range(6):
            regions[r, col] += parts[a, col]
    for r in range(n_regions):
        regions[r, 1] += regions[r, 0] * cjx
        regions[r, 2] += regions[r, 0] * cjy
    return n_regions
