"""One campaign case in a worker: the task it receives, the outcome it returns.

:func:`execute_case` is what the executors run: it calls the case function and turns its
result, or the exception it raised, into a :class:`CaseOutcome`, so that only a dead worker
(never a raising case) reaches the engine as an executor error.
"""

from __future__ import annotations

import os
import shutil
import socket
import time
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

CaseFn = Callable[["CaseTask"], Mapping[str, Any]]


@dataclass(frozen=True)
class CaseTask:
    """What a worker receives for one case.

    Attributes
    ----------
    name : the case's name
    config : resolved config mapping (every default filled in)
    run_dir : folder the case writes its run into (absolute path)
    config_hash : SHA-256 of ``config``'s canonical JSON
    """

    name: str
    config: dict[str, Any]
    run_dir: str
    config_hash: str


#: Environment variables naming the batch job a worker runs in (SLURM, PBS, LSF).
BATCH_JOB_VARS = ("SLURM_JOB_ID", "PBS_JOBID", "LSB_JOBID")


def batch_job_id() -> str | None:
    """The id of the batch job this process runs in, if any."""
    return next((os.environ[v] for v in BATCH_JOB_VARS if os.environ.get(v)), None)


@dataclass(frozen=True)
class CaseOutcome:
    """What a worker returns for one case (also when the case raised).

    ``batch_job`` is the id of the batch job that ran it (None outside a batch job).
    """

    status: str
    summary: dict[str, Any]
    wall_time_s: float
    host: str
    pid: int
    error: str | None = None
    traceback: str | None = None
    batch_job: str | None = None


def execute_case(case_fn: CaseFn, task: CaseTask) -> CaseOutcome:
    """Run ``case_fn(task)`` in the worker and capture its result or its error.

    The case always starts in an empty run folder: one left by an attempt whose worker was
    lost (a Dask cluster re-runs such a case on another worker) is removed first.
    """
    start = time.perf_counter()
    try:
        if os.path.lexists(task.run_dir):
            shutil.rmtree(task.run_dir)
        summary = dict(case_fn(task))
    except Exception as exc:
        return CaseOutcome(
            status="failed",
            summary={},
            wall_time_s=time.perf_counter() - start,
            host=socket.gethostname(),
            pid=os.getpid(),
            error=f"{type(exc).__name__}: {exc}",
            traceback=traceback.format_exc(),
            batch_job=batch_job_id(),
        )
    return CaseOutcome(
        status="completed",
        summary=summary,
        wall_time_s=time.perf_counter() - start,
        host=socket.gethostname(),
        pid=os.getpid(),
        batch_job=batch_job_id(),
    )


def run_pfdem_case(task: CaseTask) -> dict[str, Any]:
    """The default case function: ``pfdem.run`` of the case's config into its run folder."""
    from pfdem.api import run

    result = run(
        task.config,
        out=task.run_dir,
        progress=False,
        command=f"pfdem sweep (case {task.name})",
    )
    summary = dict(result.summary)
    if summary.get("status") != "completed":
        raise RuntimeError(
            f"run finished with status {summary.get('status')!r}, not 'completed' "
            f"(see {task.run_dir}/summary.json)"
        )
    return summary
