"""``pfdem bench --peers``: a missing peer is skipped, not failed; tiny comparisons when the
``pfdem[peers]`` extra is installed (CI does not install it: those tests skip)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import pfdem.bench as bench
from pfdem.bench import peer_models, peers
from pfdem.cli import main


def test_peers_are_not_in_the_default_bench() -> None:
    assert "peers" not in bench.benchmark_names()


def test_missing_peers_are_reported_as_skipped(monkeypatch, capsys) -> None:
    monkeypatch.setattr(peers, "import_peer", lambda name: None)
    code = main(["bench", "--peers", "--quick", "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)["benchmarks"]
    assert list(result) == ["peers"]
    report = result["peers"]
    for part in ("bm7", "stiff_diffusion", "coupled"):
        for name in ("fipy", "py-pde"):
            assert "not installed" in report[part][name]["skipped"]
    assert report["passed"] is None
    assert math.isnan(report["ratio"])  # nothing to compare


def test_alternate_ratio_stops_when_stable() -> None:
    timing = peers.alternate_ratio(lambda: sum(range(2000)), lambda: sum(range(2000)))
    assert 3 <= timing["pairs"] <= peers.MAX_PAIRS
    assert timing["ratio"] > 0 and math.isfinite(timing["spread"])
    assert timing["stable"] == (timing["spread"] <= peers.SPREAD_TARGET)


def test_tiny_comparison_with_the_installed_peers() -> None:
    fipy = pytest.importorskip("fipy")
    pde = pytest.importorskip("pde")
    ours = peer_models.stiff_pfdem(16, 3)
    reference = ours()
    # FiPy: the same finite volumes and implicit Euler: the same solution to round-off
    fipy_run = peer_models.stiff_fipy(fipy, 16, 3)
    assert np.max(np.abs(fipy_run() - reference)) < 1e-10
    timing = peers.alternate_ratio(ours, fipy_run, max_pairs=3)
    assert math.isfinite(timing["ratio"]) and timing["ratio"] > 0
    # py-pde: forward Euler of the same operator; BM7 at the same grid and step
    from pfdem.verification.pfhub_bm7 import l2_error

    bm7_run = peer_models.bm7_pypde(pde, 16, 0.25)
    assert bm7_run() == pytest.approx(l2_error(16, 0.25), rel=1e-6)
    timing = peers.alternate_ratio(lambda: l2_error(16, 0.25), bm7_run, max_pairs=3)
    assert math.isfinite(timing["ratio"]) and timing["ratio"] > 0


def test_imex_rows_against_pypde_state_both_errors_and_the_goal() -> None:
    pde = pytest.importorskip("pde")
    rows = peers.bm7_imex_rows(pde, quick=True, resolutions=[48])
    assert [row["nx"] for row in rows] == [48]
    for row in rows:
        assert row["pfdem_scheme"] == "sbdf2"
        assert row["pfdem_steps"] < row["peer_steps"]  # the larger, accuracy-based step
        assert row["pfdem_runs_per_sample"] >= 1
        assert row["error_ratio"] == pytest.approx(row["pfdem_l2"] / row["peer_l2"])
        assert row["goal"] == peers.IMEX_GOAL
        assert row["goal_met"] == (row["equal_error"] and row["ratio"] >= peers.IMEX_GOAL)
        assert math.isfinite(row["ratio"]) and row["ratio"] > 0


def test_samples_of_several_runs_are_reported_per_run() -> None:
    calls: list[int] = []
    peers._repeated(lambda: calls.append(1), 4)
    assert len(calls) == 4
    timing = {"ratio": 2.0, "ratios": [1.5, 2.0], "pfdem_best_s": 0.08, "spread": 0.1}
    per_run = peers._per_run(timing, 4)
    assert per_run == {"ratio": 8.0, "ratios": [6.0, 8.0], "pfdem_best_s": 0.02, "spread": 0.1}


def test_large_needs_a_peer_benchmark(capsys) -> None:
    assert main(["bench", "--large", "--only", "dem_step"]) == 2
    assert "--large applies to" in capsys.readouterr().err
    assert bench.resolve_names(["peer_stiff_diffusion"], large=True) == ["peer_stiff_diffusion"]


def test_stiff_diffusion_alone_reports_the_memory_floor(monkeypatch) -> None:
    monkeypatch.setattr(peers, "import_peer", lambda name: None)
    result = bench.run_benchmarks(["peer_stiff_diffusion"], quick=True, large=True)
    report = result["benchmarks"]["peer_stiff_diffusion"]
    assert report["large"] is True
    for n in report["sizes"]:
        floor = report["pfdem_floor"][str(n)]
        assert floor["step_over_floor"] == pytest.approx(floor["step_s"] / floor["floor_step_s"])
        assert floor["bytes_read_per_step"] > 0 and floor["copy_bandwidth_GB_per_s"] > 0
    assert "not installed" in report["fipy"]["skipped"]


def test_the_floors_of_the_peer_problems_need_no_peer() -> None:
    from pfdem.bench.floors import floors_of_peer_problems

    result = floors_of_peer_problems(quick=True)
    entries = [*result["bm7_explicit"].values(), result["coupled"]]
    assert [int(k) for k in result["bm7_explicit"]] == [16, 24, 32]
    for floor in entries:
        assert floor["floor_step_s"] == max(floor["memory_floor_s"], floor["arithmetic_floor_s"])
        assert floor["step_over_floor"] == pytest.approx(floor["step_s"] / floor["floor_step_s"])
        assert floor["step_over_floor"] > 0.5  # a step measured faster than its floor is a bug
    coupled = result["coupled"]
    assert 0 < coupled["solve_unknowns"] < coupled["cells"]  # the solve is restricted
    assert coupled["bytes_per_step"] > 5 * 8 * coupled["cells"]  # the factor is read too


def test_bm7_and_coupled_comparisons_report_the_floor_without_peers(monkeypatch) -> None:
    monkeypatch.setattr(peers, "import_peer", lambda name: None)
    bm7 = peers.bm7_comparison(quick=True)
    assert set(bm7["pfdem_floor"]) == {"16", "24", "32"}
    assert "not installed" in bm7["py-pde"]["skipped"]
    coupled = peers.coupled_comparison(quick=True)
    assert coupled["pfdem_floor"]["steps"] == 20
