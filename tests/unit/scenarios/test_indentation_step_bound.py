"""The indentation scenario bounds the step of the accuracy-chosen schemes by its evacuation
period (the steering resets the well at most once per step); the explicit run is untouched."""

from __future__ import annotations

import math

import pytest

import pfdem
from pfdem.config import load_config
from pfdem.phasefield.model import LADDER_RATIO
from pfdem.scenarios.indentation.scenario import STEPS_PER_EVACUATION, Indentation

SHORT = [
    "run.end_time_s=21600",
    "output.figures=false",
    "output.vtk=false",
    "output.progress=false",
]


def test_the_bound_is_the_evacuation_period(examples_dir):
    scenario = Indentation(load_config(examples_dir / "indentation.toml"))
    assert scenario.step_bound() == scenario.evacuation_period / STEPS_PER_EVACUATION
    scenario.evacuation_period *= 0.5  # steered: the bound follows
    assert scenario.step_bound() == scenario.evacuation_period / STEPS_PER_EVACUATION


def test_semi_implicit_steps_stay_within_the_steered_period(examples_dir, tmp_path, monkeypatch):
    """Every step within the period, or the explicit step where the steered period is
    shorter; on the ladder; and longer than the explicit step where the period allows."""
    overrides = [*SHORT, "numerics.allen_cahn_scheme=semi_implicit"]
    config = load_config(examples_dir / "indentation.toml", overrides)
    checked: list[tuple[float, float, float]] = []  # step, max(bound, floor), ladder base
    before_step = Indentation.before_step

    def record(self, dt):  # type: ignore[no-untyped-def]
        # bound 0: the floor, the explicit scheme's ladder step for this state
        floor = self.model.suggest_dt(0.0)
        checked.append((dt, max(self.step_bound(), floor), self.model.dt_ref))
        before_step(self, dt)

    monkeypatch.setattr(Indentation, "before_step", record)
    summary = pfdem.run(config, tmp_path / "run").summary
    assert summary["status"] == "completed" and len(checked) == summary["steps"]
    assert config.numerics.dt_max_s is None  # no hand-set cap
    for dt, bound, dt_ref in checked[:-1]:  # the last step is shortened to meet the end time
        assert dt <= bound * (1 + 1e-12)
        rung = round(math.log(dt / dt_ref, LADDER_RATIO))
        assert dt == pytest.approx(dt_ref * LADDER_RATIO**rung, rel=1e-12)
    explicit = Indentation(load_config(examples_dir / "indentation.toml", SHORT))
    assert max(dt for dt, _, _ in checked) > 2 * explicit.model.suggest_dt()
