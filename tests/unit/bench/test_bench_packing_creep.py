"""``pfdem bench --only packing_creep``: the quick variant runs the machinery end to end."""

from __future__ import annotations

import pfdem.bench as bench
from pfdem.bench.packing_creep import CREEP_BUDGET_S, packing_creep_benchmark


def test_packing_creep_is_opt_in_and_reports_its_budget_ratio():
    assert "packing_creep" in bench.SLOW and "packing_creep" not in bench.benchmark_names()
    result = packing_creep_benchmark(quick=True)
    assert result["passed"] is None and result["quick"]
    assert result["strain_reached"] and result["axial_strain"] >= 0.002
    assert "stop_axial_strain" in result["stop_reason"]
    assert result["ratio"] == result["value"] / CREEP_BUDGET_S
    assert result["couplings"] >= 2 and result["cells"] > 10_000
    assert result["simulated_time_s"] < 43200.0  # stopped by the strain, not the end time
