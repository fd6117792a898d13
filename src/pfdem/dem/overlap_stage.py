"""The overlap-geometry stage of a DEM step: regions of every candidate pair, in parallel.

For each candidate pair (i, j) the stage finds the overlap regions (:mod:`pfdem.dem.regions`)
and returns one row per region: the body pair, a contact key and the region's geometry. Pass 1
(threads above :data:`PARALLEL_THRESHOLD` pairs, as many as
:func:`pfdem.thread_policy.parallel_threads` allows) keeps the single region of each pair, which is
all a pair of convex bodies can have; pass 2 recomputes, serially, only the pairs with several
regions and assembles the rows in key order.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numpy.typing import NDArray

from pfdem.dem.clip import clip_convex
from pfdem.dem.regions import pair_regions, part_sums, region_scratch
from pfdem.thread_policy import kernel_threads

__all__ = ["PARALLEL_THRESHOLD", "pair_overlaps"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: candidate-pair count above which pass 1 runs in parallel threads (below it the thread
#: start-up costs more than it saves)
PARALLEL_THRESHOLD = 256


@nb.njit(cache=True, inline="always")
def _regions_of_pair(
    c: int,
    pairs: IntArray,
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    body_piece_start: IntArray,
    code_stride: int,
    position: FloatArray,
    scratch: tuple[FloatArray, NDArray[np.int8], FloatArray, IntArray, FloatArray],
) -> int:
    i, j = pairs[c, 0], pairs[c, 1]
    buffers, owners, parts, part_index, regions = scratch
    p, q = body_piece_start[i], body_piece_start[j]
    if body_piece_start[i + 1] == p + 1 and body_piece_start[j + 1] == q + 1:
        # two convex bodies: one clip, at most one region (code 0)
        dx = piece_cx[q] - piece_cx[p]
        dy = piece_cy[q] - piece_cy[p]
        rr = piece_r[p] + piece_r[q]
        if dx * dx + dy * dy >= rr * rr:
            return 0
        a0, a1, b0, b1 = piece_start[p], piece_start[p + 1], piece_start[q], piece_start[q + 1]
        n = clip_convex(
            vx[a0:a1], vy[a0:a1], vx[b0:b1], vy[b0:b1],
            buffers[0], buffers[1], owners[0], buffers[2], buffers[3], owners[1],
        )  # fmt: skip
        if n <= 0:
            return n
        cjx, cjy = position[j, 0], position[j, 1]
        area, fx, fy, s_x, s_y, mom = part_sums(buffers[0], buffers[1], owners[0], n, cjx, cjy)
        if not area > 0.0:
            return 0
        regions[0, 0] = area
        regions[0, 1] = fx / 6.0 + area * cjx
        regions[0, 2] = fy / 6.0 + area * cjy
        regions[0, 3] = s_x
        regions[0, 4] = s_y
        regions[0, 5] = mom
        regions[0, 6] = 0.0
        return 1
    return pair_regions(
        vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
        body_piece_start[i], body_piece_start[i + 1], body_piece_start[j],
        body_piece_start[j + 1], code_stride, position[j, 0], position[j, 1],
        buffers, owners, parts, part_index, regions,
    )  # fmt: skip


@nb.njit(cache=True, parallel=True)
def _first_pass(
    pairs: IntArray,
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    body_piece_start: IntArray,
    code_stride: int,
    position: FloatArray,
    capacity: int,
    n_chunks: int,
) -> tuple[IntArray, FloatArray]:
    k = pairs.shape[0]
    count = np.zeros(k, dtype=np.int64)
    first = np.zeros((k, 7))
    for chunk in nb.prange(n_chunks):
        scratch = region_scratch(code_stride, capacity)
        for c in range(chunk * k // n_chunks, (chunk + 1) * k // n_chunks):
            n = _regions_of_pair(
                c, pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
                body_piece_start, code_stride, position, scratch,
            )  # fmt: skip
            count[c] = n
            if n >= 1:
                first[c, :] = scratch[4][0]
    return count, first


@nb.njit(cache=True)
def _first_pass_serial(
    pairs: IntArray,
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    body_piece_start: IntArray,
    code_stride: int,
    position: FloatArray,
    capacity: int,
) -> tuple[IntArray, FloatArray]:
    k = pairs.shape[0]
    count = np.zeros(k, dtype=np.int64)
    first = np.zeros((k, 7))
    scratch = region_scratch(code_stride, capacity)
    for c in range(k):
        n = _regions_of_pair(
            c, pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
            body_piece_start, code_stride, position, scratch,
        )  # fmt: skip
        count[c] = n
        if n >= 1:
            first[c, :] = scratch[4][0]
    return count, first


@nb.njit(cache=True)
def _assemble(
    pairs: IntArray,
    count: IntArray,
    first: FloatArray,
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    body_piece_start: IntArray,
    code_stride: int,
    position: FloatArray,
    capacity: int,
) -> tuple[IntArray, IntArray, FloatArray]:
    n_bodies = position.shape[0]
    stride2 = code_stride * code_stride
    total = 0
    for c in range(pairs.shape[0]):
        total += count[c]
    ij = np.empty((total, 2), dtype=np.int64)
    keys = np.empty(total, dtype=np.int64)
    geometry = np.empty((total, 6))
    scratch = region_scratch(code_stride, capacity)
    row = 0
    for c in range(pairs.shape[0]):
        n = count[c]
        if n == 0:
            continue
        i, j = pairs[c, 0], pairs[c, 1]
        base = (i * n_bodies + j) * stride2
        if n == 1:
            ij[row, 0] = i
            ij[row, 1] = j
            keys[row] = base + np.int64(first[c, 6])
            geometry[row, :] = first[c, :6]
            row += 1
            continue
        _regions_of_pair(
            c, pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
            body_piece_start, code_stride, position, scratch,
        )  # fmt: skip
        regions = scratch[4]
        for r in range(n):
            ij[row, 0] = i
            ij[row, 1] = j
            keys[row] = base + np.int64(regions[r, 6])
            geometry[row, :] = regions[r, :6]
            row += 1
    return ij, keys, geometry


def pair_overlaps(
    pairs: IntArray,
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    body_piece_start: IntArray,
    code_stride: int,
    position: FloatArray,
    capacity: int,
) -> tuple[IntArray, IntArray, FloatArray]:
    """Overlap-geometry stage: one row per overlap region of the candidate pairs.

    Parameters
    ----------
    pairs : ndarray, shape (k, 2)
        Candidate pairs (i, j), sorted by i n + j.
    vx, vy, piece_start, piece_cx, piece_cy, piece_r : ndarray
        World-frame convex pieces of all bodies (:func:`pfdem.dem.pieces.pack_pieces`).
    edge_neighbor : ndarray, shape (n_vertices_total,)
        :func:`pfdem.dem.pieces.piece_edge_neighbors`.
    body_piece_start : ndarray, shape (n + 1,)
        Pieces of body b are ``body_piece_start[b]:[b+1]``.
    code_stride : int
        Largest piece count of a body (m of the region code, :mod:`pfdem.dem.regions`).
    position : ndarray, shape (n, 2)
        Body centroids (m), the pivots of M.
    capacity : int
        Clip buffer length, >= 4 x the largest piece + 8.

    Returns
    -------
    ij : ndarray, shape (m, 2)
        Body pair of each region.
    keys : ndarray, shape (m,)
        Sorted contact keys (i n + j) m² + region code.
    geometry : ndarray, shape (m, 6)
        [A, ∫x dA, ∫y dA, S_x, S_y, M] of each region (m², m³, m³, m, m, m²).
    """
    with kernel_threads(pairs.shape[0], PARALLEL_THRESHOLD + 1) as threads:
        n_chunks = min(pairs.shape[0], 4 * threads)
        return _stage(
            pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
            body_piece_start, int(code_stride), position, int(capacity), n_chunks,
            threads > 1,
        )  # fmt: skip


@nb.njit(cache=True)
def _stage(
    pairs: IntArray,
    vx: FloatArray,
    vy: FloatArray,
    piece_start: IntArray,
    piece_cx: FloatArray,
    piece_cy: FloatArray,
    piece_r: FloatArray,
    edge_neighbor: IntArray,
    body_piece_start: IntArray,
    code_stride: int,
    position: FloatArray,
    capacity: int,
    n_chunks: int,
    parallel: bool,
) -> tuple[IntArray, IntArray, FloatArray]:
    if parallel:
        count, first = _first_pass(
            pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
            body_piece_start, code_stride, position, capacity, n_chunks,
        )  # fmt: skip
    else:
        count, first = _first_pass_serial(
            pairs, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
            body_piece_start, code_stride, position, capacity,
        )  # fmt: skip
    for c in range(count.shape[0]):
        if count[c] < 0:
            raise RuntimeError("overlap clipping overflowed its work buffers")
    return _assemble(
        pairs, count, first, vx, vy, piece_start, piece_cx, piece_cy, piece_r, edge_neighbor,
        body_piece_start, code_stride, position, capacity,
    )  # fmt: skip
