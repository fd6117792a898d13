"""The packing's DEM VTK series is written while the run goes: a run that crashes keeps the
series up to its last snapshot, and its resume continues it into the series an uninterrupted
run writes (no duplicates, times increasing, every .pvd valid)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import pfdem
from pfdem.cli import main
from pfdem.io.run_data import read_snapshot
from pfdem.io.run_folder import RunFolder
from pfdem.io.vtk_series import pvd_entries
from pfdem.scenarios.packing.scenario import Packing

OVERRIDES = [
    "run.end_time_s=17280",
    "output.snapshot_interval_s=4320",
    "output.checkpoint_interval_s=8640",
    "output.vtk=true",
    "output.figures=false",
    "output.progress=false",
]
SERIES = ("snapshots", "dem_bodies", "dem_contacts")
CRASH_STEP = 14


def series_of(out: Path) -> dict[str, list[tuple[float, str]]]:
    """Every series' .pvd entries, checked against the netCDF snapshots and the files."""
    folder = RunFolder(out)
    times = [read_snapshot(p).time_s for p in folder.snapshot_paths()]
    found = {}
    for series in SERIES:
        entries = pvd_entries(out / "fields" / f"{series}.pvd")
        assert [t for t, _ in entries] == times, series  # one per snapshot, in order
        assert len({f for _, f in entries}) == len(entries), series
        for _, name in entries:
            assert (out / "fields" / name).is_file(), name
        found[series] = entries
    assert np.all(np.diff(times) > 0)
    return found


def test_a_crashed_run_keeps_its_series_and_its_resume_continues_it(
    examples_dir, tmp_path, monkeypatch, caplog
):
    config = examples_dir / "packing.toml"
    reference = series_of(pfdem.run(config, tmp_path / "ref", OVERRIDES).out_dir)
    assert len(reference["dem_bodies"]) == 5 and reference["dem_bodies"][-1][0] == 17280.0

    original = Packing.after_step

    def crash(self: Packing) -> None:
        original(self)
        if self.model.steps == CRASH_STEP:
            raise KeyboardInterrupt("simulated crash")

    monkeypatch.setattr(Packing, "after_step", crash)
    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        pfdem.run(config, cut, OVERRIDES)
    monkeypatch.setattr(Packing, "after_step", original)

    at_crash = series_of(cut)
    checkpointed = RunFolder(cut).read_checkpoint()["driver"]["snapshot_index"]
    assert len(at_crash["dem_bodies"]) > checkpointed  # the resume must rewrite the later ones
    assert at_crash == {k: v[: len(at_crash[k])] for k, v in reference.items()}
    assert main(["plot", str(cut)]) == 0  # the partial run is drawn from what it has
    assert any("PARTIAL: run interrupted" in r.message for r in caplog.records)
    figures = {p.name for p in (cut / "figures").iterdir()}
    assert {"axial_strain.png", "packing.png", "movie.gif"} <= figures

    pfdem.api.resume(cut, progress=False)
    assert series_of(cut) == reference
    ref_vtu = (tmp_path / "ref" / "fields" / "dem_contacts_0004.vtu").read_bytes()
    assert (cut / "fields" / "dem_contacts_0004.vtu").read_bytes() == ref_vtu
