"""What a user gets out: snapshots that concatenate along a CF time coordinate, a ParaView
index of the VTK series, figures of partial runs that say so, mapping overrides in the API,
and calibrate's help and per-point misses."""

from __future__ import annotations

import math
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
import xarray as xr

import pfdem
from pfdem.cli import main
from pfdem.io.run_folder import RunFolder
from pfdem.scenarios.planar_front import SCENARIO as PLANAR_FRONT

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SMALL = [
    "run.end_time_s=172800",
    "planar_front.length_cells=48",
    "output.snapshot_interval_s=43200",
    "output.progress=false",
]


def _pvd(out: Path) -> list[tuple[float, str]]:
    root = ElementTree.parse(out / "fields" / "snapshots.pvd").getroot()
    return [(float(d.get("timestep", "nan")), d.get("file", "")) for d in root.iter("DataSet")]


def test_snapshots_concatenate_along_cf_time_and_pvd_indexes_them(tmp_path):
    out = pfdem.run(EXAMPLES / "planar_front.toml", tmp_path / "r", SMALL).out_dir
    paths = RunFolder(out).snapshot_paths()
    with xr.open_mfdataset(paths, data_vars="all") as ds:
        assert ds["eta"].dims[0] == "time" and ds.sizes["time"] == len(paths) == 5
        times = ds["time"].values
        assert ds["time"].attrs["standard_name"] == "time" and ds["time"].attrs["units"] == "s"
        assert ds.attrs["Conventions"].startswith("CF-")
    each = []
    for path in paths:
        with xr.open_dataset(path) as one:
            each.append(one.attrs["time_s"])
    np.testing.assert_array_equal(times, each)
    assert np.all(np.diff(times) > 0) and times[-1] == pytest.approx(172800.0)
    entries = _pvd(out)
    assert [f for _, f in entries] == [p.with_suffix(".vti").name for p in paths]
    np.testing.assert_allclose([t for t, _ in entries], times, rtol=1e-12)
    assert all((out / "fields" / f).is_file() for _, f in entries)


def test_resumed_run_keeps_one_pvd_entry_per_snapshot(tmp_path, monkeypatch):
    original = PLANAR_FRONT.after_step

    def crash(self) -> None:
        original(self)
        if self.model.steps == 40:
            raise KeyboardInterrupt

    monkeypatch.setattr(PLANAR_FRONT, "after_step", crash)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        pfdem.run(EXAMPLES / "planar_front.toml", out, [*SMALL, "output.figures=false"])
    monkeypatch.setattr(PLANAR_FRONT, "after_step", original)
    pfdem.api.resume(out, progress=False)
    times = [t for t, _ in _pvd(out)]
    assert times == sorted(times) and len(times) == len(RunFolder(out).snapshot_paths())


def test_plot_of_an_interrupted_run_draws_the_series_so_far(tmp_path, monkeypatch, caplog):
    original = PLANAR_FRONT.after_step

    def crash(self) -> None:
        original(self)
        if self.model.steps == 40:
            raise KeyboardInterrupt

    monkeypatch.setattr(PLANAR_FRONT, "after_step", crash)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        pfdem.run(
            EXAMPLES / "planar_front.toml",
            out,
            [*SMALL, "output.figures=false", "output.checkpoint_interval_s=8640"],
        )
    assert not (out / "summary.json").exists()
    assert main(["plot", str(out)]) == 0
    assert (out / "figures" / "front_position.png").is_file()
    assert any("PARTIAL: run interrupted, series up to t =" in r.message for r in caplog.records)


def test_plot_of_a_killed_run_says_it_stopped(tmp_path, caplog):
    from pfdem.plots.run_figures import partial_note

    out = pfdem.run(EXAMPLES / "planar_front.toml", tmp_path / "r", SMALL).out_dir
    folder = RunFolder(out)
    assert partial_note(folder) is None
    (out / "summary.json").unlink()  # what kill -9 leaves: meta.json says running
    folder.update_meta(status="running")
    assert "stopped without finishing" in str(partial_note(folder))


def test_run_takes_overrides_as_mapping_or_list(tmp_path):
    as_list = pfdem.run(EXAMPLES / "planar_front.toml", tmp_path / "a", SMALL)
    mapping = {
        "run.end_time_s": 172800,
        "planar_front.length_cells": 48,
        "output.snapshot_interval_s": 43200.0,
        "output.progress": False,
    }
    as_mapping = pfdem.run(EXAMPLES / "planar_front.toml", tmp_path / "b", mapping)
    assert as_mapping.summary["front_speed_m_per_s"] == as_list.summary["front_speed_m_per_s"]
    assert (tmp_path / "a" / "config.toml").read_text() == (
        tmp_path / "b" / "config.toml"
    ).read_text()
    with pytest.raises(pfdem.config.ConfigError, match="list of strings or a mapping"):
        pfdem.run(EXAMPLES / "planar_front.toml", tmp_path / "c", "run.end_time_s=1")


def test_calibrate_help_prints_percent_signs_once(capsys):
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    text = capsys.readouterr().out
    assert "75 %" in text and "%%" not in text and "--tolerance" in text


def test_calibration_reports_each_data_point_miss():
    from pfdem.calibration.data import RateData
    from pfdem.calibration.search import CalibrationResult, SimulatedPoint

    points = [
        SimulatedPoint(1e-18, 0.1, p, 1e-20 * p, 0.9, "") for p in (1e8, 2e8, 4e8)
    ]  # the model: rate = 1e-20 P
    result = CalibrationResult(1e-18, 0.1, 0.0, True, 2, "power", {}, [1e8, 2e8, 4e8], 0.01)
    result.points = points
    data = RateData(np.array([1e8, 3e8, 8e8]), np.array([1e-12, 3.3e-12, 8e-12]), "d")
    misses = result.data_misses(data)
    assert [m["model_rate_m_per_s"] for m in misses] == pytest.approx([1e-12, 3e-12, 8e-12])
    assert misses[1]["log_ratio_model_to_measured"] == pytest.approx(math.log(3 / 3.3))
