"""The order and envelope of an envelope Cholesky factorisation (:mod:`pfdem.envelope_cholesky`).

In reverse Cuthill-McKee order (SciPy's ``reverse_cuthill_mckee``) row ``i`` of the factor
``L`` of a symmetric matrix ``A`` is non-zero only in the columns ``f_i .. i``, ``f_i`` the first
column of row ``i`` of ``A`` in that order; the factorisation costs ``Σ_i (i - f_i)²/2``
multiply-adds. :func:`rcm_envelope` gives the order, every ``f_i`` and that work, read from the
unpermuted matrix, which decides between the envelope factor and SuperLU
(:class:`pfdem.diffusion.DirectLUSolver`).
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.sparse.csgraph import reverse_cuthill_mckee


@numba.njit(cache=True)
def first_columns(
    indptr: NDArray[np.int32], indices: NDArray[np.int32], position: NDArray[np.int64]
) -> NDArray[np.int64]:
    """First column of each row of the matrix permuted by ``position`` (row ``r`` is row
    ``position[r]``, likewise the columns), read from the unpermuted CSR arrays."""
    n = position.size
    first = np.arange(n)
    for row in range(n):
        i = position[row]
        for p in range(indptr[row], indptr[row + 1]):
            j = position[indices[p]]
            if j < first[i]:
                first[i] = j
    return first


def rcm_envelope(
    matrix: sp.spmatrix,
) -> tuple[NDArray[np.int64], NDArray[np.int64], int]:
    """Reverse Cuthill-McKee order of a symmetric ``matrix``, the first column of each row in
    that order and Σ_i (i - f_i)², read from the unpermuted matrix (0.2 ms on Table 2's
    system, against 0.9 ms to build the permuted matrix and read it)."""
    csr = matrix if isinstance(matrix, sp.csr_matrix) else sp.csr_matrix(matrix)
    order = np.asarray(reverse_cuthill_mckee(csr, symmetric_mode=True), dtype=np.int64)
    first = first_columns(csr.indptr, csr.indices, inverse_order(order))
    return order, first, envelope_work(first)


def inverse_order(order: NDArray[np.int64]) -> NDArray[np.int64]:
    """``position`` with ``position[order[k]] = k``."""
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    return position


def envelope_work(first: NDArray[np.int64]) -> int:
    """Σ_i (i - f_i)², the envelope's factorisation work (twice the multiply-adds)."""
    width = np.arange(first.size) - first
    return int(np.sum(width.astype(np.float64) ** 2))
