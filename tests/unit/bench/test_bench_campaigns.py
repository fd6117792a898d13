"""The §3 campaign benchmarks: out of the default run, and the quick (tiny campaign) plumbing."""

from __future__ import annotations

import json

from pfdem.bench import OPT_IN, benchmark_names, summary_line
from pfdem.bench.campaigns import CAMPAIGN_BUDGETS_S, _campaign_file, _tiny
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


def test_quick_campaign_benchmark_through_the_cli(capsys):
    code = main(["bench", "--only", "grain_on_plate_regime_map", "--quick", "--json"])
    assert code == 0
    result = json.loads(capsys.readouterr().out)["benchmarks"]["grain_on_plate_regime_map"]
    assert result["cases"] == result["cases_completed"] == 2 and result["all_cases_completed"]
    assert result["passed"] is None and result["budget_s"] == 7200.0
    assert 0 < result["wall_time_s"] < result["budget_s"]
    assert result["ratio"] == result["wall_time_s"] / 7200.0
    assert "grain_on_plate_regime_map:" in summary_line("grain_on_plate_regime_map", result)
