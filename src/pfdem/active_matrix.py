"""The diffusion matrix on its diffusive cells, assembled in one compiled pass (numerics only).

``K`` (:func:`pfdem.operators.diffusion_matrix`) has ``(K u)_i = Σ_f T_f (u_nb - u_i)`` with
``T_f = A_f D_f / h`` [length³/time in internal units per unit of ``u``], ``A_f`` the face
area (:meth:`pfdem.grid.Grid.face_areas`), ``h`` the spacing and ``D_f`` the face mean of the
two cells' diffusivities (harmonic ``2ab/(a+b)``, zero when either is zero, or arithmetic
``(a+b)/2``). A face with ``T_f = 0`` stores nothing, so a cell none of whose faces conducts
has an empty row and column: the implicit solute step solves only for the others, the
*diffusive* cells (those with a non-zero diagonal, :class:`pfdem.diffusion.DiffusionSolver`).

:func:`active_diffusion_matrix` builds that restricted matrix directly, rows and columns of
the diffusive cells in grid (C) order, columns sorted in each row, without the full-grid
matrix and the submatrix extraction (issue 11: 0.05 ms against 1.7 ms for the main job's
5 395 of 11 395 cells, docs/performance.md). Each entry takes the arithmetic of
``diffusion_matrix`` to the bit: the same face mean and ``(A_f D_f)/h`` per face, and the
diagonal ``K_ii = -Σ_f T_f`` summed in the order SciPy sums the duplicate COO entries of
``diffusion_matrix`` (its faces by axis, on each axis the face towards ``+`` then ``-``;
SciPy's row sort keeps that order, being an insertion sort on rows of at most 16 entries).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pfdem.grid import Grid
from pfdem.operators import checked_diffusivity

_U = numba.uint64


@dataclass(frozen=True)
class ActiveMatrix:
    """``K`` restricted to the diffusive cells.

    Attributes
    ----------
    matrix : the restricted ``K`` (CSR, ``(m, m)``, sorted columns, every diagonal stored)
    index : flat grid index of each of the ``m`` diffusive cells, ascending
    diagonal : position of each row's diagonal entry in ``matrix.data``
    """

    matrix: sp.csr_matrix
    index: NDArray[np.intp]
    diagonal: NDArray[np.intp]


@numba.njit(cache=True)
def _transmissibilities(
    diffusivity: NDArray[np.float64],
    areas: NDArray[np.float64],
    strides: NDArray[np.int64],
    sizes: NDArray[np.int64],
    spacing: float,
    harmonic: bool,
) -> NDArray[np.float64]:
    """``T`` of every face, ``(ndim, strides[0] + cells)``: ``T[a, strides[0] + c]`` is the
    face between flat cells ``c`` and ``c + strides[a]`` (0 where there is none, so also
    at ``c`` the last cell along ``a``), hence ``T[a, strides[0] + c - strides[a]]`` the face
    below ``c`` for every cell (the leading ``strides[0]`` zeros stand for the faces below
    the first layer)."""
    ndim = strides.size
    cells = diffusivity.size
    offset = _U(strides[0])
    out = np.zeros((ndim, strides[0] + cells))
    for a in range(ndim):
        area = areas[a]
        face_t = out[a]
        stride = _U(strides[a])
        n = _U(sizes[a])
        for outer in range(_U(cells) // (n * stride)):
            # the cells of this block that have a face towards + (unsigned: no wrap-around)
            begin = outer * n * stride
            for c in range(begin, begin + (n - _U(1)) * stride):
                lo = diffusivity[c]
                hi = diffusivity[c + stride]
                if harmonic:
                    if lo == 0.0 or hi == 0.0:
                        continue  # 2ab/(a+b) = 0: no face (and no division)
                    face = 2.0 * lo * hi / (lo + hi)
                else:
                    face = 0.5 * (lo + hi)
                face_t[offset + c] = area[c] * face / spacing
    return out


@numba.njit(cache=True)
def _assemble(
    t: NDArray[np.float64],
    strides: NDArray[np.int64],
    index_type: NDArray[np.int32],
) -> tuple[
    NDArray[np.int64], NDArray[np.int32], NDArray[np.int32], NDArray[np.float64], NDArray[np.int64]
]:
    """Restricted CSR arrays from the face transmissibilities ``t`` of
    :func:`_transmissibilities`; ``index_type`` only gives the dtype of ``indptr`` and
    ``indices``. Returns ``(index, indptr, indices, data, diagonal)``."""
    ndim = strides.size
    offset = _U(strides[0])
    cells = _U(t.shape[1]) - offset
    flat = t.ravel()
    width = _U(t.shape[1])
    # up[a] + c: the face of c towards +a; down[a] + c: towards -a (unsigned: no wrap-around)
    up = np.empty(ndim, dtype=np.uint64)
    down = np.empty(ndim, dtype=np.uint64)
    for a in range(ndim):
        up[a] = _U(a) * width + offset
        down[a] = _U(a) * width + offset - _U(strides[a])
    new = np.empty(cells, dtype=np.int64)
    count = 0
    nnz = 0
    for c in range(cells):
        degree = 0
        for a in range(ndim):
            degree += (flat[up[a] + c] > 0.0) + (flat[down[a] + c] > 0.0)
        new[c] = count if degree else -1
        count += degree > 0
        nnz += degree + (degree > 0)
    index = np.empty(count, dtype=np.int64)
    indptr = np.empty(count + 1, dtype=index_type.dtype)
    indices = np.empty(nnz, dtype=index_type.dtype)
    data = np.empty(nnz)
    diagonal = np.empty(count, dtype=np.int64)
    p = 0
    indptr[0] = 0
    for c in range(cells):
        row = new[c]
        if row < 0:
            continue
        index[row] = c
        # columns ascending: c - strides[0] < ... < c - strides[-1] < c < c + strides[-1] ...
        # -Σ_f T_f in diffusion_matrix's order: per axis the + face, then the - face (a face
        # that does not conduct subtracts 0, which changes no sum)
        s = 0.0
        for a in range(ndim):
            s -= flat[up[a] + c]
            below = flat[down[a] + c]
            s -= below
            if below > 0.0:
                indices[p] = new[c - _U(strides[a])]
                data[p] = below
                p += 1
        diagonal[row] = p
        indices[p] = row
        data[p] = s
        p += 1
        for a in range(ndim - 1, -1, -1):
            above = flat[up[a] + c]
            if above > 0.0:
                indices[p] = new[c + _U(strides[a])]
                data[p] = above
                p += 1
        indptr[row + 1] = p
    return index, indptr, indices, data, diagonal


@numba.njit(cache=True)
def _restricted(
    diffusivity: NDArray[np.float64],
    areas: NDArray[np.float64],
    strides: NDArray[np.int64],
    sizes: NDArray[np.int64],
    spacing: float,
    harmonic: bool,
    index_type: NDArray[np.int32],
) -> tuple[
    NDArray[np.int64], NDArray[np.int32], NDArray[np.int32], NDArray[np.float64], NDArray[np.int64]
]:
    """:func:`_transmissibilities` then :func:`_assemble` in one compiled call (one cache
    load in a fresh process instead of two: 7.4 against 3.9 + 5.8 ms, docs/performance.md)."""
    t = _transmissibilities(diffusivity, areas, strides, sizes, spacing, harmonic)
    return _assemble(t, strides, index_type)


@dataclass(frozen=True)
class FaceGeometry:
    """A grid's face areas laid out per cell for :func:`active_diffusion_matrix`: ``areas[a,
    c]`` is the area of the face between flat cells ``c`` and ``c + strides[a]``."""

    areas: NDArray[np.float64]
    strides: NDArray[np.int64]
    sizes: NDArray[np.int64]
    spacing: float

    @classmethod
    def of(cls, grid: Grid) -> FaceGeometry:
        areas = np.zeros((grid.ndim, *grid.shape))
        for axis in range(grid.ndim):
            inner: list[int | slice] = [slice(None)] * grid.ndim
            inner[axis] = slice(0, grid.shape[axis] - 1)
            areas[(axis, *inner)] = grid.face_areas(axis)
        strides = np.ones(grid.ndim, dtype=np.int64)
        for axis in range(grid.ndim - 2, -1, -1):
            strides[axis] = strides[axis + 1] * grid.shape[axis + 1]
        return cls(
            areas.reshape(grid.ndim, grid.size),
            strides,
            np.asarray(grid.shape, dtype=np.int64),
            float(grid.spacing),
        )


def active_diffusion_matrix(
    grid: Grid,
    diffusivity: NDArray[np.float64],
    face_mean: str = "harmonic",
    geometry: FaceGeometry | None = None,
) -> ActiveMatrix:
    """``K`` of :func:`pfdem.operators.diffusion_matrix` restricted to its diffusive cells
    (non-zero diagonal), the same entries to the bit (module doc).

    ``diffusivity`` has the grid's shape, finite and >= 0 (internal units); ``face_mean`` is
    ``"harmonic"`` or ``"arithmetic"``; ``geometry`` is :meth:`FaceGeometry.of` the grid,
    when kept by the caller.
    """
    values = checked_diffusivity(grid, diffusivity, face_mean)
    faces = FaceGeometry.of(grid) if geometry is None else geometry
    index_type = np.zeros(0, dtype=np.int32 if 7 * grid.size < 2**31 - 1 else np.int64)
    index, indptr, indices, data, diagonal = _restricted(
        np.ascontiguousarray(values, dtype=np.float64).ravel(),
        faces.areas,
        faces.strides,
        faces.sizes,
        faces.spacing,
        face_mean == "harmonic",
        index_type,
    )
    m = index.size
    matrix = sp.csr_matrix((data, indices, indptr), shape=(m, m))
    matrix.has_canonical_format = True
    return ActiveMatrix(matrix, index, diagonal)
