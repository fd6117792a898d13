"""Convex pieces of the bodies in flat arrays, and which piece borders which.

A non-convex body is tiled by convex pieces (:func:`pfdem.dem.polygon.convex_decomposition`); the
kernels see all pieces of all bodies as flat vertex arrays. Two pieces of one body that share an
internal diagonal are *neighbours*: the overlap parts they cut out of another body belong to one
overlap region when that diagonal crosses the other body (:mod:`pfdem.dem.regions`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["pack_pieces", "piece_edge_neighbors"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def pack_pieces(
    pieces: list[FloatArray],
) -> tuple[FloatArray, FloatArray, IntArray, FloatArray, FloatArray, FloatArray]:
    """Flatten convex pieces to (vx, vy, piece_start, cx, cy, r) arrays for the kernels.

    Piece p has the vertices ``piece_start[p]:piece_start[p + 1]`` (m) and the bounding circle
    of centre (cx, cy) and radius r (m).
    """
    sizes = np.array([len(p) for p in pieces], dtype=np.int64)
    start = np.zeros(len(pieces) + 1, dtype=np.int64)
    start[1:] = np.cumsum(sizes)
    allv = np.concatenate(pieces, axis=0)
    centers = np.array([p.mean(axis=0) for p in pieces])
    radii = np.array(
        [np.sqrt(((p - c) ** 2).sum(axis=1)).max() for p, c in zip(pieces, centers, strict=True)]
    )
    return (
        np.ascontiguousarray(allv[:, 0]),
        np.ascontiguousarray(allv[:, 1]),
        start,
        centers[:, 0].copy(),
        centers[:, 1].copy(),
        radii * (1.0 + 1e-12) + 1e-300,
    )


def piece_edge_neighbors(pieces: list[FloatArray], piece_body: IntArray) -> IntArray:
    """For every piece edge, the piece of the same body across it (-1 on the body's boundary).

    Parameters
    ----------
    pieces : list of ndarray, each shape (k, 2)
        Convex CCW pieces; the pieces of one body share the exact coordinates of their common
        vertices (they are cut from one vertex array).
    piece_body : ndarray, shape (n_pieces,)
        Body of each piece.

    Returns
    -------
    ndarray, shape (n_vertices_total,)
        Entry ``piece_start[p] + k`` belongs to the edge from vertex k to vertex k + 1 of piece p.
    """
    owner: dict[tuple[int, float, float, float, float], int] = {}
    for p, piece in enumerate(pieces):
        for k in range(len(piece)):
            a, b = piece[k], piece[(k + 1) % len(piece)]
            owner[(int(piece_body[p]), float(a[0]), float(a[1]), float(b[0]), float(b[1]))] = p
    out = []
    for p, piece in enumerate(pieces):
        for k in range(len(piece)):
            a, b = piece[k], piece[(k + 1) % len(piece)]
            key = (int(piece_body[p]), float(b[0]), float(b[1]), float(a[0]), float(a[1]))
            out.append(owner.get(key, -1))
    return np.asarray(out, dtype=np.int64)
