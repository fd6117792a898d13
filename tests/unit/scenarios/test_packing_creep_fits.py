"""Packing creep fits: the Spiers law recovered from a staircase series whose strain levels
are timed by their couplings (``coupling_time_s``), and the lagged first-row fallback."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.scenarios.packing.creep_fits import creep_fits

INTERVAL_S = 8640.0


def staircase(n: float, k: float, couplings: int, row_interval_s: float):  # type: ignore[no-untyped-def]
    """Rows every ``row_interval_s`` of a run coupled every :data:`INTERVAL_S`, whose strain
    ε = ((n+1) k t)^{1/(n+1)} is set at each coupling time t_c and repeated by the rows until
    the next (as the packing's piston position): (t, ε, coupling_time_s) of the rows."""
    t = np.arange(0.0, couplings * INTERVAL_S, row_interval_s)
    t_c = np.floor(t / INTERVAL_S * (1 + 1e-12)) * INTERVAL_S  # the latest coupling
    eps = ((n + 1.0) * k * t_c) ** (1.0 / (n + 1.0))
    return t, eps, t_c


@pytest.mark.parametrize("n", [0.0, 0.5, 2.0])
def test_coupling_times_recover_the_law_and_first_rows_do_not(n):
    # 12 couplings, rows 0.7 coupling intervals apart: a level's first row lags its coupling
    # by 0-0.7 intervals
    t, eps, t_c = staircase(n, 1e-7, 12, 0.7 * INTERVAL_S)
    fits = creep_fits(t, eps, t_c)
    assert fits["level_times"] == "coupling"
    assert fits["spiers_n"] == pytest.approx(n, abs=1e-6)
    assert fits["spiers_r2"] == pytest.approx(1.0, abs=1e-9)
    assert fits["spiers_n_late"] == pytest.approx(n, abs=1e-5)
    assert fits["spiers_offset_free_n"] == pytest.approx(n, abs=1e-3)
    if n > 0:  # with n = 0 the offset leaves ε(t) = k t: ε₀ is not identifiable
        assert fits["spiers_offset_free_eps0"] == pytest.approx(0.0, abs=1e-3 * eps[-1])
    assert fits["spiers_points"] == fits["strain_levels"] == 11  # t = 0 dropped
    # the same series without the column (a folder written before it): each level at its
    # first row, up to 0.7 intervals late, and the exponent off by more than 0.05 (measured:
    # 0.058, 0.10, 0.24 low for n = 0, 0.5, 2)
    lagged = creep_fits(t, eps, None)
    assert lagged["level_times"] == "first_row" and lagged["spiers_points"] == 11
    assert abs(lagged["spiers_n"] - n) > 0.05
    # every row of the staircase lags the law by up to one interval: a smaller exponent
    assert fits["spiers_n_every_row"] < n - 0.05


def test_rows_without_a_coupling_time_fall_back_to_their_first_row():
    """A run resumed from a checkpoint written before the column: NaN in its early rows."""
    t, eps, t_c = staircase(0.5, 1e-7, 20, 0.4 * INTERVAL_S)
    partial = np.where(t < 10 * INTERVAL_S, np.nan, t_c)
    fits = creep_fits(t, eps, partial)
    assert fits["level_times"] == "mixed"
    exact, lagged = creep_fits(t, eps, t_c), creep_fits(t, eps, None)
    assert exact["spiers_n"] != fits["spiers_n"] != lagged["spiers_n"]
    assert creep_fits(t, eps, np.full(t.shape, np.nan)) == lagged


def test_too_few_levels_and_bad_level_times():
    t, eps, t_c = staircase(0.5, 1e-7, 4, INTERVAL_S)
    fits = creep_fits(t, eps, t_c)
    assert "spiers_n" not in fits and fits["strain_levels"] == 3
    late = t_c + 2 * INTERVAL_S  # a level set after its own row
    assert "not be later than their row" in creep_fits(t, eps, late)["spiers_error"]


def test_a_packing_strain_that_does_not_grow_gives_an_error_key_not_a_crash():
    t, eps, _ = staircase(0.5, 1e-7, 12, 0.5 * INTERVAL_S)
    shrinking = eps[-1] * (t[-1] / np.maximum(t, t[2])) ** 1e-3  # falls a little with time
    fits = creep_fits(t, shrinking, None)
    assert "does not grow" in fits["spiers_error"]
    assert "spiers_n" not in fits
