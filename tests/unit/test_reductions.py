"""The compiled sums are NumPy's to the last bit (pfdem.reductions)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from pfdem.phasefield.kernels import conserved_mass
from pfdem.reductions import PAIRWISE_BLOCK, nan_mean_std, pairwise_sum

# every branch of the pairwise tree: below 8, one block, the remainders mod 8, several levels
LENGTHS = [
    *range(0, 3 * PAIRWISE_BLOCK + 20),
    1021,
    2048,
    2049,
    10600,  # the main job's indenter columns, 200 x 53
    11395,  # its grid, 215 x 53
    100_003,
]


def _values(rng: np.random.Generator, n: int) -> np.ndarray:
    """Signed values over six decades: a reordered sum differs in its last bits."""
    return rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)


@pytest.mark.parametrize("n", LENGTHS)
def test_pairwise_sum_is_numpy_sum(n):
    a = _values(np.random.default_rng(n), n)
    assert pairwise_sum(a) == np.sum(a)


def test_the_order_of_the_sum_shows():
    """Sequential and pairwise sums of these values differ in their last bits: equality
    above is a test of the order, not only of the value."""
    for n in (2048, 10600, 11395, 100_003):
        a = _values(np.random.default_rng(n), n)
        assert sum(a.tolist()) != np.sum(a)


@pytest.mark.parametrize("shape", [(215, 53), (115, 103), (3, 7, 11), (1, 1)])
def test_pairwise_sum_of_contiguous_grids(shape):
    a = _values(np.random.default_rng(sum(shape)), int(np.prod(shape))).reshape(shape)
    assert pairwise_sum(a) == np.sum(a)


def test_pairwise_sum_of_signed_zeros():
    for n in (1, 5, 9, 200):
        assert str(pairwise_sum(np.full(n, -0.0))) == str(np.sum(np.full(n, -0.0)))


@pytest.mark.parametrize("n", [1, 2, 7, 9, 200, 215, 1000])
@pytest.mark.parametrize("nan_fraction", [0.0, 0.1, 0.9])
def test_nan_mean_std_is_numpy(n, nan_fraction):
    rng = np.random.default_rng(n)
    a = _values(rng, n) + 30.0
    a[rng.random(n) < nan_fraction] = np.nan
    if np.isnan(a).all():
        a[0] = 1.5
    mean, std = nan_mean_std(a)
    assert mean == np.nanmean(a) and std == np.nanstd(a)


def test_nan_mean_std_of_all_nan_is_nan():
    mean, std = nan_mean_std(np.full(4, np.nan))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        assert np.isnan(np.nanmean(np.full(4, np.nan)))
    assert np.isnan(mean) and np.isnan(std)


@pytest.mark.parametrize("phases", [1, 2, 3])
@pytest.mark.parametrize("shape", [(215, 53), (11, 7), (4, 5, 6)])
def test_conserved_mass_kernel_is_the_numpy_formula(phases, shape):
    rng = np.random.default_rng(phases * 100 + len(shape))
    c = rng.random(shape)
    eta = rng.standard_normal((phases, *shape))
    volumes = rng.random(shape)
    beta = 3.7
    assert conserved_mass(c, eta, beta, volumes) == float(
        np.sum((c + beta * eta.sum(axis=0)) * volumes)
    )
