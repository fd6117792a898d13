"""``main_job_vs_issue_era``: the ratio of alternated rounds, the issue-era code extracted
from the repository's history (or a skip without it), opt-in."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import pfdem.bench as bench
from pfdem.bench.issue_era import ISSUE_ERA_COMMIT, era_result, extract_issue_era
from pfdem.bench.startup import repository_root

ROOT = repository_root()


def test_the_result_is_the_median_of_the_rounds_ratios() -> None:
    walls = {"this": [1.0, 2.0, 1.5], "era": [3.2, 5.0, 4.2]}  # 3.2, 2.5, 2.8 per round
    rates = {"this": [2.8e-11] * 3, "era": [2.8e-11] * 3}
    result = era_result(walls, rates)
    assert result["value"] == pytest.approx(2.8) and result["passed"] is False
    assert result["ratio_of_bests"] == pytest.approx(3.2)
    assert result["this_rates_m_per_s"] == [2.8e-11]
    walls["era"] = [3.3, 6.2, 4.6]  # 3.3, 3.1, 3.07
    assert era_result(walls, rates)["passed"] is True


def test_it_is_opt_in() -> None:
    assert "main_job_vs_issue_era" not in bench.benchmark_names()
    assert "main_job_vs_issue_era" in bench.resolve_names(["main_job_vs_issue_era"])


def test_without_the_history_there_is_nothing_to_extract(tmp_path: Path) -> None:
    assert extract_issue_era(tmp_path, tmp_path) is None  # not a git checkout


def test_the_issue_era_code_is_extracted_from_the_history(tmp_path: Path) -> None:
    known = subprocess.run(
        ["git", "-C", str(ROOT), "cat-file", "-e", f"{ISSUE_ERA_COMMIT}^{{commit}}"],
        capture_output=True,
        check=False,
    )
    if known.returncode != 0:
        pytest.skip(f"no git history with {ISSUE_ERA_COMMIT} (a shallow clone or an install)")
    tree = extract_issue_era(ROOT, tmp_path)
    assert tree is not None
    assert (tree / "src" / "pfdem" / "cli.py").exists()
    assert (tree / "examples" / "indentation.toml").exists()
