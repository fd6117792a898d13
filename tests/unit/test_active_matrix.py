"""The compiled restricted assembly against the full-grid matrix restricted by SciPy."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from pfdem.active_matrix import FaceGeometry, active_diffusion_matrix
from pfdem.diffusion import DirectLUSolver, make_diffusion_solver
from pfdem.envelope_cholesky import EnvelopeCholesky
from pfdem.envelope_order import rcm_envelope
from pfdem.grid import Grid
from pfdem.operators import diffusion_matrix

GRIDS = [
    Grid((23, 17), spacing=0.37, geometry="cartesian"),
    Grid((23, 17), spacing=0.37, geometry="axisymmetric"),
    Grid((7, 9, 6), spacing=1.3, geometry="cartesian"),
    Grid((1, 15), geometry="cartesian"),
    Grid((6, 1, 5), geometry="cartesian"),
]


def restricted_reference(
    grid: Grid, kappa: np.ndarray, face_mean: str
) -> tuple[sp.csr_matrix, np.ndarray]:
    """What DiffusionSolver.set_diffusivity built before issue 11: the full-grid matrix,
    its non-zero diagonal, the submatrix of those cells."""
    matrix = diffusion_matrix(grid, kappa, face_mean)
    index = np.flatnonzero(matrix.diagonal() != 0.0)
    return matrix[index][:, index].tocsr(), index


def _map(grid: Grid, seed: int) -> np.ndarray:
    """Diffusivities over six decades, a random share of them zero, plus an isolated zero
    cell inside a diffusive block and a one-cell diffusive island inside a zero block."""
    rng = np.random.default_rng(seed)
    kappa = rng.random(grid.shape) * 10.0 ** rng.uniform(-3.0, 3.0, grid.shape)
    kappa *= rng.random(grid.shape) > rng.uniform(0.1, 0.8)
    if min(grid.shape) >= 3:
        block = tuple(slice(0, 3) for _ in grid.shape)
        kappa[block] = 2.0
        kappa[(1,) * grid.ndim] = 0.0  # isolated zero cell
        island = tuple(slice(n - 3, n) for n in grid.shape)
        kappa[island] = 0.0
        kappa[tuple(n - 2 for n in grid.shape)] = 5.0  # one-cell island
    return kappa


def _bits(values: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(values, dtype=np.float64).view(np.int64)


@pytest.mark.parametrize("face_mean", ["harmonic", "arithmetic"])
@pytest.mark.parametrize("grid", GRIDS, ids=lambda g: f"{g.geometry}{g.shape}")
def test_equals_the_restricted_full_matrix_to_the_bit(grid, face_mean):
    geometry = FaceGeometry.of(grid)
    for seed in range(8):
        kappa = _map(grid, seed)
        expected, index = restricted_reference(grid, kappa, face_mean)
        got = active_diffusion_matrix(grid, kappa, face_mean, geometry)
        np.testing.assert_array_equal(got.index, index)
        np.testing.assert_array_equal(got.matrix.indptr, expected.indptr)
        np.testing.assert_array_equal(got.matrix.indices, expected.indices)
        np.testing.assert_array_equal(_bits(got.matrix.data), _bits(expected.data))
        rows = np.repeat(np.arange(index.size), np.diff(expected.indptr))
        np.testing.assert_array_equal(got.diagonal, np.flatnonzero(expected.indices == rows))


def test_isolated_cells_and_islands_follow_the_face_mean():
    """Harmonic: a diffusive cell among zeros conducts through no face (not in the system),
    nor does a zero cell; arithmetic: both exchange with their neighbours."""
    grid = Grid((5, 5))
    kappa = np.zeros(grid.shape)
    kappa[2, 2] = 1.0
    assert active_diffusion_matrix(grid, kappa, "harmonic").index.size == 0
    arithmetic = active_diffusion_matrix(grid, kappa, "arithmetic")
    np.testing.assert_array_equal(arithmetic.index, [7, 11, 12, 13, 17])
    full = np.ones(grid.shape)
    full[2, 2] = 0.0
    assert 12 not in active_diffusion_matrix(grid, full, "harmonic").index
    assert active_diffusion_matrix(grid, full, "arithmetic").index.size == grid.size


@pytest.mark.parametrize("grid", GRIDS[:3], ids=lambda g: f"{g.geometry}{g.shape}")
def test_zero_column_sums_and_symmetry(grid):
    """1ᵀK = 0 (conservation) to round-off of the diagonal; K = Kᵀ exactly."""
    kappa = _map(grid, 11)
    k = active_diffusion_matrix(grid, kappa).matrix
    sums = np.asarray(k.sum(axis=0)).ravel()
    scale = np.abs(k.diagonal())
    assert np.all(np.abs(sums) <= 4 * np.finfo(float).eps * scale)
    assert (k != k.T).nnz == 0
    assert np.all(k.diagonal() < 0)


def test_bad_maps_are_refused():
    grid = Grid((4, 3))
    with pytest.raises(ValueError, match="shape"):
        active_diffusion_matrix(grid, np.ones((3, 4)))
    with pytest.raises(ValueError, match=">= 0"):
        active_diffusion_matrix(grid, -np.ones(grid.shape))
    with pytest.raises(ValueError, match="face_mean 'geometric' unknown"):
        active_diffusion_matrix(grid, np.ones(grid.shape), "geometric")


@pytest.mark.parametrize("grid", GRIDS[:3], ids=lambda g: f"{g.geometry}{g.shape}")
def test_solver_step_is_the_step_of_the_old_assembly(grid):
    """DirectLUSolver's backward-Euler step to the bit against the system assembled as before
    issue 11 (diags(V) - Δt K of the restricted full matrix, factorised afresh), and
    its full-grid matrix is diffusion_matrix's."""
    kappa = _map(grid, 5)
    rng = np.random.default_rng(2)
    u = rng.random(grid.shape)
    source = rng.normal(size=grid.shape) * 1e-2
    dt = 0.7
    solver = make_diffusion_solver("lu", grid)
    solver.set_diffusivity(kappa)
    got = solver.step(u, dt, source)
    assert isinstance(next(iter(solver._cache.values())), EnvelopeCholesky)
    k, index = restricted_reference(grid, kappa, "harmonic")
    volumes = grid.cell_volumes.ravel()[index]
    system = (sp.diags(volumes) - dt * k).tocsr()
    order, first, _ = rcm_envelope(system)
    expected = (u + source).ravel()
    expected[index] = EnvelopeCholesky(system, (order, first)).solve(volumes * expected[index])
    np.testing.assert_array_equal(_bits(got.ravel()), _bits(expected))
    full = solver.matrix
    assert (full != diffusion_matrix(grid, kappa)).nnz == 0


def test_a_second_step_size_reuses_the_envelope_order(monkeypatch):
    """Same map, another Δt: the factor of K's pattern is refactorised (no new RCM order)."""
    grid = GRIDS[1]
    solver = make_diffusion_solver("lu", grid)
    solver.set_diffusivity(_map(grid, 3))
    u = np.random.default_rng(0).random(grid.shape)
    solver.step(u, 0.5)
    calls = []
    monkeypatch.setattr(
        "pfdem.diffusion.rcm_envelope", lambda system: calls.append(1) or rcm_envelope(system)
    )
    fresh = DirectLUSolver(grid)
    fresh.set_diffusivity(_map(grid, 3))
    np.testing.assert_array_equal(solver.step(u, 0.9), fresh.step(u, 0.9))
    assert len(calls) == 1  # the fresh solver's only
