"""Envelope (profile) Cholesky factorisation of a sparse symmetric positive-definite matrix.

For ``A = L Lᵀ`` with the rows and columns in reverse Cuthill-McKee order, the fill of ``L``
stays inside the envelope of ``A``: row ``i`` of ``L`` is non-zero only in columns
``f_i .. i``, ``f_i`` being the first column of row ``i`` of ``A``. ``L`` is stored row by row
(each row's envelope contiguous), factorised by the row (bordering) algorithm

    L_ij = (A_ij - Σ_{k = max(f_i, f_j)}^{j-1} L_ik L_jk) / L_jj,   L_ii = √(A_ii - Σ_k L_ik²),

(four rows side by side, :func:`_factor`: the same terms in the same order, twice as fast)
and solved by one forward (``L y = b``) and one backward (``Lᵀ x = y``) sweep, four rows at a
time (:func:`_blocks`, :func:`_solve`: the row-by-row arithmetic in the same order, twice as
fast: 88 against 184 µs on Table 2's system of 3 845 unknowns). The work is
``Σ_i (i - f_i)²/2`` multiply-adds to factorise and ``2 Σ_i (i - f_i)`` per solve, so this is
the right factorisation where the envelope is narrow: on the indentation test's system (the
film band and the well, 5 395 unknowns, RCM envelope ≤ 31) it factorises in ~1 ms and solves
in ~0.1 ms, where SuperLU took 40-70 ms and 1-3 ms on this machine (docs/performance.md).
It is a direct solve: the residual is round-off, like LU's.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from pfdem.envelope_order import inverse_order, rcm_envelope


class NotPositiveDefiniteError(ArithmeticError):
    """A pivot of the Cholesky factorisation was not positive."""


_U = numba.uint64


@numba.njit(cache=True)
def _row_entry(
    values: NDArray[np.float64], first: NDArray[np.int64], start: NDArray[np.int64], i: int, j: int
) -> float:
    """``L_ij = (A_ij - Σ_{k = max(f_i, f_j)}^{j-1} L_ik L_jk) / L_jj`` (``j < i``), from
    ``values`` holding ``A_ij`` and the rows of ``L`` computed so far."""
    base_i = _U(start[i] - first[i])
    base_j = _U(start[j] - first[j])
    uj = _U(j)
    s = values[base_i + uj]
    for k in range(_U(max(first[i], first[j])), uj):
        s -= values[base_i + k] * values[base_j + k]
    return s / values[base_j + uj]


@numba.njit(cache=True)
def _pivot(
    values: NDArray[np.float64], first: NDArray[np.int64], start: NDArray[np.int64], i: int
) -> float:
    """``A_ii - Σ_{k = f_i}^{i-1} L_ik²``, whose square root is ``L_ii``."""
    base_i = _U(start[i] - first[i])
    ui = _U(i)
    s = values[base_i + ui]
    for k in range(_U(first[i]), ui):
        s -= values[base_i + k] * values[base_i + k]
    return s


@numba.njit(cache=True)
def scattered_lower(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    data: NDArray[np.float64],
    position: NDArray[np.int64],
    first: NDArray[np.int64],
    start: NDArray[np.int64],
) -> NDArray[np.float64]:
    """The lower triangle of the CSR matrix, row and column ``r`` moved to ``position[r]``,
    in envelope storage (row ``i``'s columns ``first[i] .. i`` from ``start[i]``): the values
    the factorisation overwrites with ``L``."""
    values = np.zeros(start[first.size])
    for row in range(first.size):
        i = position[row]
        base = start[i] - first[i]
        for p in range(indptr[row], indptr[row + 1]):
            j = position[indices[p]]
            if j <= i:
                values[base + j] += data[p]
    return values


@numba.njit(cache=True)
def _factor(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    data: NDArray[np.float64],
    position: NDArray[np.int64],
    first: NDArray[np.int64],
    start: NDArray[np.int64],
) -> tuple[NDArray[np.float64], int]:
    """Envelope Cholesky of the CSR matrix with its row and column ``r`` moved to
    ``position[r]`` (no permuted copy is built); returns (values, failed pivot or -1).

    Rows are factorised four at a time (``i .. i+3``): their entries in each column
    ``j < i`` (:func:`_row_entry`'s sum, over the columns ``k < j`` the rows share) run side
    by side, then the block's own triangle and pivots row by row. Every entry keeps the
    terms of the row-by-row algorithm in their ascending order, so ``L`` is the same to the
    bit (``tests/unit/test_envelope_cholesky.py``); but where one row's entries wait on each
    other (``L_ij`` enters the sum of ``L_i,j+1``, through a division), four rows' chains
    overlap: 1.26 → 0.5 ms on the main job's system of 5 395 unknowns (docs/performance.md).
    """
    n = first.size
    values = scattered_lower(indptr, indices, data, position, first, start)
    blocked = n - n % 4
    for i in range(0, blocked, 4):
        f0, f1, f2, f3 = first[i], first[i + 1], first[i + 2], first[i + 3]
        r0 = _U(start[i] - f0)
        r1 = _U(start[i + 1] - f1)
        r2 = _U(start[i + 2] - f2)
        r3 = _U(start[i + 3] - f3)
        for j in range(min(min(f0, f1), min(f2, f3)), i):
            fj = first[j]
            if max(max(f0, f1), max(f2, f3)) > j:  # a row's envelope starts right of j
                for q in range(4):
                    if first[i + q] <= j:
                        base_q = start[i + q] - first[i + q]
                        values[base_q + j] = _row_entry(values, first, start, i + q, j)
                continue
            # unsigned indices: no negative-index wrap-around test per load
            uj = _U(j)
            bj = _U(start[j] - fj)
            b0, b1, b2, b3 = _U(max(f0, fj)), _U(max(f1, fj)), _U(max(f2, fj)), _U(max(f3, fj))
            shared = max(max(b0, b1), max(b2, b3))
            s0 = values[r0 + uj]
            s1 = values[r1 + uj]
            s2 = values[r2 + uj]
            s3 = values[r3 + uj]
            for k in range(b0, shared):
                s0 -= values[r0 + k] * values[bj + k]
            for k in range(b1, shared):
                s1 -= values[r1 + k] * values[bj + k]
            for k in range(b2, shared):
                s2 -= values[r2 + k] * values[bj + k]
            for k in range(b3, shared):
                s3 -= values[r3 + k] * values[bj + k]
            for k in range(shared, uj):
                y = values[bj + k]
                s0 -= values[r0 + k] * y
                s1 -= values[r1 + k] * y
                s2 -= values[r2 + k] * y
                s3 -= values[r3 + k] * y
            d = values[bj + uj]
            values[r0 + uj] = s0 / d
            values[r1 + uj] = s1 / d
            values[r2 + uj] = s2 / d
            values[r3 + uj] = s3 / d
        for q in range(4):
            row = i + q
            base = start[row] - first[row]
            for j in range(max(i, first[row]), row):
                values[base + j] = _row_entry(values, first, start, row, j)
            s = _pivot(values, first, start, row)
            if not s > 0.0:
                return values, row
            values[base + row] = math.sqrt(s)
    for row in range(blocked, n):
        base = start[row] - first[row]
        for j in range(first[row], row):
            values[base + j] = _row_entry(values, first, start, row, j)
        s = _pivot(values, first, start, row)
        if not s > 0.0:
            return values, row
        values[base + row] = math.sqrt(s)
    return values, -1


@numba.njit(cache=True)
def _blocks(
    values: NDArray[np.float64], first: NDArray[np.int64], start: NDArray[np.int64]
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """``L`` regrouped for the sweeps of :func:`_solve`, four rows at a time.

    Block ``b`` holds rows ``i = 4b .. 4b+3``. Its columns ``F_b .. i-1`` (``F_b`` the
    smallest first column of its rows) are stored column by column, the four rows' entries
    side by side (``joint[4 (bstart[b] + k - F_b) + r] = L[i+r, k]``, 0 outside a row's
    envelope); its own lower triangle and diagonal are ``tri[b]`` (6 + 4 entries, 0 outside
    the envelope). A missing last row (``n`` not a multiple of 4) has diagonal 1 and no
    entries. Returns ``(bfirst, bstart, joint, tri)``.
    """
    n = first.size
    nb = (n + 3) // 4
    bfirst = np.empty(nb, dtype=np.int64)
    bstart = np.zeros(nb + 1, dtype=np.int64)
    for b in range(nb):
        i = 4 * b
        f = i
        for r in range(min(4, n - i)):
            f = min(f, first[i + r])
        bfirst[b] = f
        bstart[b + 1] = bstart[b] + (i - f)
    joint = np.empty(4 * bstart[nb])  # every entry written below, in storage order
    tri = np.zeros((nb, 10))
    firsts = np.empty(4, dtype=np.int64)
    bases = np.empty(4, dtype=np.int64)
    for b in range(nb):
        i = 4 * b
        f = bfirst[b]
        p = _U(4 * bstart[b])
        for r in range(4):
            row = i + r
            firsts[r] = first[row] if row < n else i  # a missing row: no entries
            bases[r] = start[row] - first[row] if row < n else 0
        for k in range(f, i):
            for r in range(4):
                joint[p] = values[bases[r] + k] if k >= firsts[r] else 0.0
                p += _U(1)
        for r in range(4):
            row = i + r
            if row >= n:
                tri[b, 6 + r] = 1.0
                continue
            base = bases[r]
            for q in range(r):
                if i + q >= firsts[r]:
                    tri[b, r * (r - 1) // 2 + q] = values[base + i + q]
            tri[b, 6 + r] = values[base + row]
    return bfirst, bstart, joint, tri


@numba.njit(cache=True)
def _solve(
    bfirst: NDArray[np.int64],
    bstart: NDArray[np.int64],
    joint: NDArray[np.float64],
    tri: NDArray[np.float64],
    order: NDArray[np.int64],
    rhs: NDArray[np.float64],
) -> NDArray[np.float64]:
    """x with L Lᵀ x[order] = rhs[order] (forward then backward sweep), ``L`` as laid out by
    :func:`_blocks`.

    Each row's operations are those of the row-by-row sweeps, in the same order (the forward
    sweep subtracts ``L_ik y_k`` for ascending ``k``, the backward sweep applies the rows in
    descending order to each ``y_k``; an entry outside the envelope subtracts a zero), so the
    result is the same to the last bit. Four rows at a time, the forward sweep runs four
    independent sums over one loop and the backward sweep reads and writes each ``y_k`` once
    per block instead of once per row: one loop exit per four rows, which the branch
    predictor misses (once per row, it set the row-by-row sweeps' pace: ~3 cycles per entry,
    docs/performance.md).
    """
    n = order.size
    nb = bfirst.size
    y = np.zeros(4 * nb)
    for i in range(n):
        y[i] = rhs[order[i]]
    # unsigned indices in the inner loops: no negative-index wrap-around test per load
    # (15 % of the solve)
    one, two, three, four = _U(1), _U(2), _U(3), _U(4)
    for b in range(nb):
        i = 4 * b
        p = _U(4 * bstart[b])
        s0 = y[i]
        s1 = y[i + 1]
        s2 = y[i + 2]
        s3 = y[i + 3]
        for k in range(_U(bfirst[b]), _U(i)):
            yk = y[k]
            s0 -= joint[p] * yk
            s1 -= joint[p + one] * yk
            s2 -= joint[p + two] * yk
            s3 -= joint[p + three] * yk
            p += four
        t = tri[b]
        y0 = s0 / t[6]
        s1 -= t[0] * y0
        y1 = s1 / t[7]
        s2 -= t[1] * y0
        s2 -= t[2] * y1
        y2 = s2 / t[8]
        s3 -= t[3] * y0
        s3 -= t[4] * y1
        s3 -= t[5] * y2
        y[i] = y0
        y[i + 1] = y1
        y[i + 2] = y2
        y[i + 3] = s3 / t[9]
    for b in range(nb - 1, -1, -1):
        i = 4 * b
        t = tri[b]
        x3 = y[i + 3] / t[9]
        x2 = (y[i + 2] - t[5] * x3) / t[8]
        x1 = ((y[i + 1] - t[4] * x3) - t[2] * x2) / t[7]
        x0 = (((y[i] - t[3] * x3) - t[1] * x2) - t[0] * x1) / t[6]
        y[i] = x0
        y[i + 1] = x1
        y[i + 2] = x2
        y[i + 3] = x3
        p = _U(4 * bstart[b])
        for k in range(_U(bfirst[b]), _U(i)):
            y[k] = (
                ((y[k] - joint[p + three] * x3) - joint[p + two] * x2) - joint[p + one] * x1
            ) - joint[p] * x0
            p += four
    out = np.empty(n)
    for i in range(n):
        out[order[i]] = y[i]
    return out


@numba.njit(cache=True)
def _implicit_step(
    bfirst: NDArray[np.int64],
    bstart: NDArray[np.int64],
    joint: NDArray[np.float64],
    tri: NDArray[np.float64],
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
    solution = _solve(bfirst, bstart, joint, tri, order, rhs)
    finite = True
    for k in range(index.size):
        x = solution[k]
        finite = finite and math.isfinite(x)
        updated[index[k]] = x
    return updated, finite


@numba.njit(cache=True)
def _factor_blocks(
    indptr: NDArray[np.int32],
    indices: NDArray[np.int32],
    data: NDArray[np.float64],
    position: NDArray[np.int64],
    first: NDArray[np.int64],
    start: NDArray[np.int64],
) -> tuple[
    int, int, NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]
]:
    """:func:`_factor` then :func:`_blocks` in one compiled call: ``(failed pivot or -1,
    entries of L, *blocks)`` (empty blocks when a pivot failed). One entry point instead of
    two: one cache load in a fresh process (8.9 against 5.8 + 4.4 ms, docs/performance.md)."""
    values, failed = _factor(indptr, indices, data, position, first, start)
    if failed >= 0:
        empty = np.zeros(0, dtype=np.int64)
        return failed, values.size, empty, empty, np.zeros(0), np.zeros((0, 10))
    bfirst, bstart, joint, tri = _blocks(values, first, start)
    return -1, values.size, bfirst, bstart, joint, tri


class EnvelopeCholesky:
    """``A = L Lᵀ`` in RCM order, for a sparse symmetric positive-definite ``A``.

    Parameters
    ----------
    matrix : the matrix (CSR or any sparse format), symmetric positive definite; only its
        lower triangle (in RCM order) is read
    ordered : ``(order, first)`` from :func:`rcm_envelope`, when already computed

    Raises
    ------
    NotPositiveDefiniteError : a pivot was not positive (``A`` is not SPD)
    """

    def __init__(
        self,
        matrix: sp.spmatrix,
        ordered: tuple[NDArray[np.int64], NDArray[np.int64]] | None = None,
    ) -> None:
        csr = matrix if isinstance(matrix, sp.csr_matrix) else sp.csr_matrix(matrix)
        order, first = rcm_envelope(csr)[:2] if ordered is None else ordered
        n = first.size
        start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.arange(n) - first + 1, out=start[1:])
        self.shape = (n, n)
        self.order = order
        self._position = inverse_order(order)
        self._first = first
        self._start = start
        self._source_pattern = (csr.indptr, csr.indices)
        self._factorise(csr.data)

    def _factorise(self, data: NDArray[np.float64]) -> None:
        """The numeric phase: ``L`` of the stored pattern with entries ``data``."""
        indptr, indices = self._source_pattern
        failed, nnz, *blocks = _factor_blocks(
            indptr,
            indices,
            np.asarray(data, dtype=np.float64),
            self._position,
            self._first,
            self._start,
        )
        if failed >= 0:
            raise NotPositiveDefiniteError(
                f"envelope Cholesky: pivot {failed} of {self.shape[0]} is not positive "
                "(matrix not SPD)"
            )
        self._nnz = int(nnz)
        self._blocks = tuple(blocks)

    def refactorised(self, matrix: sp.spmatrix) -> EnvelopeCholesky | None:
        """The factorisation of ``matrix``, reusing this factor's order and envelope (only the
        numeric phase, ``Σ_i (i - f_i)²/2`` multiply-adds: no RCM ordering), or ``None`` when
        ``matrix`` (CSR) does not store exactly the entries of the matrix this factor was
        built from."""
        indptr, indices = self._source_pattern
        if not (
            isinstance(matrix, sp.csr_matrix | sp.csr_array)
            and matrix.shape == self.shape
            and matrix.nnz == indices.size
            and np.array_equal(matrix.indptr, indptr)
            and np.array_equal(matrix.indices, indices)
        ):
            return None
        other = object.__new__(EnvelopeCholesky)
        other.__dict__.update(self.__dict__)
        other._factorise(matrix.data)
        return other

    @property
    def nnz(self) -> int:
        """Stored entries of ``L`` (its envelope)."""
        return self._nnz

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
        return _implicit_step(*self._blocks, self.order, u, increment, index, volumes)

    def solve(self, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``A⁻¹ rhs`` (one right-hand side)."""
        b = np.ascontiguousarray(rhs, dtype=np.float64)
        if b.shape != (self.shape[0],):
            raise ValueError(f"rhs shape {b.shape} != ({self.shape[0]},)")
        return _solve(*self._blocks, self.order, b)
