"""Sums as NumPy computes them, compiled: the same result to the last bit, without NumPy's
per-call overhead (a reduction costs 2-20 µs of dispatch; the main job's series rows call
several per row).

``np.sum`` of a contiguous float64 array is a pairwise sum (``pairwise_sum_DOUBLE`` in
NumPy's ``loops_utils.h``): below 8 entries a plain loop from 0; up to
:data:`PAIRWISE_BLOCK` entries eight running sums over strides of 8, combined as
``((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))``, then the remainder one by one; above
it the halves ``n2 = n/2 - (n/2 mod 8)`` and ``n - n2``, each summed the same way. The
reduction starts from 0 (the identity of ``add``): ``np.sum(a) = 0 + pairwise(a)``.
:func:`pairwise_sum` follows these steps in the same order, so ``pairwise_sum(a) ==
np.sum(a)`` bit for bit (``tests/unit/test_reductions.py`` checks it against NumPy on
lengths 0 to 3 000 and the grids' sizes). :func:`nan_mean_std` is ``np.nanmean`` and
``np.nanstd`` (ddof 0) of one 1D array built on it, NaN where every entry is NaN.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

PAIRWISE_BLOCK = 128
"""NumPy's ``PW_BLOCKSIZE``: pairwise sums split above this many entries."""


_U = numba.uint64
"""Unsigned indices: no negative-index test per load (the loops vectorise)."""


@numba.njit(cache=True, inline="always")
def _block_sum(a: NDArray[np.float64], start: int, n: int) -> float:
    """NumPy's pairwise sum of ``a[start:start + n]`` for ``n <= PAIRWISE_BLOCK``."""
    first = _U(start)
    if n < 8:
        res = 0.0
        for k in range(first, first + _U(n)):
            res += a[k]
        return res
    r0 = a[first]
    r1 = a[first + _U(1)]
    r2 = a[first + _U(2)]
    r3 = a[first + _U(3)]
    r4 = a[first + _U(4)]
    r5 = a[first + _U(5)]
    r6 = a[first + _U(6)]
    r7 = a[first + _U(7)]
    full = first + _U(n - n % 8)
    for k in range(first + _U(8), full, _U(8)):
        r0 += a[k]
        r1 += a[k + _U(1)]
        r2 += a[k + _U(2)]
        r3 += a[k + _U(3)]
        r4 += a[k + _U(4)]
        r5 += a[k + _U(5)]
        r6 += a[k + _U(6)]
        r7 += a[k + _U(7)]
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(full, first + _U(n)):
        res += a[k]
    return res


@numba.njit(cache=True)
def _pairwise(a: NDArray[np.float64], start: int, n: int) -> float:
    """NumPy's ``pairwise_sum_DOUBLE`` of ``a[start:start + n]`` (module doc).

    NumPy recurses on the halves; here the same tree is walked with an explicit stack
    (numba's cache cannot load a self-recursive function): each node is split until a block
    of at most :data:`PAIRWISE_BLOCK` entries, and a node's value is ``left + right`` once
    both are known, as in the recursion."""
    if n <= PAIRWISE_BLOCK:
        return _block_sum(a, start, n)
    depth = 64  # halving from 2^63 entries to a block takes < 64 levels
    starts = np.empty(depth, dtype=np.int64)
    sizes = np.empty(depth, dtype=np.int64)
    stage = np.empty(depth, dtype=np.int64)
    values = np.empty(depth + 1)
    starts[0], sizes[0], stage[0] = start, n, 0
    top = 1
    held = 0
    while top:
        s, m = starts[top - 1], sizes[top - 1]
        if m <= PAIRWISE_BLOCK:
            values[held] = _block_sum(a, s, m)
            held += 1
            top -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        if stage[top - 1] == 0:  # the left half next
            stage[top - 1] = 1
            starts[top], sizes[top], stage[top] = s, n2, 0
            top += 1
        elif stage[top - 1] == 1:  # then the right half
            stage[top - 1] = 2
            starts[top], sizes[top], stage[top] = s + n2, m - n2, 0
            top += 1
        else:  # both known: left + right
            held -= 1
            values[held - 1] = values[held - 1] + values[held]
            top -= 1
    return values[0]


@numba.njit(cache=True)
def pairwise_sum(a: NDArray[np.float64]) -> float:
    """``np.sum(a)`` of a contiguous float64 array of any shape, bit for bit (module doc)."""
    flat = a.ravel()
    return 0.0 + _pairwise(flat, 0, flat.size)


@numba.njit(cache=True)
def nan_mean_std(values: NDArray[np.float64]) -> tuple[float, float]:
    """``(np.nanmean(values), np.nanstd(values))`` of a 1D float64 array, bit for bit:
    NaN entries taken as 0 in the sums and left out of the count, the deviations of the NaN
    entries 0 (NumPy's ``_replace_nan`` and ``_copyto``); ``(nan, nan)`` when every entry is
    NaN (where NumPy also warns)."""
    n = values.size
    filled = np.empty(n)
    count = 0
    for i in range(n):
        v = values[i]
        if math.isnan(v):
            filled[i] = 0.0
        else:
            filled[i] = v
            count += 1
    if count == 0:
        return np.nan, np.nan
    mean = (0.0 + _pairwise(filled, 0, n)) / count
    for i in range(n):
        if math.isnan(values[i]):
            filled[i] = 0.0
        else:
            d = filled[i] - mean
            filled[i] = d * d
    return mean, math.sqrt((0.0 + _pairwise(filled, 0, n)) / count)
