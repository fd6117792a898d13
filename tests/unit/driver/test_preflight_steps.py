"""The step-count preflight bounds the steps by the scheme's own largest step."""

from __future__ import annotations

import math

import pytest

from pfdem.config import ConfigError, load_config
from pfdem.driver.preflight import check_steps
from pfdem.scenarios import scenario_class


def _scenario(examples_dir, *overrides: str):
    config = load_config(examples_dir / "planar_front.toml", list(overrides))
    return config, scenario_class(config.run.scenario)(config)


def _steps_needed(config, scenario) -> int:
    end = scenario.scaling.time_to_internal(config.run.end_time_s)
    return math.ceil(end / scenario.model.largest_dt)


def test_imex_runs_are_bounded_by_their_own_largest_step(examples_dir):
    explicit_steps = _steps_needed(*_scenario(examples_dir))
    imex_steps = _steps_needed(*_scenario(examples_dir, "numerics.allen_cahn_scheme='imex_rk2'"))
    assert imex_steps < explicit_steps  # imex_rk2 may step past the explicit limit
    allowed = f"run.max_steps={(imex_steps + explicit_steps) // 2}"
    check_steps(*_scenario(examples_dir, "numerics.allen_cahn_scheme='imex_rk2'", allowed))
    with pytest.raises(ConfigError, match="explicit stability limit"):
        check_steps(*_scenario(examples_dir, allowed))
