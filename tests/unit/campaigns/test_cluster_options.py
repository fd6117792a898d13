"""Cluster options: [cluster] table + command line, clear errors, the job scripts they make."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import pytest

from pfdem.campaigns.cluster_options import ClusterOptions, cluster_options
from pfdem.campaigns.errors import CampaignError
from pfdem.campaigns.spec import campaign_from_mapping
from pfdem.cli import main

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "planar_front.toml"


def test_command_line_overrides_the_table_and_threads_follow_cores() -> None:
    table = {"scheduler": "slurm", "jobs": 4, "cores": 16, "cases_per_job": 4, "memory": "64GB"}
    options = cluster_options(table, {"jobs": 8, "walltime": "2-00:00:00", "cores": None})
    assert options == ClusterOptions(
        scheduler="slurm", jobs=8, cores=16, cases_per_job=4, memory="64GB", walltime="2-00:00:00"
    )
    assert options.threads_per_case == 4
    assert cluster_options(table, {"scheduler": "none"}) is None
    assert cluster_options({}, {"jobs": None}) is None


@pytest.mark.parametrize(
    ("table", "command_line", "message"),
    [
        ({"scheduler": "slurm", "cores": 4}, {}, "cluster.memory is required"),
        ({"scheduler": "slurm", "memory": "4GB"}, {}, "cluster.cores is required"),
        ({}, {"scheduler": "torque"}, "cluster.scheduler = 'torque'; valid: slurm, pbs, lsf"),
        ({"scheduler": "slurm", "cores": 0, "memory": "1GB"}, {}, "cluster.cores = 0 is out of"),
        ({"scheduler": "slurm", "cores": 2.5, "memory": "1GB"}, {}, "cluster.cores = 2.5 must"),
        ({"scheduler": "slurm", "cores": True, "memory": "1GB"}, {}, "must be an integer"),
        ({"scheduler": "slurm", "cores": 4, "memory": "lots"}, {}, "cluster.memory = 'lots'"),
        ({"scheduler": "slurm", "cores": 4, "memory": "1GB", "walltime": "4h"}, {}, "walltime"),
        ({"scheduler": "slurm", "cores": 4, "memory": "1GB", "jobs": -1}, {}, "cluster.jobs"),
        ({"scheduler": "slurm", "cores": 4, "memory": "1GB", "nodes": 2}, {}, "cluster.nodes"),
        ({"scheduler": "slurm", "cores": 4, "memory": "1GB", "queue": ""}, {}, "cluster.queue"),
        ({"scheduler": "slurm", "cores": 4, "memory": "1GB", "job_prologue": [1]}, {}, "prologue"),
        (
            {"scheduler": "slurm", "cores": 4, "memory": "1GB", "cases_per_job": 8},
            {},
            "cluster.cases_per_job = 8 is out of range: allowed <= cluster.cores = 4",
        ),
        ({}, {"jobs": 4}, "--jobs need(s) --cluster"),
    ],
)
def test_bad_cluster_options_name_the_key(
    table: dict[str, Any], command_line: dict[str, Any], message: str
) -> None:
    with pytest.raises(CampaignError, match=message.replace("(", r"\(").replace(")", r"\)")):
        cluster_options(table, command_line)


def test_the_cluster_table_is_checked_when_the_campaign_is_read() -> None:
    data: dict[str, Any] = {
        "campaign": {"name": "c", "base": {"a": {"x": 1}}, "quantity": "y"},
        "axes": {"a.x": [1, 2]},
        "cluster": {"scheduler": "slurm", "cores": 8, "memory": "32GB"},
    }
    assert campaign_from_mapping(data).cluster == {
        "scheduler": "slurm",
        "cores": 8,
        "memory": "32GB",
    }
    data["cluster"] = {"scheduler": "slurm", "cpus": 8}
    with pytest.raises(CampaignError, match=r"unknown key\(s\) cluster.cpus"):
        campaign_from_mapping(data)


def _campaign(tmp_path: Path, cluster: str = "") -> Path:
    path = tmp_path / "c.toml"
    path.write_text(
        f'[campaign]\nname = "c"\nbase = "{EXAMPLE.as_posix()}"\nquantity = "front_speed_m_per_s"\n'
        f'[axes]\n"planar_front.tilt" = [0.05]\n{cluster}',
        encoding="utf-8",
    )
    return path


def test_cluster_without_dask_jobqueue_exits_2_saying_how_to_install(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "dask_jobqueue", None)  # import fails as if not installed
    args = ["--cluster", "slurm", "--cores", "2", "--memory", "1GB", "--out", str(tmp_path / "o")]
    assert main(["sweep", str(_campaign(tmp_path)), *args]) == 2
    assert 'pip install "pfdem[slurm]"' in capsys.readouterr().err


def test_local_options_with_a_cluster_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    table = '[cluster]\nscheduler = "slurm"\ncores = 2\nmemory = "1GB"\n'
    assert main(["sweep", str(_campaign(tmp_path, table)), "--workers", "2"]) == 2
    assert "--workers cannot be combined with a slurm cluster" in capsys.readouterr().err
    assert main(["sweep", str(_campaign(tmp_path)), "--cluster", "slurm", "--dry-run"]) == 2
    assert "cluster.cores is required for a slurm campaign" in capsys.readouterr().err
    bad = '[cluster]\nscheduler = "slurm"\ncores = "two"\n'
    assert main(["sweep", str(_campaign(tmp_path, bad)), "--dry-run"]) == 2
    assert "cluster.cores = 'two' must be an integer" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("scheduler", "cpu_request"),
    [("slurm", "--cpus-per-task=16"), ("pbs", "ncpus=16"), ("lsf", "#BSUB -n 16")],
)
def test_job_script_asks_for_the_cores_and_sets_threads_per_case(
    tmp_path: Path, scheduler: str, cpu_request: str
) -> None:
    pytest.importorskip("dask_jobqueue")
    from pfdem.campaigns.jobqueue import cluster_kwargs, import_dask_jobqueue

    options = ClusterOptions(
        scheduler=scheduler,
        jobs=2,
        cores=16,
        cases_per_job=4,
        memory="64GB",
        queue="compute",
        account="proj",
        job_prologue=("module load python",),
        interface="lo",
    )
    cls = getattr(
        import_dask_jobqueue(),
        {"slurm": "SLURMCluster", "pbs": "PBSCluster"}.get(scheduler, "LSFCluster"),
    )
    cluster = cls(**cluster_kwargs(options, tmp_path / "logs"))
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    assert cpu_request in script
    assert "compute" in script and "proj" in script
    lines = script.splitlines()
    assert lines.index("module load python") < lines.index("unset MALLOC_TRIM_THRESHOLD_")
    for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        assert f"export {name}=4" in lines
    assert "'MALLOC_TRIM_THRESHOLD_': None" in script
    assert "--nthreads 1" in script and "--nworkers 4" in script
    assert "--interface lo" in script
