"""Spiers fits: windows, finite initial contact, local exponents, confidence intervals."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.analysis.spiers import (
    SPIERS_WINDOWS,
    fit_spiers,
    fit_spiers_offset,
    fit_spiers_windows,
    local_exponents,
)


def offset_history(n: float, k: float, eps0: float, t: np.ndarray) -> np.ndarray:
    m = n + 1.0
    return np.power(m * k * t + eps0**m, 1.0 / m) - eps0


T = np.linspace(0.0, 30 * 86400.0, 121)


def test_pure_spiers_history_is_recovered_with_intervals():
    eps = np.power(2.0 * 1e-9 * T, 0.5)  # n = 1, k = 1e-9 /s
    rng = np.random.default_rng(0)
    noisy = eps * (1 + rng.normal(0, 2e-3, eps.size))
    fit = fit_spiers(T, noisy)
    assert fit.n == pytest.approx(1.0, abs=0.02)
    lo, hi = fit.ci95["n"]
    assert lo < 1.0 < hi and hi - lo < 0.05
    assert fit.ci95["k"][0] < 1e-9 < fit.ci95["k"][1]
    assert fit.r > 0.999 and fit.n_points == 120
    _, slope, n_loc = local_exponents(T, eps)
    assert np.allclose(slope[1:-1], 0.5, atol=1e-6) and np.allclose(n_loc[1:-1], 1.0, atol=1e-5)


def test_windows_of_a_history_with_a_growing_exponent():
    # finite initial contact: the plain fit sees a smaller n early than late
    eps = offset_history(1.5, 2e-9, 0.05, T)
    windows = fit_spiers_windows(T, eps)
    assert set(windows) == set(SPIERS_WINDOWS)
    assert windows["eps_le_0.05"] is not None and windows["late"] is not None
    assert windows["eps_le_0.05"].n < windows["whole"].n < windows["late"].n
    _, _, n_loc = local_exponents(T, eps)
    assert np.all(np.diff(n_loc[2:-1]) > 0)  # rising towards its asymptote 1.5


def test_window_with_too_few_points_is_none():
    eps = np.linspace(0.0, 0.3, 30)  # points 1-4 have eps <= 0.05 but point 0 is dropped
    t = np.linspace(0.0, 1.0, 30)
    windows = fit_spiers_windows(t, eps)
    assert windows["eps_le_0.05"] is not None and windows["eps_le_0.05"].n_points == 4
    assert fit_spiers_windows(t[:4], eps[:4] * 0.1)["late"] is None


@pytest.mark.parametrize("fixed", [False, True])
def test_offset_fit_recovers_exponent_and_initial_contact(fixed):
    eps = offset_history(1.2, 3e-9, 0.04, T)
    rng = np.random.default_rng(1)
    noisy = eps * (1 + rng.normal(0, 1e-3, eps.size))
    fit = fit_spiers_offset(T, noisy, initial_strain=0.04 if fixed else None)
    assert fit.n == pytest.approx(1.2, abs=0.1)
    assert fit.eps0 == pytest.approx(0.04, rel=0.1)
    assert fit.ci95["n"][0] < 1.2 < fit.ci95["n"][1]
    assert fit.r > 0.999 and fit.eps0_fixed is fixed
    assert np.allclose(fit.predict(T[1:]), eps[1:], rtol=0.02)
    assert ("eps0" in fit.ci95) is not fixed


def test_bad_histories():
    with pytest.raises(ValueError, match="same length"):
        fit_spiers_offset([1.0, 2.0], [0.1])
    with pytest.raises(ValueError, match="at least"):
        local_exponents([1.0, 2.0], [0.1, 0.2])
    with pytest.raises(ValueError, match="late_fraction"):
        fit_spiers_windows(T, np.sqrt(T), late_fraction=0.0)
