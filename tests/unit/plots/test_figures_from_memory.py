"""The figures a run draws from memory at its end are those ``pfdem plot DIR`` draws from the
folder alone: same files, same bytes, from the same data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pfdem
import pfdem.plots.run_figures as run_figures
from pfdem.driver.simulation import Simulation
from pfdem.io.run_data import RunRecord, Snapshot, read_run_record
from pfdem.io.run_folder import RunFolder

EXAMPLES = Path(__file__).resolve().parents[3] / "examples"
CASES = {
    "planar_front": [
        "run.end_time_s=172800",
        "planar_front.length_cells=48",
        "output.snapshot_interval_s=43200",
    ],
    "indentation": ["run.end_time_s=5400", "output.snapshot_interval_s=1800", "output.vtk=false"],
    "grain_on_plate": ["run.end_time_s=43200", "output.vtk=false"],
    "packing": ["run.end_time_s=17280", "output.snapshot_interval_s=8640", "output.vtk=false"],
}


def _assert_same_attrs(a, b):  # type: ignore[no-untyped-def]
    assert sorted(a) == sorted(b)
    for name in a:  # the packing's DEM state is stored as array attributes
        np.testing.assert_array_equal(np.asarray(a[name]), np.asarray(b[name]), err_msg=name)


def _assert_same_snapshot(a: Snapshot, b: Snapshot) -> None:
    assert a.time_s == b.time_s
    _assert_same_attrs(a.attrs, b.attrs)
    for ours, theirs in ((a.coords, b.coords), (a.fields, b.fields)):
        assert list(ours) == list(theirs)
        for name in ours:
            np.testing.assert_array_equal(ours[name], theirs[name], err_msg=name)


def _assert_same_record(a: RunRecord, b: RunRecord) -> None:
    assert a.scenario == b.scenario
    assert a.summary == b.summary
    assert list(a.series) == list(b.series)
    for name in a.series:
        np.testing.assert_array_equal(a.series[name], b.series[name], err_msg=name)
    _assert_same_snapshot(a.first_snapshot, b.first_snapshot)
    _assert_same_snapshot(a.last_snapshot, b.last_snapshot)
    assert len(a.frames) == len(b.frames)
    for ours, theirs in zip(a.frames, b.frames, strict=True):
        _assert_same_snapshot(ours, theirs)


@pytest.mark.parametrize("scenario", list(CASES))
def test_figures_from_memory_equal_figures_from_the_folder(tmp_path, monkeypatch, scenario):
    records: list[RunRecord | None] = []
    run_record = Simulation.run_record

    def keep(self, summary):
        record = run_record(self, summary)
        records.append(record)
        return record

    def no_reading(folder):
        raise AssertionError("the figures at the end of a run re-read the run folder")

    monkeypatch.setattr(Simulation, "run_record", keep)
    monkeypatch.setattr(run_figures, "read_run_record", no_reading)
    overrides = [*CASES[scenario], "output.progress=false"]
    out = pfdem.run(EXAMPLES / f"{scenario}.toml", tmp_path / "run", overrides).out_dir
    monkeypatch.undo()
    figures = sorted((out / "figures").iterdir())
    from_memory = {path.name: path.read_bytes() for path in figures}
    assert from_memory and records[0] is not None

    written = run_figures.redraw_run(out)
    assert sorted(p.name for p in written) == sorted(from_memory)
    for path in written:
        assert path.read_bytes() == from_memory[path.name], path.name
    frame = getattr(run_figures.figure_module(scenario), "figure_frame", None)
    from_folder = read_run_record(RunFolder(out), frame)
    _assert_same_record(records[0], from_folder)
    if scenario == "packing":  # the movie's frames: every snapshot, reduced
        assert len(from_folder.frames) == len(RunFolder(out).snapshot_paths()) == 3
