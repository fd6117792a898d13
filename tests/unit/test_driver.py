"""The driver: run folder contents, NaN stop, checkpoint/resume after a real kill."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import pfdem
from pfdem.driver.simulation import SimulationDivergedError
from pfdem.io.run_folder import RunFolder

SMALL = [
    "run.end_time_s=172800",
    "planar_front.length_cells=48",
    "output.figures=false",
    "output.progress=false",
]


def test_run_folder_contents(examples_dir, tmp_path):
    result = pfdem.run(
        examples_dir / "planar_front.toml", tmp_path / "r", [*SMALL[:-2], "output.progress=false"]
    )
    out = result.out_dir
    for name in ("config.toml", "meta.json", "summary.json", "series.csv", "checkpoint.npz"):
        assert (out / name).is_file(), name
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "completed" and meta["seed"] == 0 and meta["pfdem_version"]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["front_speed_m_per_s"] > 0
    assert summary["mass_balance_relative_error"] < 1e-12
    series = RunFolder(out).read_series()
    assert {"time_s", "front_position_m", "mass_balance_error"} <= set(series)
    assert series["time_s"][-1] == pytest.approx(172800.0)
    with xr.open_dataset(RunFolder(out).snapshot_paths()[-1]) as ds:
        assert ds["c"].attrs["units"] == "mol/m^3"
        assert ds.attrs["time_s"] == pytest.approx(172800.0)
    assert list((out / "fields").glob("*.vti"))
    assert (out / "figures" / "front_position.png").is_file()


def test_blow_up_stops_with_message_and_keeps_checkpoint(examples_dir, tmp_path, monkeypatch):
    from pfdem.phasefield.model import PhaseFieldModel

    # Force steps 8x past the explicit stability limit: the state must blow up and be caught.
    monkeypatch.setattr(PhaseFieldModel, "suggest_dt", lambda self, bound=None: 8.0 * self.dt_ref)
    out = tmp_path / "bad"
    with pytest.raises(SimulationDivergedError, match="unstable|non-finite"):
        pfdem.run(
            examples_dir / "planar_front.toml",
            out,
            [*SMALL, "run.end_time_s=2592000", "planar_front.length_cells=200"],
        )
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "failed" and "SimulationDivergedError" in meta["error"]
    state = RunFolder(out).read_checkpoint()
    assert np.isfinite(state["model.eta"]).all()


def _series(path: Path) -> dict[str, np.ndarray]:
    return RunFolder(path).read_series()


def test_resume_after_kill_matches_uninterrupted(examples_dir, tmp_path):
    overrides = [
        "run.end_time_s=864000",
        "planar_front.length_cells=400",
        "planar_front.width_cells=40",
        "output.checkpoint_interval_s=8640",
        "output.snapshot_interval_s=432000",
        "output.vtk=false",
        "output.figures=false",
    ]
    reference = pfdem.run(
        examples_dir / "planar_front.toml", tmp_path / "ref", overrides, progress=False
    )
    out = tmp_path / "killed"
    # Each step pauses 2 ms (the results do not change): the run's writer thread gets the
    # interpreter between the numba kernels, so checkpoints reach the disk well before the
    # end, whatever the machine's load (latest-wins writes skip the ones it cannot keep up
    # with, so without the pause the first one after t = 0 may come just before the end).
    slow_steps = (
        "import sys, time\n"
        "from pfdem.driver.simulation import Simulation\n"
        "check = Simulation.check_state\n"
        "def paused(self):\n"
        "    time.sleep(0.002)\n"
        "    check(self)\n"
        "Simulation.check_state = paused\n"
        "from pfdem.cli import main\n"
        "sys.exit(main(sys.argv[1:]))\n"
    )
    cmd = [
        sys.executable,
        "-c",
        slow_steps,
        "run",
        str(examples_dir / "planar_front.toml"),
        "--out",
        str(out),
        "--no-progress",
    ]
    for o in overrides:
        cmd += ["--set", o]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"run exited early: {proc.stderr.read().decode()}")  # type: ignore[union-attr]
        if (out / "series.csv").exists() and len((out / "series.csv").read_text().splitlines()) > 6:
            break
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "summary.json").exists(), "run finished before it could be killed"
    killed_at = RunFolder(out).read_checkpoint()["model.time"]
    assert killed_at > 0
    resumed = pfdem.api.resume(out, progress=False)
    assert resumed.summary["status"] == "completed"
    ref, res = _series(tmp_path / "ref"), _series(out)
    assert set(ref) == set(res)
    for key in ref:
        np.testing.assert_array_equal(res[key], ref[key], err_msg=key)
    for key in ("front_speed_m_per_s", "steps", "end_time_s"):
        assert resumed.summary[key] == reference.summary[key]
    with (
        xr.open_dataset(RunFolder(out).snapshot_paths()[-1]) as a,
        xr.open_dataset(RunFolder(tmp_path / "ref").snapshot_paths()[-1]) as b,
    ):
        np.testing.assert_array_equal(a["eta"].values, b["eta"].values)


def test_checkpoint_rows_table_and_the_earlier_json_rows_load_the_same(examples_dir, tmp_path):
    """The checkpoint holds the series rows as one float table (``driver.series``); a
    checkpoint of an earlier version, with the rows as JSON in ``driver["rows"]``, loads to
    the same rows, and a row lacking a column reads as NaN there (series.csv writes both
    alike)."""
    from pfdem.config import load_config
    from pfdem.driver.runner import _simulation, build_scenario
    from pfdem.driver.simulation import SERIES_KEY

    out = tmp_path / "run"
    pfdem.run(examples_dir / "planar_front.toml", out, SMALL)
    series_time = list(RunFolder(out).read_series()["time_s"])
    state = RunFolder(out).read_checkpoint()
    assert SERIES_KEY in state and "rows" not in state["driver"]
    table = np.asarray(state[SERIES_KEY])
    assert table.shape == (len(series_time), len(state["driver"]["series_columns"]))
    config = load_config(examples_dir / "planar_front.toml", SMALL)

    def loaded(checkpoint: dict) -> list[dict[str, float]]:
        scenario = build_scenario(config)
        sim = _simulation(config, scenario, RunFolder(out), False)
        sim.load_state_dict(checkpoint)
        return sim.rows

    rows = loaded(dict(state, driver=dict(state["driver"])))
    assert [r["time_s"] for r in rows] == series_time
    earlier = {k: v for k, v in state.items() if k != SERIES_KEY}
    earlier["driver"] = {k: v for k, v in state["driver"].items() if k != "series_columns"} | {
        "rows": [dict(r) for r in rows]
    }
    del earlier["driver"]["rows"][0]["time_s"]  # a column the earliest row lacks
    old = loaded(earlier)
    assert old[1:] == rows[1:] and "time_s" not in old[0]
    sim = _simulation(config, build_scenario(config), RunFolder(out), False)
    sim.rows = old
    columns, again = sim.state_dict()["driver"]["series_columns"], sim.state_dict()[SERIES_KEY]
    assert np.isnan(again[0, columns.index("time_s")])
    original = state["driver"]["series_columns"]
    for name in original:  # the columns in order of appearance, as series.csv has them
        np.testing.assert_array_equal(
            again[1:, columns.index(name)], table[1:, original.index(name)], err_msg=name
        )


def _checkpoints_written(examples_dir, out, overrides, monkeypatch) -> int:
    from pfdem.driver.simulation import Simulation

    written: list[float] = []
    write = Simulation.write_checkpoint

    def counted(self: Simulation) -> None:
        written.append(self.scenario.time_s)
        write(self)

    monkeypatch.setattr(Simulation, "write_checkpoint", counted)
    pfdem.run(examples_dir / "planar_front.toml", out, [*SMALL, *overrides], progress=False)
    return len(written)


def test_the_default_checkpoint_schedule_is_thinned_by_wall_time(
    examples_dir, tmp_path, monkeypatch
):
    import pfdem.driver.runner as runner

    monkeypatch.setattr(runner, "CHECKPOINT_MIN_WALL_S", 0.0)
    every = _checkpoints_written(examples_dir, tmp_path / "every", [], monkeypatch)
    assert every >= 21  # end_time/20: the first, 20 scheduled (the last one with the end)
    monkeypatch.setattr(runner, "CHECKPOINT_MIN_WALL_S", 1e9)
    assert _checkpoints_written(examples_dir, tmp_path / "thinned", [], monkeypatch) == 2
    chosen = ["output.checkpoint_interval_s=8640"]  # end_time/20, chosen: kept exactly
    assert _checkpoints_written(examples_dir, tmp_path / "chosen", chosen, monkeypatch) == every
    last = [
        RunFolder(tmp_path / name).read_checkpoint()["model.time"] for name in ("every", "thinned")
    ]
    assert last[0] == last[1]  # the last checkpoint is the run's end either way
