"""Envelope Cholesky: exact solves of SPD systems, the choice against SuperLU."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import reverse_cuthill_mckee

from pfdem.diffusion import DirectLUSolver, make_diffusion_solver
from pfdem.envelope_cholesky import (
    EnvelopeCholesky,
    NotPositiveDefiniteError,
    _blocks,
    _factor,
    _factor_blocks,
    scattered_lower,
)
from pfdem.envelope_order import first_columns, inverse_order, rcm_envelope
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix


def envelope_of(matrix: sp.csr_matrix) -> tuple[np.ndarray, sp.csr_matrix]:
    """Reference: RCM order of ``matrix`` and the matrix permuted into it (a built copy)."""
    csr = sp.csr_matrix(matrix)
    order = np.asarray(reverse_cuthill_mckee(csr, symmetric_mode=True), dtype=np.int64)
    position = np.empty_like(order)
    position[order] = np.arange(order.size)
    coo = csr.tocoo()
    permuted = sp.csr_matrix((coo.data, (position[coo.row], position[coo.col])), shape=csr.shape)
    return order, permuted


def envelope_work(permuted: sp.csr_matrix) -> tuple[np.ndarray, int]:
    """Reference: first column of each row of the permuted matrix, and Σ_i (i - f_i)²."""
    n = permuted.shape[0]
    rows = np.repeat(np.arange(n), np.diff(permuted.indptr))
    first = np.arange(n, dtype=np.int64)
    np.minimum.at(first, rows, permuted.indices.astype(np.int64))
    width = (np.arange(n) - first).astype(np.float64)
    return first, int(np.sum(width**2))


def _system(grid: Grid, dt: float = 3.0) -> sp.csr_matrix:
    rng = np.random.default_rng(4)
    kappa = np.where(rng.random(grid.shape) > 0.3, 1.0, 100.0) * (rng.random(grid.shape) > 0.1)
    k = diffusion_matrix(grid, kappa)
    return (sp.diags(grid.cell_volumes.ravel()) - dt * k).tocsr()


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_solves_to_round_off_like_superlu(geometry):
    a = _system(Grid((30, 17), geometry=geometry))  # type: ignore[arg-type]
    b = np.random.default_rng(0).normal(size=a.shape[0])
    x = EnvelopeCholesky(a).solve(b)
    reference = spla.splu(a.tocsc()).solve(b)
    assert np.max(np.abs(a @ x - b)) <= 1e-12 * np.max(np.abs(b)) * np.max(np.abs(a.data))
    np.testing.assert_allclose(x, reference, rtol=1e-11, atol=0)


def test_envelope_is_the_rcm_profile():
    """A tridiagonal matrix has envelope width 1 in any RCM order: Σ (i - f_i)² = n - 1."""
    n = 50
    a = sp.diags([-np.ones(n - 1), 4 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1]).tocsr()
    order, permuted = envelope_of(a)
    _, work = envelope_work(permuted)
    assert sorted(order.tolist()) == list(range(n))
    assert work == n - 1
    assert EnvelopeCholesky(a).nnz == 2 * n - 1


def test_rcm_envelope_is_envelope_of_and_work_without_the_permuted_matrix():
    a = _system(Grid((23, 11), geometry="axisymmetric"))
    order, permuted = envelope_of(a)
    first, work = envelope_work(permuted)
    got_order, got_first, got_work = rcm_envelope(a)
    np.testing.assert_array_equal(got_order, order)
    np.testing.assert_array_equal(got_first, first)
    assert got_work == work


def test_not_positive_definite_is_refused():
    a = sp.diags([np.array([1.0, -2.0, 3.0])], [0]).tocsr()
    with pytest.raises(NotPositiveDefiniteError, match="pivot 1 of 3"):
        EnvelopeCholesky(a)


def test_direct_solver_picks_by_envelope_width(monkeypatch):
    """Narrow envelope: Cholesky; the limit at 0 forces SuperLU; both give the same step."""
    grid = Grid((40, 12), geometry="axisymmetric")
    rng = np.random.default_rng(3)
    kappa = np.where(rng.random(grid.shape) > 0.5, 1.0, 50.0)
    u0 = rng.random(grid.shape)
    source = rng.normal(size=grid.shape) * 1e-2
    results = {}
    for limit in (DirectLUSolver.envelope_width_limit, 0.0):
        monkeypatch.setattr(DirectLUSolver, "envelope_width_limit", limit)
        solver = make_diffusion_solver("lu", grid)
        solver.set_diffusivity(kappa)
        u = u0
        for _ in range(4):
            u = solver.step(u, 0.8, source)
        kind = type(next(iter(solver._cache.values())))
        assert (kind is EnvelopeCholesky) == (limit > 0)
        results[limit] = u
    default = results[DirectLUSolver.envelope_width_limit]
    np.testing.assert_allclose(results[0.0], default, rtol=1e-12)


def _row_sweeps(a: sp.csr_matrix, b: np.ndarray) -> np.ndarray:
    """The row-by-row sweeps in plain Python floats (the reference of the blocked ones):
    forward ``y_i = (b_i - Σ_k L_ik y_k) / L_ii`` for ascending k, backward row by row
    from the last."""
    order, permuted = envelope_of(a)
    first, _ = envelope_work(permuted)
    n = first.size
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.arange(n) - first + 1, out=start[1:])
    identity = np.arange(n, dtype=np.int64)
    values, failed = _factor(
        permuted.indptr, permuted.indices, permuted.data.astype(float), identity, first, start
    )
    assert failed == -1
    y = [float(b[o]) for o in order]
    for i in range(n):
        base = int(start[i] - first[i])
        s = y[i]
        for k in range(int(first[i]), i):
            s -= float(values[base + k]) * y[k]
        y[i] = s / float(values[base + i])
    for i in range(n - 1, -1, -1):
        base = int(start[i] - first[i])
        xi = y[i] / float(values[base + i])
        y[i] = xi
        for k in range(int(first[i]), i):
            y[k] -= float(values[base + k]) * xi
    out = np.empty(n)
    out[order] = y
    return out


@pytest.mark.parametrize("shape", [(30, 17), (13, 7), (5, 1)])  # n = 510, 91, 5: n mod 4 = 2, 3, 1
def test_blocked_sweeps_give_the_row_sweeps_to_the_bit(shape):
    """Four rows at a time, the same operations in the same order: identical results."""
    a = _system(Grid(shape, geometry="axisymmetric"))
    b = np.random.default_rng(1).random(a.shape[0]) + 0.5
    np.testing.assert_array_equal(EnvelopeCholesky(a).solve(b), _row_sweeps(a, b))


@numba.njit
def _factor_row_by_row(indptr, indices, data, position, first, start):  # type: ignore[no-untyped-def]
    """Reference: the envelope Cholesky one row and one entry at a time (the loop _factor ran
    before issue 11's four-row blocks)."""
    n = first.size
    values = scattered_lower(indptr, indices, data, position, first, start)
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
        values[base_i + i] = np.sqrt(s)
    return values, -1


def _random_spd(n: int, seed: int) -> sp.csr_matrix:
    """Symmetric, strictly diagonally dominant: rows with irregular first columns."""
    off = sp.random(n, n, density=4.0 / n, random_state=seed)
    off = off + off.T
    return (off + sp.diags(np.asarray(abs(off).sum(axis=1)).ravel() + 1.0)).tocsr()


@pytest.mark.parametrize("case", ["rcm_axisymmetric", "rcm_cartesian", "natural", "random"])
def test_four_row_factor_is_the_row_by_row_factor_to_the_bit(case):
    """Also where first columns jump within a block of four rows (natural order of a random
    matrix) and n mod 4 != 0 (the remainder rows)."""
    if case == "rcm_axisymmetric":
        a = _system(Grid((30, 17), geometry="axisymmetric"))
    elif case == "rcm_cartesian":
        a = _system(Grid((13, 23)))
    else:
        a = _random_spd(203, seed=1)
    if case in ("natural", "random"):
        order = np.arange(a.shape[0], dtype=np.int64)
        if case == "random":
            order = np.random.default_rng(2).permutation(a.shape[0]).astype(np.int64)
        position = inverse_order(order)
        first = first_columns(a.indptr, a.indices, position)
    else:
        order, first, _ = rcm_envelope(a)
        position = inverse_order(order)
    n = first.size
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.arange(n) - first + 1, out=start[1:])
    args = (a.indptr, a.indices, a.data.astype(float), position, first, start)
    expected, failed_expected = _factor_row_by_row(*args)
    got, failed = _factor(*args)
    assert failed == failed_expected == -1
    np.testing.assert_array_equal(got.view(np.int64), expected.view(np.int64))
    # the factorisation's one compiled call: the same L, regrouped by _blocks
    failed, nnz, *blocks = _factor_blocks(*args)
    assert failed == -1 and nnz == got.size
    for merged, separate in zip(blocks, _blocks(got, first, start), strict=True):
        np.testing.assert_array_equal(merged, separate)


def test_four_row_factor_reports_the_same_failed_pivot():
    a = _random_spd(61, seed=3).tolil()
    a[37, 37] = -1.0
    a = a.tocsr()
    position = np.arange(61, dtype=np.int64)
    first = first_columns(a.indptr, a.indices, position)
    start = np.zeros(62, dtype=np.int64)
    np.cumsum(np.arange(61) - first + 1, out=start[1:])
    args = (a.indptr, a.indices, a.data, position, first, start)
    assert _factor(*args)[1] == _factor_row_by_row(*args)[1] == _factor_blocks(*args)[0] == 37
