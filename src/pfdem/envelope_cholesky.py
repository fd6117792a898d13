"""Envelope (profile) Cholesky factorisation of a sparse symmetric positive-definite matrix.

For ``A = L Lᵀ`` with the rows and columns in reverse Cuthill-McKee order, the fill of ``L``
stays inside the envelope of ``A``: row ``i`` of ``L`` is non-zero only in columns
``f_i .. i``, ``f_i`` being the first column of row ``i`` of ``A``. ``L`` is stored row by row
(each row's envelope contiguous), factorised by the row (bordering) algorithm

    L_ij = (A_ij - Σ_{k = max(f_i, f_j)}^{j-1} L_ik L_jk) / L_jj,   L_ii = √(A_ii - Σ_k L_ik²),

and solved by one forward (``L y = b``) and one backward (``Lᵀ x = y``) sweep. The work is
``Σ_i (i - f_i)²/2`` multiply-adds to factorise and ``2 Σ_i (i - f_i)`` per solve, so this is
the right factorisation where the envelope is narrow: on the indentation test's system (the
film band and the well, 5 395 unknowns, RCM envelope ≤ 31) it factorises in ~1 ms and solves
in ~0.1 ms, where SuperLU took 40-70 ms and 1-3 ms on this machine (docs/performance.md).
It is a direct solve: the residual is round-off, like LU's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import reverse_cuthill_mckee


class NotPositiveDefiniteError(ArithmeticError):
    """A pivot of the Cholesky factorisation was not positive."""


@numba.njit(cache=True)
def _factor(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    data: NDArray[np.float64],
    first: NDArray[np.int64],
    start: NDArray[np.int64],
) -> tuple[NDArray[np.float64], int]:
    """Envelope Cholesky of the permuted CSR matrix; returns (values, failed pivot or -1)."""
    n = first.size
    values = np.zeros(start[n])
    for i in range(n):
        base = start[i] - first[i]
        for p in range(indptr[i], indptr[i + 1]):
            j = indices[p]
            if j <= i:
                values[base + j] += data[p]
    for i in range(n):
        fi = first[i]
        base_i = start[i] - fi
        for j in range(fi, i):
            fj = first[j]
            base_j = start[j] - fj
            s = values[base_i + j]
            for k in range(max(fi, fj), j):
                s -= values[base_i + k] * values[base_j + k]
            values[base_i + j] = s / values[base_j + j]
        s = values[base_i + i]
        for k in range(fi, i):
            s -= values[base_i + k] * values[base_i + k]
        if not s > 0.0:
            return values, i
        values[base_i + i] = math.sqrt(s)
    return values, -1


@numba.njit(cache=True)
def _solve(
    values: NDArray[np.float64],
    first: NDArray[np.int64],
    start: NDArray[np.int64],
    order: NDArray[np.int64],
    rhs: NDArray[np.float64],
) -> NDArray[np.float64]:
    """x with L Lᵀ x[order] = rhs[order] (forward then backward sweep)."""
    n = first.size
    y = np.empty(n)
    for i in range(n):
        y[i] = rhs[order[i]]
    for i in range(n):
        fi = first[i]
        base = start[i] - fi
        s = y[i]
        for k in range(fi, i):
            s -= values[base + k] * y[k]
        y[i] = s / values[base + i]
    for i in range(n - 1, -1, -1):
        fi = first[i]
        base = start[i] - fi
        xi = y[i] / values[base + i]
        y[i] = xi
        for k in range(fi, i):
            y[k] -= values[base + k] * xi
    out = np.empty(n)
    for i in range(n):
        out[order[i]] = y[i]
    return out


@numba.njit(cache=True)
def _implicit_step(
    values: NDArray[np.float64],
    first: NDArray[np.int64],
    start: NDArray[np.int64],
    order: NDArray[np.int64],
    u: NDArray[np.float64],
    increment: NDArray[np.float64],
    index: NDArray[np.int64],
    volumes: NDArray[np.float64],
) -> tuple[NDArray[np.float64], bool]:
    """``u + Δs`` everywhere, then on the cells ``index`` the solution of
    ``A x = V (u + Δs)``; returns it and whether the solution is finite."""
    updated = u + increment
    rhs = np.empty(index.size)
    for k in range(index.size):
        rhs[k] = volumes[k] * updated[index[k]]
    solution = _solve(values, first, start, order, rhs)
    finite = True
    for k in range(index.size):
        x = solution[k]
        finite = finite and math.isfinite(x)
        updated[index[k]] = x
    return updated, finite


class Envelope(NamedTuple):
    """A symmetric matrix in reverse Cuthill-McKee order (:func:`envelope_of`)."""

    order: NDArray[np.int64]
    """Original index of each row of ``permuted``."""
    permuted: sp.csr_matrix
    """The matrix in that order."""
    gather: NDArray[np.int64]
    """``permuted.data = source.data[gather]`` for the CSR source (any matrix with its
    stored pattern: what a refactorisation reorders)."""


def envelope_of(matrix: sp.csr_matrix, order: NDArray[np.int64] | None = None) -> Envelope:
    """Reverse Cuthill-McKee order of a symmetric ``matrix`` (or the given ``order``) and the
    matrix in that order (its entries moved, not recomputed)."""
    csr = sp.csr_matrix(matrix)
    if order is None:
        order = np.asarray(reverse_cuthill_mckee(csr, symmetric_mode=True), dtype=np.int64)
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    indptr, indices, gather = _permuted_pattern(csr.indptr, csr.indices, order, position)
    permuted = sp.csr_matrix((csr.data[gather], indices, indptr), shape=csr.shape)
    return Envelope(order, permuted, gather)


@numba.njit(cache=True)
def _permuted_pattern(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    order: NDArray[np.int64],
    position: NDArray[np.int64],
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """CSR pattern of ``P A Pᵀ`` (row ``i`` is row ``order[i]`` of ``A``, columns renumbered by
    ``position`` and sorted) and the source position of each of its entries."""
    n = order.size
    new_indptr = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        new_indptr[i + 1] = new_indptr[i] + indptr[order[i] + 1] - indptr[order[i]]
    new_indices = np.empty(new_indptr[n], dtype=np.int64)
    gather = np.empty(new_indptr[n], dtype=np.int64)
    for i in range(n):
        start = new_indptr[i]
        k = start
        for p in range(indptr[order[i]], indptr[order[i] + 1]):
            column, source = position[indices[p]], p
            m = k  # insertion sort: rows hold a handful of entries
            while m > start and new_indices[m - 1] > column:
                new_indices[m] = new_indices[m - 1]
                gather[m] = gather[m - 1]
                m -= 1
            new_indices[m] = column
            gather[m] = source
            k += 1
    return new_indptr, new_indices, gather


def envelope_work(permuted: sp.csr_matrix) -> tuple[NDArray[np.int64], int]:
    """First column of each row of the (permuted) lower triangle, and Σ_i (i - f_i)²."""
    n = permuted.shape[0]
    rows = np.repeat(np.arange(n), np.diff(permuted.indptr))
    first = np.arange(n, dtype=np.int64)
    np.minimum.at(first, rows, permuted.indices.astype(np.int64))
    width = np.arange(n) - first
    return first, int(np.sum(width.astype(np.float64) ** 2))


class EnvelopeCholesky:
    """``A = L Lᵀ`` in RCM order, for a sparse symmetric positive-definite ``A``.

    Parameters
    ----------
    matrix : the matrix (CSR or any sparse format), symmetric positive definite; only its
        lower triangle (in RCM order) is read
    ordered : :func:`envelope_of` of ``matrix``, when already computed

    Raises
    ------
    NotPositiveDefiniteError : a pivot was not positive (``A`` is not SPD)
    """

    def __init__(
        self,
        matrix: sp.spmatrix,
        ordered: Envelope | None = None,
    ) -> None:
        order, permuted, gather = envelope_of(matrix) if ordered is None else ordered
        first, _ = envelope_work(permuted)
        n = first.size
        start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.arange(n) - first + 1, out=start[1:])
        self.shape = (n, n)
        self.order = order
        self._permuted = permuted
        self._first = first
        self._start = start
        self._values = self._factorised(permuted.data.astype(np.float64))
        source = sp.csr_matrix(matrix)
        self._source_pattern = (source.indptr, source.indices)
        self._gather = gather

    def _factorised(self, data: NDArray[np.float64]) -> NDArray[np.float64]:
        """The envelope of ``L`` for the permuted pattern with entries ``data``."""
        permuted = self._permuted
        values, failed = _factor(permuted.indptr, permuted.indices, data, self._first, self._start)
        if failed >= 0:
            raise NotPositiveDefiniteError(
                f"envelope Cholesky: pivot {failed} of {self.shape[0]} is not positive "
                "(matrix not SPD)"
            )
        return values

    def refactorised(self, matrix: sp.spmatrix) -> EnvelopeCholesky | None:
        """The factorisation of ``matrix``, reusing this factor's order and envelope (only the
        numeric phase, ``Σ_i (i - f_i)²/2`` multiply-adds: no RCM ordering, no permuted
        copy), or ``None`` when ``matrix`` (CSR) does not store exactly the entries of the
        matrix this factor was built from."""
        indptr, indices = self._source_pattern
        if not (
            isinstance(matrix, sp.csr_matrix | sp.csr_array)
            and np.array_equal(matrix.indptr, indptr)
            and np.array_equal(matrix.indices, indices)
        ):
            return None
        other = object.__new__(EnvelopeCholesky)
        other.__dict__.update(self.__dict__)
        other._values = other._factorised(np.asarray(matrix.data, dtype=np.float64)[self._gather])
        return other

    @property
    def nnz(self) -> int:
        """Stored entries of ``L`` (its envelope)."""
        return int(self._values.size)

    def implicit_step(
        self,
        u: NDArray[np.float64],
        increment: NDArray[np.float64],
        index: NDArray[np.int64],
        volumes: NDArray[np.float64],
    ) -> tuple[NDArray[np.float64], bool]:
        """One compiled pass of a backward-Euler step restricted to the cells ``index``:
        ``u¹ = u + Δs`` outside them, ``A u¹[index] = V (u + Δs)[index]`` on them (``A`` this
        matrix, ``V`` = ``volumes`` of those cells); returns ``u¹`` (flat) and whether it is
        finite."""
        return _implicit_step(
            self._values, self._first, self._start, self.order, u, increment, index, volumes
        )

    def solve(self, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``A⁻¹ rhs`` (one right-hand side)."""
        b = np.ascontiguousarray(rhs, dtype=np.float64)
        if b.shape != (self.shape[0],):
            raise ValueError(f"rhs shape {b.shape} != ({self.shape[0]},)")
        return _solve(self._values, self._first, self._start, self.order, b)
