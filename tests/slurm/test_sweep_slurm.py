"""``pfdem sweep --cluster slurm`` against a real one-node SLURM cluster (.ci/slurm_up.sh).

Same results as the process pool, a cancelled job costs nothing but time, a rerun submits no
job, and an interrupted sweep leaves no job behind.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from slurm_cluster import slurm, squeue_ids  # noqa: F401 -- slurm: the fixture

from pfdem.campaigns.cluster_options import ClusterOptions
from pfdem.campaigns.engine import CampaignResult, run_campaign
from pfdem.campaigns.records import read_status
from pfdem.campaigns.spec import campaign_from_mapping
from pfdem.campaigns.testing import identity_resolve, synthetic_case

pytestmark = [pytest.mark.slurm, pytest.mark.usefixtures("slurm")]

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "planar_front.toml"
CLUSTER = [
    "--cluster",
    "slurm",
    "--jobs",
    "2",
    "--cores",
    "1",
    "--memory",
    "1GB",
    "--walltime",
    "00:15:00",
    "--interface",
    "lo",
]


def _campaign(folder: Path, *overrides: str) -> Path:
    """Front speed vs tilt, 3 cases of about a second (the overrides of the shipped one)."""
    base = [
        "phase_field.interface_width_cells=10",
        "planar_front.length_cells=160",
        "output.vtk=false",
        "output.figures=false",
        *overrides,
    ]
    path = folder / "front.toml"
    path.write_text(
        "[campaign]\n"
        'name = "front"\n'
        f'base = "{EXAMPLE.as_posix()}"\n'
        'quantity = "front_speed_m_per_s"\n'
        f"overrides = {json.dumps(base)}\n"
        "[axes]\n"
        '"planar_front.tilt" = [0.05, 0.2]\n',
        encoding="utf-8",
    )
    return path


def _sweep(*args: str, timeout_s: float = 240) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "pfdem.cli", "sweep", *args, "--no-progress", "--no-figures"],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=False,
    )


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "campaign.csv").open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _same(a: str, b: str) -> bool:
    try:
        x, y = float(a), float(b)
    except ValueError:
        return a == b
    return math.isclose(x, y, rel_tol=1e-12, abs_tol=0.0) or x == y


def test_slurm_sweep_matches_the_process_pool_and_a_rerun_submits_nothing(
    tmp_path: Path,
) -> None:
    campaign = _campaign(tmp_path)
    pool = _sweep(str(campaign), "--out", str(tmp_path / "pool"), "--workers", "2")
    assert pool.returncode == 0, pool.stderr
    on_slurm = _sweep(str(campaign), "--out", str(tmp_path / "slurm"), *CLUSTER)
    assert on_slurm.returncode == 0, on_slurm.stderr
    assert not squeue_ids(), "jobs left after the campaign"

    expected, rows = _rows(tmp_path / "pool"), _rows(tmp_path / "slurm")
    assert (
        [r["case"] for r in rows]
        == [r["case"] for r in expected]
        == [
            "default",
            "tilt=0.05",
            "tilt=0.2",
        ]
    )
    assert rows[0].keys() == expected[0].keys()
    for row, ref in zip(rows, expected, strict=True):
        for column in ref:
            if column != "wall_time_s":
                assert _same(row[column], ref[column]), (row["case"], column)
    jobs = set()
    for path in (tmp_path / "slurm" / "status").iterdir():
        record = json.loads(path.read_text())
        assert record["executor"].startswith("slurm cluster: 2 job(s) x 1 case(s) x 1 thread")
        assert record["batch_job"]
        jobs.add(record["batch_job"])
    assert 1 <= len(jobs) <= 2  # a job took the second case only if it was up in time

    logs = sorted((tmp_path / "slurm" / "cluster-logs").iterdir())
    finished = {
        p.name: json.loads(p.read_text())["finished"]
        for p in (tmp_path / "slurm" / "status").iterdir()
    }
    again = _sweep(str(campaign), "--out", str(tmp_path / "slurm"), *CLUSTER)
    assert again.returncode == 0, again.stderr
    assert "3 completed (3 already done)" in again.stdout
    assert sorted((tmp_path / "slurm" / "cluster-logs").iterdir()) == logs  # no job submitted
    assert finished == {
        p.name: json.loads(p.read_text())["finished"]
        for p in (tmp_path / "slurm" / "status").iterdir()
    }


def _job_running(executor: Any, deadline: float) -> tuple[str, str]:
    """(job id, case key) of a case running on a job: wait for the scheduler to show one."""
    while time.monotonic() < deadline:
        workers = executor.client.scheduler_info()["workers"]
        for address, keys in executor.client.processing().items():
            if keys and address in workers:
                name = workers[address]["name"]
                job = executor.cluster.workers.get(name)
                if job is not None and job.job_id:
                    return str(job.job_id), str(keys[0])
        time.sleep(0.2)
    raise AssertionError("no case started on the SLURM cluster in time")


def test_a_cancelled_job_costs_a_rerun_of_its_case_and_nothing_else(tmp_path: Path) -> None:
    from pfdem.campaigns.jobqueue import JobQueueExecutor

    spec = campaign_from_mapping(
        {
            "campaign": {
                "name": "cancelled",
                "quantity": "y",
                "base": {"synthetic": {"x": 1.0, "a": 2.0, "b": 1.0, "sleep_s": 3.0}},
            },
            "axes": {"synthetic.x": [0.5, 2.0, 3.0, 4.0, 5.0]},
        }
    )
    options = ClusterOptions(
        scheduler="slurm", jobs=2, cores=1, memory="1GB", walltime="00:15:00", interface="lo"
    )
    executor = JobQueueExecutor(options, log_directory=tmp_path / "logs", progress=False)
    outcome: dict[str, Any] = {}

    def campaign() -> None:
        try:
            outcome["result"] = run_campaign(
                spec,
                tmp_path / "out",
                executor,
                case_fn=synthetic_case,
                resolve=identity_resolve,
                progress=False,
                figures=False,
            )
        except BaseException as exc:  # surfaced by the assertions below
            outcome["error"] = exc

    runner = threading.Thread(target=campaign)
    try:
        runner.start()
        cancelled, key = _job_running(executor, time.monotonic() + 120)
        subprocess.run(["scancel", cancelled], check=True)
        runner.join(timeout=240)
        assert not runner.is_alive(), "the campaign did not finish after a cancelled job"
    finally:
        executor.close()
    assert "error" not in outcome, outcome.get("error")
    result: CampaignResult = outcome["result"]
    assert result.ok, [r.get("error") for r in result.records]
    victim = next(r for r in result.records if key.startswith(f"pfdem-case-{r['folder']}-"))
    assert victim["batch_job"] != cancelled  # re-run on a job that was not cancelled
    assert victim["summary"]["y"] == pytest.approx(2.0 * victim["values"].get("synthetic.x", 1.0))
    rows = _rows(tmp_path / "out")
    assert sorted(r["case"] for r in rows) == sorted(
        ["default", "x=0.5", "x=2", "x=3", "x=4", "x=5"]
    )
    assert {r["status"] for r in rows} == {"completed"}
    for record in result.records:
        # set in the job script before the nanny spawned the worker: cores // cases_per_job
        assert record["summary"]["numba_num_threads_env"] == 1
        assert record["summary"]["malloc_trim_threshold_set"] == 0
        assert (tmp_path / "out" / record["run_dir"] / "ran.txt").is_file()
        assert read_status(tmp_path / "out" / "status" / f"{record['folder']}.json") is not None
    assert not set(executor.job_ids()) & squeue_ids(), "jobs left after close"


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_an_interrupted_slurm_sweep_leaves_no_job(tmp_path: Path, signum: signal.Signals) -> None:
    # cases of ~20 s (measured on the 2-core machine): still running when the signal comes
    campaign = _campaign(tmp_path, "planar_front.length_cells=2000", "run.end_time_s=2.6e8")
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "pfdem.cli", "sweep", str(campaign), "--out", str(out), *CLUSTER],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        # Ctrl-C's default disposition even where the test runner was started as a background
        # job (which ignores SIGINT, and its children inherit that)
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            states = [(read_status(p) or {}).get("status") for p in (out / "status").glob("*.json")]
            if states.count("running") >= 1 and squeue_ids():
                break
            assert proc.poll() is None, proc.communicate()[0]
            time.sleep(0.2)
        else:
            raise AssertionError("no case started on the SLURM cluster in time")
        proc.send_signal(signum)
        output, _ = proc.communicate(timeout=90)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, output
    assert "interrupted" in output
    assert not squeue_ids(), "SLURM jobs left after an interrupted sweep"
    states = {p.stem: read_status(p)["status"] for p in (out / "status").iterdir()}  # type: ignore[index]
    assert "interrupted" in states.values() and "running" not in states.values()
