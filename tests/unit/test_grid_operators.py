"""Grids and finite-volume operators against exact values."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.grid import Grid
from pfdem.operators import Laplacian, diffusion_matrix


def test_axisymmetric_volumes_and_areas():
    grid = Grid((20, 7), spacing=0.5, geometry="axisymmetric")
    radius, height = 20 * 0.5, 7 * 0.5
    assert grid.cell_volumes.sum() == pytest.approx(radius**2 / 2 * height, rel=1e-14)
    # radial faces at r = (i+1) h: area r h per radian
    assert grid.face_areas(0)[3, 0] == pytest.approx(4 * 0.5 * 0.5)
    assert grid.face_areas(1)[3, 0] == pytest.approx(3.5 * 0.5 * 0.5)


def test_cartesian_3d_volumes():
    grid = Grid((4, 5, 6), spacing=0.1)
    assert grid.cell_volumes.sum() == pytest.approx(4 * 5 * 6 * 1e-3)
    assert grid.face_areas(2).shape == (4, 5, 5)


@pytest.mark.parametrize("shape", [(16, 12), (8, 9, 10)])
def test_cartesian_laplacian_of_quadratic_is_exact_inside(shape):
    grid = Grid(shape, spacing=0.25)
    coords = np.meshgrid(*[grid.centers(a) for a in range(grid.ndim)], indexing="ij")
    u = sum(x**2 for x in coords)
    lap = Laplacian(grid)(u)
    inner = tuple(slice(1, -1) for _ in shape)
    np.testing.assert_allclose(lap[inner], 2.0 * grid.ndim, rtol=1e-12)


def test_axisymmetric_laplacian_of_r2_is_four():
    grid = Grid((30, 5), spacing=0.1, geometry="axisymmetric")
    r = grid.centers(0)[:, None] * np.ones(grid.shape)
    lap = Laplacian(grid)(r**2)
    # (1/r) d/dr (r d(r^2)/dr) = 4, exact for the FV stencil on r^2 (interior radial cells)
    np.testing.assert_allclose(lap[:-1, :], 4.0, rtol=1e-12)


@pytest.mark.parametrize("geometry", ["cartesian", "axisymmetric"])
def test_diffusion_matrix_conservative_and_consistent(geometry):
    grid = Grid((12, 9), spacing=0.3, geometry=geometry)  # type: ignore[arg-type]
    rng = np.random.default_rng(3)
    d = rng.random(grid.shape) * (rng.random(grid.shape) > 0.3)
    k = diffusion_matrix(grid, d)
    assert abs(k - k.T).max() < 1e-15
    np.testing.assert_allclose(np.asarray(k.sum(axis=0)).ravel(), 0.0, atol=1e-14)
    np.testing.assert_allclose(np.asarray(k.sum(axis=1)).ravel(), 0.0, atol=1e-14)
    # constant D: K u / V equals the Laplacian
    k1 = diffusion_matrix(grid, np.ones(grid.shape))
    u = rng.random(grid.shape)
    lap = (k1 @ u.ravel()).reshape(grid.shape) / grid.cell_volumes
    np.testing.assert_allclose(lap, Laplacian(grid)(u), rtol=1e-12, atol=1e-12)


def test_no_flux_into_zero_diffusivity_cells():
    grid = Grid((6, 1))
    d = np.array([[1.0], [1.0], [0.0], [1.0], [1.0], [1.0]])
    k = diffusion_matrix(grid, d).toarray()
    assert np.all(k[2] == 0) and np.all(k[:, 2] == 0)


def test_bad_grids_rejected():
    with pytest.raises(ValueError, match="spacing"):
        Grid((4, 4), spacing=0.0)
    with pytest.raises(ValueError, match="axisymmetric grid is 2D"):
        Grid((4, 4, 4), geometry="axisymmetric")


def test_thread_policy_serial_below_threshold_and_restores(monkeypatch):
    """The policy as operators re-exports it (details: tests/unit/test_thread_policy.py)."""
    import numba

    from pfdem import operators, thread_policy

    assert operators.parallel_threads(operators.PARALLEL_MIN_CELLS - 1) == 1
    cores = thread_policy.os.cpu_count() or 1
    monkeypatch.setattr(thread_policy, "other_process_load", lambda: float(cores))
    assert operators.parallel_threads(10**7) == 1  # a saturated machine: one thread
    monkeypatch.setattr(thread_policy, "other_process_load", lambda: 0.0)
    idle = operators.parallel_threads(10**7)
    assert idle == min(cores, numba.config.NUMBA_NUM_THREADS)
    before = numba.get_num_threads()
    monkeypatch.setattr(thread_policy, "other_process_load", lambda: float(cores))
    with operators.kernel_threads(10**7) as chosen:
        assert chosen == 1 == numba.get_num_threads()
    assert numba.get_num_threads() == before
