"""The §3 campaign benchmarks: out of the default run, the quick (tiny campaign) plumbing, and
the kept, resumable campaign folder."""

from __future__ import annotations

import json

import pytest

from pfdem.bench import OPT_IN, benchmark_names, resolve_names, summary_line
from pfdem.bench.campaigns import (
    CAMPAIGN_BUDGETS_S,
    DEFAULT_OUT,
    _campaign_file,
    _tiny,
    campaign_folder,
)
from pfdem.campaigns import load_campaign
from pfdem.campaigns.spec import build_cases, resolve_config
from pfdem.cli import main

NAMES = ("grain_on_plate_precipitation_campaign", "grain_on_plate_regime_map")


def test_campaign_benchmarks_run_only_when_named():
    assert set(NAMES) <= OPT_IN
    assert not set(NAMES) & set(benchmark_names())
    assert set(NAMES) <= set(benchmark_names(include_slow=True))
    for name in CAMPAIGN_BUDGETS_S:
        assert _campaign_file(name).is_file()


def test_tiny_regime_map_is_two_short_cases_of_the_same_campaign():
    spec = load_campaign(_campaign_file("grain_on_plate_regimes"))
    cases = build_cases(_tiny(spec), resolve_config)
    assert len(cases) == 2 and len(build_cases(spec, resolve_config)) == 48
    for case in cases:
        assert resolve_config(case.config)["run"]["end_time_s"] == 8640.0


def _bench(capsys, *args):
    code = main(["bench", "--only", "grain_on_plate_regime_map", "--quick", "--json", *args])
    assert code == 0
    return json.loads(capsys.readouterr().out)["benchmarks"]["grain_on_plate_regime_map"]


def test_quick_campaign_benchmark_keeps_its_folder_and_resumes(capsys, tmp_path):
    result = _bench(capsys, "--out", str(tmp_path))
    assert result["cases"] == result["cases_completed"] == 2 and result["all_cases_completed"]
    assert result["passed"] is None and result["budget_s"] == 7200.0
    assert 0 < result["wall_time_s"] < result["budget_s"]
    assert result["ratio"] == result["wall_time_s"] / 7200.0
    assert "grain_on_plate_regime_map:" in summary_line("grain_on_plate_regime_map", result)
    # the timed cases are kept, as `pfdem sweep --out` writes them
    folder = tmp_path / "grain_on_plate_regimes_quick"
    assert result["out_dir"] == str(folder.resolve())
    assert (folder / "campaign.csv").is_file()
    cases = sorted(p.name for p in (folder / "cases").iterdir())
    assert len(cases) == 2
    for case in cases:
        assert (folder / "cases" / case / "summary.json").is_file()
    assert result["timing"] == "from scratch" and result["from_scratch"]
    assert result["cases_reused"] == 0 and result["cases_run"] == 2
    first_summary = (folder / "cases" / cases[0] / "summary.json").read_text()

    # a second call reuses both cases, runs none, and says the time is a resume's
    again = _bench(capsys, "--out", str(tmp_path))
    assert again["cases_reused"] == 2 and again["cases_run"] == 0 and not again["from_scratch"]
    assert again["timing"] == "resume: 2 of 2 cases reused, 0 run"
    assert "resume" in again["unit"] and again["passed"] is None and again["target"] is None
    assert again["cases_wall_time_s"] == pytest.approx(result["cases_wall_time_s"])
    assert (folder / "cases" / cases[0] / "summary.json").read_text() == first_summary

    # --fresh empties the folder: every case runs again
    fresh = _bench(capsys, "--out", str(tmp_path), "--fresh")
    assert fresh["timing"] == "from scratch" and fresh["cases_run"] == 2


def test_campaign_folder_defaults_and_options_checked(capsys):
    assert campaign_folder("grain_on_plate_regimes") == DEFAULT_OUT / "grain_on_plate_regimes"
    assert campaign_folder("x", "d", quick=True).name == "x_quick"
    with pytest.raises(ValueError, match="--out and --fresh apply to"):
        resolve_names(["dem_step"], campaign_options=True)
    assert main(["bench", "--only", "dem_step", "--fresh"]) == 2
    assert "--out and --fresh apply to" in capsys.readouterr().err
