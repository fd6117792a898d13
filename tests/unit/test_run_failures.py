"""A run that fails says so everywhere: exit 4 (diverged) or 2 (a path that cannot be
written), meta.json ``failed`` with the cause, summary.json stating it, the last good
checkpoint kept."""

from __future__ import annotations

import errno
import json
from pathlib import Path

import numpy as np

from pfdem.cli import main
from pfdem.io.run_folder import RunFolder

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SMALL = ["run.end_time_s=172800", "planar_front.length_cells=48", "output.figures=false"]


def _argv(example: str, out: Path, overrides: list[str]) -> list[str]:
    argv = ["run", str(EXAMPLES / f"{example}.toml"), "--out", str(out), "--no-progress"]
    for o in overrides:
        argv += ["--set", o]
    return argv


def test_diverging_run_is_exit_4_with_failed_meta_and_summary(tmp_path, monkeypatch, capsys):
    from pfdem.phasefield.model import PhaseFieldModel

    monkeypatch.setattr(
        PhaseFieldModel, "suggest_dt", lambda self, bound=None, max_abs_tilt=None: 8.0 * self.dt_ref
    )
    out = tmp_path / "bad"
    overrides = ["run.end_time_s=2592000", "planar_front.length_cells=200", "output.figures=false"]
    assert main(_argv("planar_front", out, overrides)) == 4
    err = capsys.readouterr().err
    assert "the run failed" in err and "numerics.stability_safety" in err
    meta = json.loads((out / "meta.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert meta["status"] == summary["status"] == "failed"
    assert "SimulationDivergedError" in meta["error"] == summary["error"]
    assert summary["last_checkpoint_time_s"] is not None
    assert summary["failed_at_time_s"] >= summary["last_checkpoint_time_s"]
    assert np.isfinite(RunFolder(out).read_checkpoint()["model.eta"]).all()


def test_solid_activity_overflow_reaching_the_kernel_is_exit_4(tmp_path, capsys):
    out = tmp_path / "gop"
    # 1 MN on one grain: the contact pressure makes exp(P V_m / RT) overflow.
    overrides = ["grain_on_plate.force_n=1e6", "output.figures=false", "output.vtk=false"]
    assert main(_argv("grain_on_plate", out, overrides)) == 4
    err = capsys.readouterr().err
    assert "solid activity a_s" in err and "overflowed" in err and "lower the load" in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "failed" and "a_s" in summary["error"]
    assert json.loads((out / "meta.json").read_text())["status"] == "failed"


def test_full_disk_during_the_run_is_exit_2_naming_the_path(tmp_path, monkeypatch, capsys):
    original = RunFolder.write_series

    def full(self, rows):
        # every series write after the first row's: a queued one may be dropped for a later
        # one (latest-wins writes), the last one never is
        if len(rows) > 1:
            target = str(self.path / "series.csv")
            raise OSError(errno.ENOSPC, "No space left on device", target)
        original(self, rows)

    monkeypatch.setattr(RunFolder, "write_series", full)
    out = tmp_path / "full"
    assert main(_argv("planar_front", out, [*SMALL, "output.checkpoint_interval_s=8640"])) == 2
    err = capsys.readouterr().err
    assert f"cannot use {out / 'series.csv'}: No space left on device" in err
    meta = json.loads((out / "meta.json").read_text())
    assert meta["status"] == "failed" and "No space left" in meta["error"]


def test_read_only_folder_is_exit_2_naming_the_path(tmp_path, monkeypatch, capsys):
    import pfdem.io.atomic as atomic

    def read_only(target):
        raise OSError(errno.EROFS, "Read-only file system", str(target))

    monkeypatch.setattr(atomic, "_new_tmp_file", read_only)
    out = tmp_path / "ro"
    assert main(_argv("planar_front", out, SMALL)) == 2
    err = capsys.readouterr().err
    assert "Read-only file system" in err and str(out) in err
