"""Packing creep fits: the Spiers law recovered from the coupling rows of a staircase series."""

from __future__ import annotations

import numpy as np
import pytest

from pfdem.scenarios.packing.creep_fits import creep_fits


def staircase(n: float, k: float, interval_s: float, couplings: int, rows_per_coupling: int):  # type: ignore[no-untyped-def]
    """Rows of a run whose strain ε = ((n+1) k t)^{1/(n+1)} is set at each coupling time and
    repeated by the rows until the next (as the packing's piston position)."""
    t_c = interval_s * np.arange(couplings)
    eps_c = ((n + 1.0) * k * t_c) ** (1.0 / (n + 1.0))
    sub = np.arange(rows_per_coupling) / rows_per_coupling
    t = (t_c[:, None] + interval_s * sub[None, :]).ravel()
    eps = np.repeat(eps_c, rows_per_coupling)
    count = np.repeat(np.arange(1, couplings + 1, dtype=float), rows_per_coupling)
    return t, eps, count


@pytest.mark.parametrize("n", [0.0, 0.5, 2.0])
def test_the_law_is_recovered_on_the_coupling_rows(n):
    t, eps, count = staircase(n, 1e-7, 8640.0, 40, 8)
    fits = creep_fits(t, eps, count)
    assert fits["spiers_n"] == pytest.approx(n, abs=1e-6)
    assert fits["spiers_r2"] == pytest.approx(1.0, abs=1e-9)
    assert fits["spiers_n_late"] == pytest.approx(n, abs=1e-5)
    assert fits["spiers_points"] == 39  # t = 0 dropped
    # every row of the staircase lags the law by up to one interval: a smaller exponent
    assert fits["spiers_n_every_row"] < n - 0.01


def test_series_without_a_couplings_column_fit_every_row():
    t, eps, _ = staircase(0.5, 1e-7, 8640.0, 20, 4)
    fits = creep_fits(t, eps, None)
    assert fits["spiers_n"] == fits["spiers_n_every_row"]
    assert creep_fits(t[:3], eps[:3], None) == {}  # too few points: no fit


def test_a_packing_strain_that_does_not_grow_gives_an_error_key_not_a_crash():
    t, eps, count = staircase(0.5, 1e-7, 8640.0, 12, 2)
    shrinking = eps[-1] * (t[-1] / np.maximum(t, t[2])) ** 1e-3  # falls a little with time
    fits = creep_fits(t, shrinking, count)
    assert "does not grow" in fits["spiers_error"]
    assert "spiers_n" not in fits
