"""Shared test fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
INDENTATION = EXAMPLES / "indentation.toml"
INDENTATION_SHORT = [
    "run.end_time_s=5400",
    "output.snapshot_interval_s=1800",
    "output.vtk=false",
    "output.progress=false",
]
"""A 1.5 h indentation run with four snapshots (the figure tests' quick run)."""
PLANAR_FRONT = EXAMPLES / "planar_front.toml"
PLANAR_FRONT_SHORT = [
    "run.end_time_s=172800",
    "planar_front.length_cells=48",
    "output.snapshot_interval_s=43200",
    "output.vtk=false",
    "output.progress=false",
]
"""A 2-day planar front on 48 cells with 4 snapshots: the quick run of the driver, figure and
run-process tests."""


@pytest.fixture
def examples_dir() -> Path:
    return EXAMPLES


def crash_and_resume(scenario_cls, config, overrides, out, monkeypatch, crash_step):
    """Run ``config`` uninterrupted into ``out/ref``; run it again into ``out/cut`` with a
    crash after step ``crash_step`` (an exception out of ``after_step``), resume that run,
    assert both series are identical, and return the two results (reference, resumed)."""
    import numpy as np

    import pfdem
    from pfdem.io.run_folder import RunFolder

    reference = pfdem.run(config, out / "ref", overrides)
    original = scenario_cls.after_step

    def crash(self) -> None:
        original(self)
        if self.model.steps == crash_step:
            raise KeyboardInterrupt("simulated crash")

    monkeypatch.setattr(scenario_cls, "after_step", crash)
    with pytest.raises(KeyboardInterrupt):
        pfdem.run(config, out / "cut", overrides)
    monkeypatch.setattr(scenario_cls, "after_step", original)
    resumed = pfdem.api.resume(out / "cut", progress=False)
    ref, res = RunFolder(out / "ref").read_series(), RunFolder(out / "cut").read_series()
    assert set(ref) == set(res)
    for key in ref:
        np.testing.assert_array_equal(res[key], ref[key], err_msg=key)
    return reference, resumed
