"""Options of a campaign on a batch cluster: the ``[cluster]`` table and ``pfdem sweep --cluster``.

::

    [cluster]                         # optional, in the campaign file; the command line wins
    scheduler = "slurm"               # or "pbs", "lsf" (dask-jobqueue's clusters)
    jobs = 4                          # batch jobs kept running (a lost job is replaced)
    cores = 16                        # CPU cores per job
    cases_per_job = 4                 # cases run at once in a job: cores // cases threads each
    memory = "64GB"                   # memory per job (shared by its cases)
    walltime = "04:00:00"             # per job; longer than the longest case
    queue = "compute"                 # partition / queue (optional)
    account = "my_project"            # optional
    job_prologue = ["source ~/pfdem/.venv/bin/activate"]   # shell lines run first in each job
    interface = "ib0"                 # network interface of the Dask scheduler and workers
    python = "/home/me/pfdem/.venv/bin/python"   # on the nodes; default: this Python

Each job runs ``cases_per_job`` single-threaded Dask workers, one case at a time each, and each
case runs with ``cores // cases_per_job`` numba/BLAS threads, as the local process pool does.
This module only parses and checks; :mod:`pfdem.campaigns.jobqueue` starts the cluster.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from pfdem.campaigns.errors import CampaignError

#: ``--cluster`` value -> dask-jobqueue class (each takes the CPU count of a job differently)
SCHEDULERS = {"slurm": "SLURMCluster", "pbs": "PBSCluster", "lsf": "LSFCluster"}
INSTALL_HINT = 'pip install "pfdem[slurm]"  (brings dask-jobqueue)'

_WALLTIME = re.compile(r"^(\d+-)?\d+(:\d{2}){0,2}$")
_MEMORY = re.compile(r"^\s*\d+(\.\d+)?\s*([kKmMgGtT]i?)?[bB]?\s*$")
_KEYS = (
    "scheduler",
    "jobs",
    "cores",
    "cases_per_job",
    "memory",
    "walltime",
    "queue",
    "account",
    "job_prologue",
    "interface",
    "python",
)


@dataclass(frozen=True)
class ClusterOptions:
    """A checked cluster request (see module docstring for each field)."""

    scheduler: str
    cores: int
    memory: str
    jobs: int = 1
    cases_per_job: int = 1
    walltime: str = "01:00:00"
    queue: str | None = None
    account: str | None = None
    job_prologue: tuple[str, ...] = ()
    interface: str | None = None
    python: str | None = None

    @property
    def threads_per_case(self) -> int:
        """numba/BLAS threads of each case: ``cores // cases_per_job``."""
        return self.cores // self.cases_per_job

    def describe(self) -> str:
        return (
            f"{self.scheduler} cluster: {self.jobs} job(s) x {self.cases_per_job} case(s) x "
            f"{self.threads_per_case} thread(s), {self.memory} per job, walltime {self.walltime}"
        )


def _int(key: str, value: Any, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise CampaignError(f"cluster.{key} = {value!r} must be an integer >= {low}")
    if value < low:
        raise CampaignError(f"cluster.{key} = {value} is out of range: allowed >= {low}")
    return value


def _text(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise CampaignError(f"cluster.{key} = {value!r} must be a non-empty string")
    return value.strip()


def check_cluster_table(table: Mapping[str, Any]) -> dict[str, Any]:
    """Check the keys and value types of a ``[cluster]`` table (or the command line's).

    Returns the table with ``None`` values dropped. Completeness (``scheduler``, ``cores``,
    ``memory`` present) is checked by :func:`cluster_options`, after the command line merged in.
    """
    unknown = sorted(set(table) - set(_KEYS))
    if unknown:
        raise CampaignError(
            f"unknown key(s) cluster.{', cluster.'.join(unknown)}; valid: {', '.join(_KEYS)}"
        )
    out: dict[str, Any] = {}
    for key, value in table.items():
        if value is None:
            continue
        if key == "scheduler":
            if value not in SCHEDULERS:
                raise CampaignError(
                    f"cluster.scheduler = {value!r}; valid: {', '.join(SCHEDULERS)}"
                )
            out[key] = value
        elif key in ("jobs", "cores", "cases_per_job"):
            out[key] = _int(key, value, 1)
        elif key == "memory":
            text = _text(key, value)
            if not _MEMORY.match(text):
                raise CampaignError(
                    f"cluster.memory = {value!r} must be an amount such as '16GB' or '500MB'"
                )
            out[key] = text
        elif key == "walltime":
            text = _text(key, value)
            if not _WALLTIME.match(text):
                raise CampaignError(
                    f"cluster.walltime = {value!r} must look like HH:MM:SS, D-HH:MM:SS or minutes"
                )
            out[key] = text
        elif key == "job_prologue":
            lines = [value] if isinstance(value, str) else value
            if not isinstance(lines, list | tuple) or not all(isinstance(x, str) for x in lines):
                raise CampaignError("cluster.job_prologue must be a list of shell lines")
            out[key] = tuple(lines)
        else:
            out[key] = _text(key, value)
    return out


def cluster_options(
    table: Mapping[str, Any] | None, command_line: Mapping[str, Any]
) -> ClusterOptions | None:
    """The cluster to run on: the ``[cluster]`` table overridden by the command line.

    ``None`` when neither names a scheduler, or the command line says ``scheduler = "none"``
    (run locally). Raises :class:`CampaignError` (exit 2) naming the key for bad values.
    """
    merged = dict(check_cluster_table(table or {}))
    cli = {k: v for k, v in command_line.items() if v is not None}
    if cli.get("scheduler") == "none":
        return None
    merged.update(check_cluster_table(cli))
    if "scheduler" not in merged:
        extra = sorted(k for k in cli if k != "scheduler")
        if extra:
            raise CampaignError(
                f"--{', --'.join(k.replace('_', '-') for k in extra)} need(s) --cluster "
                f"({'|'.join(SCHEDULERS)}) or a [cluster] table with scheduler"
            )
        return None
    for key, hint in (("cores", "--cores 16"), ("memory", "--memory 64GB")):
        if key not in merged:
            raise CampaignError(
                f"cluster.{key} is required for a {merged['scheduler']} campaign "
                f"(give {hint} or set it in the [cluster] table)"
            )
    options = ClusterOptions(**merged)
    if options.cases_per_job > options.cores:
        raise CampaignError(
            f"cluster.cases_per_job = {options.cases_per_job} is out of range: allowed <= "
            f"cluster.cores = {options.cores} (each case needs at least one core)"
        )
    return options
