"""Results are never lost or mislabelled: occupied folders, --force, the run lock, resume
checks against the checkpoint, restarts before the first checkpoint, orphan temporary files
and file permissions."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pfdem
from pfdem.cli import main
from pfdem.io.lock import LOCK_FILE, RunFolderBusyError, RunFolderLock
from pfdem.io.run_folder import RunFolder
from pfdem.scenarios.planar_front import SCENARIO as PLANAR_FRONT

SMALL = [
    "run.end_time_s=172800",
    "planar_front.length_cells=48",
    "output.figures=false",
    "output.progress=false",
]


def _run_args(examples_dir: Path, out: Path, *extra: str) -> list[str]:
    args = ["run", str(examples_dir / "planar_front.toml"), "--out", str(out), "--no-progress"]
    for o in SMALL:
        args += ["--set", o]
    return [*args, *extra]


def _interrupted_run(examples_dir: Path, out: Path, monkeypatch, at_step: int = 30) -> None:
    """A run stopped by Ctrl-C after ``at_step`` steps (checkpoints every 8640 s)."""
    original = PLANAR_FRONT.after_step

    def crash(self) -> None:
        original(self)
        if self.model.steps == at_step:
            raise KeyboardInterrupt("simulated Ctrl-C")

    monkeypatch.setattr(PLANAR_FRONT, "after_step", crash)
    with pytest.raises(KeyboardInterrupt):
        pfdem.run(
            examples_dir / "planar_front.toml",
            out,
            [*SMALL, "output.checkpoint_interval_s=8640"],
        )
    monkeypatch.setattr(PLANAR_FRONT, "after_step", original)


def test_occupied_folder_is_refused_naming_its_files(examples_dir, tmp_path, capsys):
    out = tmp_path / "r"
    assert main(_run_args(examples_dir, out)) == 0
    summary_before = (out / "summary.json").read_text()
    capsys.readouterr()
    assert main(_run_args(examples_dir, out, "--set", "planar_front.tilt=0.2")) == 2
    err = capsys.readouterr().err
    assert "holds another run" in err and "summary.json" in err and "meta.json" in err
    assert "--force" in err
    assert (out / "summary.json").read_text() == summary_before


def test_force_replaces_the_run_but_keeps_other_files(examples_dir, tmp_path):
    out = tmp_path / "r"
    pfdem.run(examples_dir / "planar_front.toml", out, [*SMALL, "output.snapshot_interval_s=8640"])
    many = len(RunFolder(out).snapshot_paths())
    (out / "notes.txt").write_text("mine\n")
    assert main(_run_args(examples_dir, out, "--force")) == 0
    assert len(RunFolder(out).snapshot_paths()) < many, "old snapshots must not mix in"
    assert (out / "notes.txt").read_text() == "mine\n"
    assert RunFolder(out).read_series()["time_s"][-1] == pytest.approx(172800.0)


def test_force_keeps_old_results_when_the_new_run_cannot_be_built(
    examples_dir, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "r"
    pfdem.run(examples_dir / "planar_front.toml", out, SMALL)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}

    def no_memory(self, config):
        raise MemoryError("simulated allocation failure")

    monkeypatch.setattr(PLANAR_FRONT, "__init__", no_memory)
    with pytest.raises(MemoryError):
        pfdem.run(examples_dir / "planar_front.toml", out, SMALL, force=True)
    after = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert after == before
    # An invalid config is refused before anything is touched, too.
    monkeypatch.undo()
    assert main(_run_args(examples_dir, out, "--force", "--set", "planar_front.tilt=50")) == 2
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


def test_refused_new_folder_is_not_left_behind(examples_dir, tmp_path):
    out = tmp_path / "a" / "b"
    assert main(_run_args(examples_dir, out, "--set", "planar_front.tilt=50")) == 2
    assert not (tmp_path / "a").exists()


def test_locked_folder_is_refused_with_the_holders_pid(examples_dir, tmp_path, capsys):
    out = tmp_path / "r"
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\n"
            "from pfdem.io.lock import RunFolderLock\n"
            f"RunFolderLock({str(out)!r}).acquire()\n"
            "print('locked', flush=True)\n"
            "time.sleep(60)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        assert main(_run_args(examples_dir, out)) == 2
        err = capsys.readouterr().err
        assert f"pid {holder.pid}" in err and "another pfdem run" in err
        assert main(["run", "--resume", str(out)]) == 2
        assert f"pid {holder.pid}" in capsys.readouterr().err
    finally:
        holder.kill()  # SIGKILL: the OS must release the lock
        holder.wait()
    assert main(_run_args(examples_dir, out)) == 0


def test_lock_is_exclusive_and_released_on_exit(tmp_path):
    with RunFolderLock(tmp_path / "f") as lock:
        assert lock.held and (tmp_path / "f" / LOCK_FILE).is_file()
        with pytest.raises(RunFolderBusyError, match=f"pid {os.getpid()}"):
            RunFolderLock(tmp_path / "f").acquire()
    assert not (tmp_path / "f" / LOCK_FILE).exists()
    with pytest.raises(ValueError), RunFolderLock(tmp_path / "f"):
        raise ValueError("any exit releases it")
    RunFolderLock(tmp_path / "f").acquire()


def test_resume_refuses_an_edited_physical_key_naming_it(
    examples_dir, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "cut"
    _interrupted_run(examples_dir, out, monkeypatch)
    toml = (out / "config.toml").read_text()
    assert "tilt = 0.1" in toml
    (out / "config.toml").write_text(toml.replace("tilt = 0.1", "tilt = 0.2"))
    assert main(["run", "--resume", str(out)]) == 2
    err = capsys.readouterr().err
    assert "planar_front.tilt: 0.1 -> 0.2" in err and "may not change mid-run" in err
    assert json.loads((out / "meta.json").read_text())["status"] == "interrupted"


def test_resume_set_changes_only_safe_keys_and_records_them(
    examples_dir, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "cut"
    _interrupted_run(examples_dir, out, monkeypatch)
    assert main(["run", "--resume", str(out), "--set", "chemistry.k_diss=0.9"]) == 2
    err = capsys.readouterr().err
    assert "chemistry.k_diss is not" in err and "run.end_time_s" in err
    # Hand-edited output interval (safe) plus a later end time through --set.
    toml = (out / "config.toml").read_text()
    (out / "config.toml").write_text(
        toml.replace("[output]\n", "[output]\nseries_interval_s = 4320.0\n")
    )
    code = main(["run", "--resume", str(out), "--no-progress", "--set", "run.end_time_s=259200"])
    assert code == 0, capsys.readouterr().err
    meta = json.loads((out / "meta.json").read_text())
    changes = {k: v for entry in meta["resume_changes"] for k, v in entry["changes"].items()}
    assert changes["run.end_time_s"] == {"from": 172800.0, "to": 259200.0}
    assert changes["output.series_interval_s"] == {"from": None, "to": 4320.0}
    assert meta["status"] == "completed"
    assert "end_time_s = 259200.0" in (out / "config.toml").read_text()
    assert RunFolder(out).read_series()["time_s"][-1] == pytest.approx(259200.0)


def test_resume_cannot_move_the_end_before_the_checkpoint(
    examples_dir, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "cut"
    _interrupted_run(examples_dir, out, monkeypatch)
    assert main(["run", "--resume", str(out), "--set", "run.end_time_s=1"]) == 2
    assert "may only be moved later" in capsys.readouterr().err


def test_resume_before_first_checkpoint_restarts_from_config(examples_dir, tmp_path, capsys):
    reference = pfdem.run(examples_dir / "planar_front.toml", tmp_path / "ref", SMALL)
    out = tmp_path / "early"
    out.mkdir()
    # What a run killed during its set-up leaves: config.toml and meta.json, nothing else,
    # plus a half-written temporary file.
    (out / "config.toml").write_text((tmp_path / "ref" / "config.toml").read_text())
    (out / "meta.json").write_text(json.dumps({"status": "running", "seed": 0}))
    (out / ".series.csv.1a2b3c4d.tmp").write_text("time_s\n0.0\n")
    assert main(["run", "--resume", str(out), "--no-progress"]) == 0
    assert "restarted" in json.loads((out / "meta.json").read_text())
    assert not list(out.glob(".*.tmp"))
    np.testing.assert_array_equal(
        RunFolder(out).read_series()["front_position_m"],
        RunFolder(tmp_path / "ref").read_series()["front_position_m"],
    )
    assert json.loads((out / "summary.json").read_text())["steps"] == reference.summary["steps"]


def test_resume_of_missing_or_foreign_folder_is_exit_2(tmp_path, capsys):
    assert main(["run", "--resume", str(tmp_path / "nope")]) == 2
    assert str(tmp_path / "nope") in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main(["run", "--resume", str(tmp_path / "empty")]) == 2
    assert "no config.toml" in capsys.readouterr().err


def test_orphan_tmp_files_are_removed_at_resume(examples_dir, tmp_path, monkeypatch):
    out = tmp_path / "cut"
    _interrupted_run(examples_dir, out, monkeypatch)
    orphans = [out / ".checkpoint.npz.deadbeef.tmp", out / "fields" / ".snapshot_0009.nc.ab.tmp"]
    for path in orphans:
        path.write_bytes(b"half")
    assert pfdem.api.resume(out, progress=False).summary["status"] == "completed"
    assert not any(p.exists() for p in orphans)


def test_output_files_get_the_umask_default_permissions(examples_dir, tmp_path):
    old = os.umask(0o027)
    try:
        out = pfdem.run(
            examples_dir / "planar_front.toml",
            tmp_path / "r",
            [*SMALL[:2], "output.progress=false"],
        ).out_dir
    finally:
        os.umask(old)
    files = [p for p in out.rglob("*") if p.is_file()]
    assert {p.suffix for p in files} >= {".toml", ".json", ".csv", ".npz", ".nc", ".vti", ".png"}
    modes = {p.relative_to(out).as_posix(): p.stat().st_mode & 0o777 for p in files}
    assert set(modes.values()) == {0o640}, modes


def test_finished_run_resumes_only_to_a_later_end_without_duplicate_snapshots(
    examples_dir, tmp_path, capsys
):
    import xarray as xr

    out = tmp_path / "done"
    pfdem.run(examples_dir / "planar_front.toml", out, SMALL)
    assert main(["run", "--resume", str(out)]) == 2
    assert "holds a finished run" in capsys.readouterr().err
    assert json.loads((out / "summary.json").read_text())["status"] == "completed"
    code = main(["run", "--resume", str(out), "--no-progress", "--set", "run.end_time_s=259200"])
    assert code == 0, capsys.readouterr().err
    times = []
    for path in RunFolder(out).snapshot_paths():
        with xr.open_dataset(path) as ds:
            times.append(ds.attrs["time_s"])
    assert np.all(np.diff(times) > 0), times
    assert times[-1] == pytest.approx(259200.0)


def test_series_rows_of_an_older_version_get_nan_in_a_new_column(tmp_path):
    """A run resumed from a checkpoint of a version that recorded fewer columns writes every
    column, NaN where an old row has none (the fits then fall back, e.g. coupling_time_s)."""
    folder = RunFolder(tmp_path)
    folder.write_series(
        [{"time_s": 0.0, "strain": 0.0}, {"time_s": 1.0, "strain": 0.1, "coupling_time_s": 0.5}]
    )
    series = folder.read_series()
    assert list(series) == ["time_s", "strain", "coupling_time_s"]
    assert np.isnan(series["coupling_time_s"][0]) and series["coupling_time_s"][1] == 0.5
