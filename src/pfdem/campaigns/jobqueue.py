"""Cases on a batch cluster: pfdem starts a dask-jobqueue cluster, runs, and cancels its jobs.

:class:`JobQueueExecutor` turns :class:`~pfdem.campaigns.cluster_options.ClusterOptions` into a
dask-jobqueue cluster (``SLURMCluster``, ``PBSCluster``, ``LSFCluster``) whose Dask scheduler
runs in this process:

* each job asks for ``cores`` CPUs and ``memory`` and runs ``cases_per_job`` single-threaded
  Dask workers (one case at a time each); every worker gets ``NUMBA_NUM_THREADS``,
  ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` = ``cores //
  cases_per_job`` and no ``MALLOC_TRIM_THRESHOLD_`` (set in the job script, before the nanny
  spawns the worker; the submitting shell's values do not leak in);
* the cluster adapts between ``jobs`` and ``jobs`` jobs: a job that is lost (``scancel``, a
  node failure, walltime expiry) is replaced, and the cases it was running are re-run by Dask
  on another worker (up to ``distributed.scheduler.allowed-failures`` = 3 losses per case;
  then the case is recorded failed with :class:`WorkerLostError`);
* the constructor waits for the first worker with a progress line, and fails with a clear
  error when jobs keep ending before any worker connects (see the job logs);
* :meth:`close` (also on Ctrl-C / SIGTERM) cancels every job and waits until the scheduler's
  queue no longer lists them.

The campaign folder must be on a file system that the nodes share.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import math
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pfdem.campaigns.cluster_options import INSTALL_HINT, SCHEDULERS, ClusterOptions
from pfdem.campaigns.errors import CampaignError
from pfdem.campaigns.executors import THREAD_ENV_VARS, DaskExecutor, Executor

log = logging.getLogger(__name__)

#: How many jobs may end without any Dask worker having connected before pfdem gives up.
FAILED_STARTS_PER_JOB = 3


def job_environment_lines(threads: int) -> list[str]:
    """Shell lines of each job script: thread caps, no malloc trim threshold (module doc)."""
    spawn_env: dict[str, Any] = {"MALLOC_TRIM_THRESHOLD_": None}
    spawn_env.update({name: threads for name in THREAD_ENV_VARS})
    return [
        "unset MALLOC_TRIM_THRESHOLD_",
        *(f"export {name}={threads}" for name in THREAD_ENV_VARS),
        # Dask reads this as distributed.nanny.pre-spawn-environ (None removes a default)
        f'export DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON="{spawn_env!r}"',
    ]


def cluster_kwargs(options: ClusterOptions, log_directory: Path | None) -> dict[str, Any]:
    """Keyword arguments of the dask-jobqueue cluster class for ``options``."""
    kwargs: dict[str, Any] = {
        "cores": options.cases_per_job,  # Dask threads per job: one case per worker ...
        "processes": options.cases_per_job,  # ... in cases_per_job worker processes
        "memory": options.memory,
        "walltime": options.walltime,
        "queue": options.queue,
        "account": options.account,
        "interface": options.interface,
        "python": options.python or sys.executable,
        "job_script_prologue": [
            *options.job_prologue,
            *job_environment_lines(options.threads_per_case),
        ],
        "log_directory": str(log_directory) if log_directory is not None else None,
        "scheduler_options": {"dashboard_address": None},
    }
    # the CPUs each job asks for: all its cores (the Dask threads count cases, not cores)
    if options.scheduler == "slurm":
        kwargs["job_cpu"] = options.cores
    elif options.scheduler == "lsf":
        kwargs["ncpus"] = options.cores
        kwargs["project"] = kwargs.pop("account")  # LSF charges a project
    elif options.scheduler == "pbs":
        from dask.utils import parse_bytes

        gigabytes = math.ceil(parse_bytes(options.memory) / 1e9)
        kwargs["resource_spec"] = f"select=1:ncpus={options.cores}:mem={gigabytes}GB"
    return kwargs


def import_dask_jobqueue(scheduler: str = "slurm") -> Any:
    """``import dask_jobqueue``, keeping this process's SIGINT handler.

    dask-jobqueue's import replaces the SIGINT handler by ``sys.exit()`` (exit status 0, no
    clean-up of the campaign); the handler in place before is put back.
    """
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if in_main else None
    try:
        import dask_jobqueue
    except ImportError:
        raise CampaignError(f"--cluster {scheduler} needs dask-jobqueue: {INSTALL_HINT}") from None
    finally:
        if in_main and previous is not None:
            signal.signal(signal.SIGINT, previous)
    return dask_jobqueue


class JobQueueExecutor(Executor):
    """Cases on a batch cluster started for the campaign (module docstring).

    Parameters
    ----------
    options : the cluster request
    log_directory : where the jobs write their stdout/stderr (on the shared file system)
    progress : print a progress line while waiting for the first worker
    poll_s : seconds between checks while waiting
    """

    def __init__(
        self,
        options: ClusterOptions,
        *,
        log_directory: str | Path | None = None,
        progress: bool = True,
        poll_s: float = 1.0,
    ) -> None:
        dask_jobqueue = import_dask_jobqueue(options.scheduler)
        import dask
        from distributed import Client

        self.options = options
        self.max_in_flight = None
        self.lost_together = False
        self._jobs_seen: dict[str, str] = {}  # job name -> scheduler's job id
        self._closed = False
        self._inner: DaskExecutor | None = None
        self._client: Any = None
        self._log_directory = Path(log_directory) if log_directory is not None else None
        if self._log_directory is not None:
            self._log_directory.mkdir(parents=True, exist_ok=True)
        cluster_class = getattr(dask_jobqueue, SCHEDULERS[options.scheduler])
        # the scheduler lives here: one case per worker, nothing queued where a crash counts
        self._config = dask.config.set({"distributed.scheduler.worker-saturation": 1.0})
        self._config.__enter__()
        try:
            self._cluster = cluster_class(**cluster_kwargs(options, self._log_directory))
            self._cluster.adapt(minimum_jobs=options.jobs, maximum_jobs=options.jobs)
            self._client = Client(self._cluster)
            self._wait_for_first_worker(progress, poll_s)
            self._inner = DaskExecutor(scheduler=self._client)
        except BaseException:
            self.close()
            raise

    @property
    def description(self) -> str:
        return self.options.describe()

    @property
    def client(self) -> Any:
        """The ``distributed.Client`` of the cluster."""
        return self._client

    @property
    def cluster(self) -> Any:
        """The dask-jobqueue cluster object."""
        return self._cluster

    def job_ids(self) -> list[str]:
        """The scheduler's ids of the jobs this executor submitted so far."""
        self._note_jobs()
        return sorted(set(self._jobs_seen.values()))

    def _note_jobs(self) -> None:
        for name, job in list(getattr(self._cluster, "workers", {}).items()):
            job_id = getattr(job, "job_id", None)
            if job_id:
                self._jobs_seen[str(name)] = str(job_id)

    def _connected(self) -> int:
        return len(self._client.scheduler_info().get("workers", {}))

    def _wait_for_first_worker(self, progress: bool, poll_s: float) -> None:
        start = time.monotonic()
        expected = self.options.jobs * self.options.cases_per_job
        limit = FAILED_STARTS_PER_JOB * self.options.jobs
        while True:
            self._note_jobs()
            connected = self._connected()
            elapsed = time.monotonic() - start
            if progress:
                print(
                    f"\rwaiting for {self.options.scheduler} jobs: {connected}/{expected} "
                    f"Dask workers connected, {len(self._jobs_seen)} job(s) submitted, "
                    f"{elapsed:.0f} s",
                    end="",
                    file=sys.stderr,
                    flush=True,
                )
            if connected:
                if progress:
                    print(file=sys.stderr)
                log.info("%s: first worker after %.1f s", self.description, elapsed)
                return
            if len(self._jobs_seen) > limit:
                where = f" (job logs in {self._log_directory})" if self._log_directory else ""
                raise CampaignError(
                    f"{len(self._jobs_seen)} {self.options.scheduler} jobs were submitted and "
                    f"ended before any Dask worker connected{where}: check --job-prologue, "
                    "--python and that pfdem is installed on the nodes"
                )
            time.sleep(poll_s)

    def submit(self, fn: Callable[[Any], Any], arg: Any, *, key: str = "") -> cf.Future[Any]:
        assert self._inner is not None
        return self._inner.submit(fn, arg, key=key)

    def close(self) -> None:
        """Cancel every job of the cluster and wait until the queue no longer lists them."""
        if self._closed:
            return
        self._closed = True
        cluster = getattr(self, "_cluster", None)
        if cluster is not None:
            self._note_jobs()
        if self._inner is not None:
            self._inner.close()
        if self._client is not None:
            self._client.close()
        if cluster is not None:
            try:
                cluster.close()
            except Exception as exc:  # pragma: no cover - jobs are cancelled below anyway
                log.warning("closing the %s cluster: %s", self.options.scheduler, exc)
        self._config.__exit__(None, None, None)
        self._cancel_left_jobs()

    def abort(self) -> None:
        self.close()

    def _cancel_left_jobs(self, timeout_s: float = 60.0) -> None:
        """SLURM: ``scancel`` whatever is still queued or running, then wait for the queue."""
        ids = sorted(set(self._jobs_seen.values()))
        if self.options.scheduler != "slurm" or not ids or shutil.which("squeue") is None:
            return
        deadline = time.monotonic() + timeout_s
        left = _slurm_jobs_left(ids)
        if left:
            subprocess.run(["scancel", *left], capture_output=True, check=False)
        while left and time.monotonic() < deadline:
            time.sleep(0.5)
            left = _slurm_jobs_left(ids)
        if left:
            log.warning("SLURM job(s) %s still listed by squeue after cancel", ", ".join(left))


def _slurm_jobs_left(ids: list[str]) -> list[str]:
    """Those of ``ids`` that ``squeue`` still lists (pending, running or completing)."""
    done = subprocess.run(
        ["squeue", "-h", "-o", "%i", "-j", ",".join(ids)],
        capture_output=True,
        text=True,
        check=False,
    )
    return sorted(set(done.stdout.split()) & set(ids))
