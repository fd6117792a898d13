"""Campaign engine on a local process pool: records, resume, errors, a real killed worker."""

from __future__ import annotations

import csv
import json
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from pfdem.campaigns.engine import run_campaign
from pfdem.campaigns.executors import ProcessPoolExecutor
from pfdem.campaigns.records import read_status
from pfdem.campaigns.spec import CampaignSpec, campaign_from_mapping
from pfdem.campaigns.testing import identity_resolve, synthetic_case


@pytest.fixture(scope="module")
def pool() -> Iterator[ProcessPoolExecutor]:
    """One two-worker pool for the module (spawning workers is the slow part)."""
    with ProcessPoolExecutor(2, threads_per_worker=1) as executor:
        yield executor


def _spec(synthetic: dict[str, Any] | None = None, xs: list[float] | None = None) -> CampaignSpec:
    return campaign_from_mapping(
        {
            "campaign": {
                "name": "synthetic",
                "base": {"synthetic": {"x": 1.0, "a": 2.0, "b": 1.0, **(synthetic or {})}},
                "quantity": "y",
            },
            "axes": {"synthetic.x": xs or [0.5, 1.0, 2.0, 3.0]},
            "theory": {"factors": {"synthetic.x": 1.0}},
        }
    )


def _run(spec: CampaignSpec, out: Path, executor: ProcessPoolExecutor, **kw: Any) -> Any:
    kw.setdefault("figures", False)
    return run_campaign(
        spec, out, executor, case_fn=synthetic_case, resolve=identity_resolve, progress=False, **kw
    )


def _csv(out: Path) -> list[dict[str, str]]:
    with (out / "campaign.csv").open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def test_campaign_writes_records_csv_fits_and_figures(
    tmp_path: Path, pool: ProcessPoolExecutor
) -> None:
    result = _run(_spec({"report_numba": True}), tmp_path, pool, figures=True)
    assert result.ok and [r["name"] for r in result.records] == ["default", "x=0.5", "x=2", "x=3"]
    rows = _csv(tmp_path)
    assert [row["case"] for row in rows] == ["default", "x=0.5", "x=2", "x=3"]
    assert {row["status"] for row in rows} == {"completed"}
    assert [float(row["synthetic.x"]) for row in rows] == [1.0, 0.5, 2.0, 3.0]
    assert all(float(row["wall_time_s"]) >= 0.0 for row in rows)
    # threads = cores / workers, set before numba was imported in the worker
    assert {row["numba_threads"] for row in rows} == {"1"}
    assert {row["numba_num_threads_env"] for row in rows} == {"1"}
    fits = json.loads((tmp_path / "fits.json").read_text())
    series = fits["axes"]["synthetic.x"]["series"][0]
    assert series["x"] == [0.5, 1.0, 2.0, 3.0]
    assert series["fits"]["proportional"]["params"]["a"] == pytest.approx(2.0)
    assert fits["theory"]["alpha"] == pytest.approx(2.0)
    assert fits["theory"]["max_relative_error"] == pytest.approx(0.0, abs=1e-12)
    assert (tmp_path / "figures" / "y_vs_x.png").is_file()
    assert (tmp_path / "figures" / "sim_vs_theory.pdf").is_file()
    for name in ("default", "x=0.5", "x=2", "x=3"):
        assert (tmp_path / "cases" / name / "ran.txt").is_file()


def test_rerun_skips_completed_and_reruns_changed_cases(
    tmp_path: Path, pool: ProcessPoolExecutor
) -> None:
    first = _run(_spec(), tmp_path, pool)
    again = _run(_spec(), tmp_path, pool)
    assert sorted(again.skipped) == sorted(r["name"] for r in first.records)
    assert [r["attempts"] for r in again.records] == [1, 1, 1, 1]
    # a new axis value runs alone; a changed base (config hash) re-runs everything
    wider = _run(_spec(xs=[0.5, 1.0, 2.0, 3.0, 4.0]), tmp_path, pool)
    assert sorted(wider.skipped) == ["default", "x=0.5", "x=2", "x=3"]
    assert wider.record("x=4")["status"] == "completed"
    changed = _run(_spec({"a": 3.0}), tmp_path, pool)
    assert changed.skipped == []
    assert changed.record("x=2")["summary"]["y"] == pytest.approx(6.0)
    assert changed.record("x=2")["attempts"] == 2


def test_a_raising_case_is_recorded_and_the_others_go_on(
    tmp_path: Path, pool: ProcessPoolExecutor
) -> None:
    result = _run(_spec({"fail_when_x": 2.0}), tmp_path, pool)
    assert not result.ok
    failed = result.record("x=2")
    assert failed["status"] == "failed"
    assert "RuntimeError: synthetic failure at x = 2.0" in failed["error"]
    assert "Traceback" in failed["traceback"]
    assert all(r["status"] == "completed" for r in result.records if r["name"] != "x=2")
    row = next(r for r in _csv(tmp_path) if r["case"] == "x=2")
    assert row["status"] == "failed" and "synthetic failure" in row["error"]
    # the fits use the completed cases only
    fits = json.loads((tmp_path / "fits.json").read_text())
    assert fits["not_used"] == ["x=2"]
    again = _run(_spec({"fail_when_x": 2.0}), tmp_path, pool)
    assert sorted(again.skipped) == ["default", "x=0.5", "x=3"]
    assert again.record("x=2")["attempts"] == 2


def test_unfinished_or_unreadable_status_is_rerun(
    tmp_path: Path, pool: ProcessPoolExecutor
) -> None:
    _run(_spec(), tmp_path, pool)
    status = tmp_path / "status" / "x=2.json"
    record = read_status(status)
    assert record is not None
    status.write_text(json.dumps({**record, "status": "running"}))  # as if interrupted
    (tmp_path / "status" / "x=3.json").write_text('{"name": "x=3", "sta')  # torn write
    (tmp_path / "cases" / "x=2" / "partial.nc").write_text("stale")
    again = _run(_spec(), tmp_path, pool)
    assert sorted(again.skipped) == ["default", "x=0.5"]
    assert again.ok
    assert not (tmp_path / "cases" / "x=2" / "partial.nc").exists()  # stale output removed


def test_invalid_case_config_is_recorded_without_running(
    tmp_path: Path, pool: ProcessPoolExecutor
) -> None:
    def strict(mapping: dict[str, Any]) -> dict[str, Any]:
        if mapping["synthetic"]["x"] > 2.5:
            raise ValueError("synthetic.x = 3 is out of range: allowed <= 2.5")
        return identity_resolve(mapping)

    result = run_campaign(
        _spec(),
        tmp_path,
        pool,
        case_fn=synthetic_case,
        resolve=strict,
        progress=False,
        figures=False,
    )
    bad = result.record("x=3")
    assert bad["status"] == "failed" and "invalid config" in bad["error"]
    assert bad["attempts"] == 0 and not (tmp_path / "cases" / "x=3").exists()
    assert result.count("completed") == 3


def test_killed_worker_does_not_stop_or_corrupt_the_campaign(tmp_path: Path) -> None:
    flag = tmp_path / "kill-while-this-exists"
    flag.write_text("")
    spec = _spec(
        {"kill_when_x": 2.0, "kill_flag": str(flag), "sleep_s": 0.8, "kill_after_s": 0.2},
        xs=[0.5, 1.0, 2.0, 3.0, 4.0],
    )
    out = tmp_path / "campaign"
    with ProcessPoolExecutor(2, threads_per_worker=1) as executor:
        result = _run(spec, out, executor)
        killed = result.record("x=2")
        assert killed["status"] == "failed"
        assert "WorkerLostError" in killed["error"]
        assert sorted(r["name"] for r in result.records if r["status"] == "completed") == [
            "default",
            "x=0.5",
            "x=3",
            "x=4",
        ]
        # the case sharing the pool when it broke was re-run alone and completed
        assert max(r["attempts"] for r in result.records) == 2
        for path in (out / "status").glob("*.json"):
            assert read_status(path) is not None  # every record is whole JSON
        rows = _csv(out)
        assert len(rows) == 5 and next(r for r in rows if r["case"] == "x=2")["status"] == "failed"

        flag.unlink()  # the crash is gone: a re-run finishes the campaign
        again = _run(spec, out, executor)
    assert again.ok
    assert again.skipped == ["default", "x=0.5", "x=3", "x=4"]
    assert again.record("x=2")["summary"]["y"] == pytest.approx(4.0)


def test_a_deleted_case_folder_is_rerun(tmp_path: Path, pool: ProcessPoolExecutor) -> None:
    _run(_spec(), tmp_path, pool)
    shutil.rmtree(tmp_path / "cases" / "x=2")
    (tmp_path / "cases" / "x=3").mkdir(exist_ok=True)
    for child in (tmp_path / "cases" / "x=3").iterdir():
        child.unlink()  # emptied: nothing of the run is left either
    again = _run(_spec(), tmp_path, pool)
    assert sorted(again.skipped) == ["default", "x=0.5"]
    assert again.ok and again.record("x=2")["attempts"] == 2
    assert (tmp_path / "cases" / "x=2" / "ran.txt").is_file()
    assert (tmp_path / "cases" / "x=3" / "ran.txt").is_file()
