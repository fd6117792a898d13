"""The imex_bm7 benchmark reports every scheme's error and speed-up (quick mode)."""

from __future__ import annotations

import pytest

from pfdem.bench import benchmark_names, summary_line
from pfdem.bench.imex import EQUAL_ERROR_TOLERANCE, imex_bm7_benchmark


def test_imex_bm7_benchmark_compares_at_equal_error():
    assert "imex_bm7" in benchmark_names()
    result = imex_bm7_benchmark(quick=True)
    assert result["passed"] is None  # quick mode has no target
    for row in result["rows"]:
        assert row["error_ratio"] <= 1.0 + EQUAL_ERROR_TOLERANCE
        assert row["error_ratio"] == pytest.approx(row["sbdf2_l2"] / row["explicit_l2"])
        # one solve per step at twice the step: half the steps of imex_rk2 (where not capped)
        assert row["sbdf2_steps"] < row["strict_sbdf2_steps"] == row["imex_rk2_steps"]
        assert row["speedup"] > 0.0 and row["imex_rk2_speedup"] > 0.0
    finest = result["rows"][-1]  # nx = 96 is pre-asymptotic (interface 1.8 cells)
    assert finest["nx"] == 192
    assert finest["sbdf2_steps"] == finest["imex_rk2_steps"] // 2
    assert finest["strict_sbdf2_l2"] <= finest["explicit_l2"]
    assert result["ratio"] == min(row["speedup"] for row in result["rows"])
    assert result["ratio"] == pytest.approx(result["baseline"] / result["value"])
    assert "imex_bm7" in summary_line("imex_bm7", result)
