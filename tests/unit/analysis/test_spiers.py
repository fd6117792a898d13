"""Spiers fits: windows, finite initial contact, local exponents, confidence intervals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pfdem.analysis.spiers import (
    SPIERS_WINDOWS,
    fit_spiers,
    fit_spiers_offset,
    fit_spiers_windows,
    late_local_exponent,
    local_exponents,
    spiers_summary,
    strain_levels,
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


def staircase(t_rows: np.ndarray, t_couplings: np.ndarray, eps_at: np.ndarray) -> np.ndarray:
    """ε written at the rows ``t_rows``: the strain of the last coupling at or before each row."""
    index = np.searchsorted(t_couplings, t_rows, side="right") - 1
    return np.where(index >= 0, eps_at[np.clip(index, 0, None)], 0.0)


DAY = 86400.0


def test_strain_levels_keep_the_first_row_of_each_coupling():
    couplings = np.arange(1, 11) * 0.1 * DAY
    rows = np.arange(0, 41) * 0.025 * DAY  # four rows per coupling
    eps = staircase(rows, couplings, np.sqrt(couplings / DAY) * 0.01)
    t_lev, e_lev = strain_levels(rows, eps)
    assert e_lev.size == 10 and np.all(np.diff(e_lev) > 0)
    assert np.allclose(t_lev, couplings)  # rows fall on the couplings here


def test_late_local_exponent_of_a_staircase_is_the_law_not_round_off():
    # n = 1 (ε ∝ √t) sampled at 0.05-day rows while the couplings are 0.1 day apart: the
    # repeated rows gave slopes of 0 and round-off (n_loc ~ 1e12) before; on the levels the
    # median is the law's exponent
    couplings = np.arange(1, 101) * 0.1 * DAY
    rows = np.arange(0, 201) * 0.05 * DAY + 1.0
    eps = staircase(rows, couplings, np.sqrt(2e-9 * couplings))
    n_late, reason = late_local_exponent(rows, eps)
    assert reason == "" and n_late == pytest.approx(1.0, abs=0.02)
    summary = spiers_summary(rows, eps, initial_strain=0.0)
    assert summary["spiers_n"] == pytest.approx(1.0, abs=0.02)
    assert summary["local_n_late"] == n_late and summary["strain_levels"] == 100
    # no known initial contact (a packing): the fixed-offset fit is left out, not made at 0
    free = spiers_summary(rows, eps, initial_strain=None)
    assert not any(k.startswith("spiers_offset_") and "free" not in k for k in free)
    assert free["spiers_offset_free_n"] == summary["spiers_offset_free_n"]


def test_late_local_exponent_with_few_couplings_is_nan_with_a_reason():
    # a 0.6-day run: 6 couplings, 200 rows; the last third holds 3 couplings
    couplings = np.arange(1, 7) * 0.1 * DAY
    rows = np.linspace(0.0, 0.6, 201) * DAY
    eps = staircase(rows, couplings, np.sqrt(2e-9 * couplings))
    n_late, reason = late_local_exponent(rows, eps)
    assert np.isnan(n_late) and "fewer than 4" in reason
    windows = fit_spiers_windows(rows, eps)
    assert windows["late"] is None and windows["whole"] is not None
    # two couplings only: no fit at all, and no overflow from a window of one plateau
    short = staircase(rows[:81], couplings[:2], np.sqrt(2e-9 * couplings[:2]))
    summary = spiers_summary(rows[:81], short, initial_strain=0.01)
    assert "spiers_n" not in summary and summary["strain_levels"] == 2
    assert np.isnan(summary["local_n_late"]) and "fewer than 5" in summary["local_n_late_reason"]


def test_a_strain_that_does_not_grow_is_no_spiers_fit_and_no_crash():
    """ε = a t^b with b <= 0 (a contact that stopped, or shrinks a little) has no Spiers law:
    k = b a^(1/b) used to overflow; now a clear error, and the summary records it instead of
    failing the run's end."""
    t = np.linspace(1.0, 10.0, 12) * 3600.0
    eps = 1e-3 * (t / t[0]) ** -1e-4
    with pytest.raises(ValueError, match="does not grow as a power of time"):
        fit_spiers(t, eps)
    summary = spiers_summary(t, eps, initial_strain=1e-3)
    assert "does not grow" in summary["spiers_error"]
    assert math.isnan(summary["local_n_late"])


def coupled_run(n: float, days: float = 30.0) -> dict[str, np.ndarray]:
    """Rows of a PF-DEM-like run: steps of 738.25 s, a coupling at the first step at or past
    the previous one + 0.1 day (so the couplings drift against the rows, as in a run), a row
    at the first step past each 0.15 day; the strain set at each coupling follows
    ε = ((n+1) k t)^{1/(n+1)} exactly, and a row carries the latest coupling's ε and time."""
    dt, interval, row_every = 738.25, 8640.0, 12960.0
    steps = np.arange(0, int(days * DAY / dt) + 1) * dt
    couplings = [0.0]
    for t in steps:
        if t >= couplings[-1] + interval:
            couplings.append(float(t))
    t_c = np.array(couplings)
    rows = [0.0]
    for t in steps[1:]:
        if t >= rows[-1] // row_every * row_every + row_every:
            rows.append(float(t))
    t_r = np.array(rows)
    latest = np.searchsorted(t_c, t_r, side="left") - 1  # a coupling at t_r is after the row
    latest[0] = 0
    k = 2e-9
    eps_c = np.power((n + 1.0) * k * t_c, 1.0 / (n + 1.0))
    return {"time_s": t_r, "strain": eps_c[latest], "coupling_time_s": t_c[latest]}


@pytest.mark.parametrize("n", [0.4, 1.0])
def test_exact_level_times_recover_the_law_and_first_row_times_do_not(n):
    run = coupled_run(n)
    t, eps, t_c = run["time_s"], run["strain"], run["coupling_time_s"]
    exact = spiers_summary(t, eps, initial_strain=0.0, level_times=t_c)
    lagged = spiers_summary(t, eps, initial_strain=0.0)
    assert exact["level_times"] == "coupling" and lagged["level_times"] == "first_row"
    for key in ("spiers_n", "spiers_n_late", "spiers_n_eps_le_0.05", "local_n_late"):
        assert exact[key] == pytest.approx(n, abs=1e-6), key
    assert exact["spiers_r"] == pytest.approx(1.0, abs=1e-12)
    # the first-row times lag their couplings by up to one row interval (here 0.15 day
    # against couplings 0.1 day apart): n comes out 0.008-0.015 low, the local exponent of
    # the last third 0.02-0.03 low
    assert lagged["spiers_n"] < n - 0.005
    assert lagged["local_n_late"] < n - 0.01
    assert lagged["spiers_r"] < exact["spiers_r"]


def test_unknown_level_times_fall_back_to_the_first_row():
    run = coupled_run(0.5, days=5.0)
    t, eps, t_c = run["time_s"], run["strain"], run["coupling_time_s"]
    t_lag, e_lag = strain_levels(t, eps)
    t_nan, e_nan = strain_levels(t, eps, np.full(t.size, np.nan))
    np.testing.assert_array_equal(t_nan, t_lag)
    np.testing.assert_array_equal(e_nan, e_lag)
    # a run resumed from an old checkpoint: the early rows do not know their coupling
    half = t_c.copy()
    half[: t.size // 2] = np.nan
    t_mix, _ = strain_levels(t, eps, half)
    t_exact, _ = strain_levels(t, eps, t_c)
    late = t_mix > t[t.size // 2]
    np.testing.assert_array_equal(t_mix[late], t_exact[late])
    assert spiers_summary(t, eps, 0.0, level_times=half)["level_times"] == "mixed"
    assert np.all(t_exact <= t_lag) and np.any(t_exact < t_lag)


def test_level_times_are_checked():
    run = coupled_run(0.5, days=2.0)
    t, eps = run["time_s"], run["strain"]
    with pytest.raises(ValueError, match="not be later than their row"):
        strain_levels(t, eps, t + 1.0)
    with pytest.raises(ValueError, match="length of t"):
        strain_levels(t, eps, t[:-1])
    with pytest.raises(ValueError, match=">= 0"):
        strain_levels(t, eps, -np.ones(t.size))


@pytest.mark.parametrize(("n_true", "n_apparent"), [(0.5, 0.192), (1.5, 0.650)])
def test_a_finite_initial_contact_lowers_the_whole_run_exponent(n_true, n_apparent):
    """The 2D bracket's ends (n = 0.5 dissolution-limited, 1.5 diffusion-limited) for a
    contact that starts at ε₀ = d₀/2R = 0.045 (the grain-on-plate runs) and grows to ε = 0.11
    in 30 days, fitted like a run: the pure Spiers law gives n = 0.19 and 0.65, below the
    bracket, with r > 0.999; the finite-contact law gives n back (docs/grain_on_plate.md)."""
    t = np.arange(1, 301) * 0.1 * DAY
    eps0, m = 0.045, n_true + 1.0
    k = ((0.11 + eps0) ** m - eps0**m) / (m * t[-1])
    summary = spiers_summary(t, offset_history(n_true, k, eps0, t), initial_strain=eps0)
    assert summary["spiers_n"] == pytest.approx(n_apparent, abs=0.005)
    assert summary["spiers_r"] > 0.999
    assert summary["spiers_offset_n"] == pytest.approx(n_true, abs=1e-3)


@pytest.mark.parametrize("n_true", [0.5, 1.5])
def test_finite_contact_fit_takes_the_runs_own_initial_contact(n_true):
    """A contact that starts wider than the ideal disc's (the discretised grain: 84.1 µm
    against 82.9 µm at R/80) and follows ε̇ = k (ε + ε₀)^{-n} from it: ε₀ measured from the
    first row's contact width gives n and ε₀ back; the nominal d₀/2R = 0.045 does not."""
    from pfdem.scenarios.grain_on_plate.geometry import (
        depth_for_contact_width,
        initial_contact_strain,
    )

    radius, nominal, eps0 = 100e-6, 0.045, 0.0464
    width0 = 2.0 * math.sqrt(2.0 * radius * (2 * radius * eps0) - (2 * radius * eps0) ** 2)
    assert depth_for_contact_width(radius, width0) == pytest.approx(2 * radius * eps0, rel=1e-12)
    measured = initial_contact_strain(radius, width0)
    assert measured == pytest.approx(eps0, rel=1e-12)
    t = np.arange(1, 101) * 0.1 * DAY  # 10 days, couplings every 0.1 day
    m = n_true + 1.0
    k = ((0.057 + eps0) ** m - eps0**m) / (m * t[-1])  # to ε = 0.057, the R/80 run at 16
    summary = spiers_summary(
        t, offset_history(n_true, k, eps0, t), initial_strain=measured, nominal_strain=nominal
    )
    assert summary["spiers_offset_eps0"] == pytest.approx(eps0, rel=1e-12)
    assert summary["spiers_offset_n"] == pytest.approx(n_true, abs=1e-3)
    assert summary["spiers_offset_r"] > 0.999999
    assert summary["spiers_offset_nominal_eps0"] == nominal
    # an ε₀ 0.0014 (3 %) too small makes n 2 % too small (by 0.010 and 0.030)
    assert summary["spiers_offset_nominal_n"] < n_true * (1.0 - 0.015)
    with pytest.raises(ValueError, match="contact width"):
        depth_for_contact_width(radius, 2.5 * radius)
