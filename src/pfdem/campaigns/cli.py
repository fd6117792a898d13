"""``pfdem sweep`` and ``pfdem plot``: argparse sub-commands, wired into :mod:`pfdem.cli`.

::

    pfdem sweep CAMPAIGN.toml [--workers N] [--executor process|dask] [--scheduler ADDRESS]
                              [--threads-per-worker T] [--out DIR] [--set section.key=value]
                              [--dry-run] [--no-progress] [--no-figures]
                              [--cluster slurm|pbs|lsf|none --jobs N --cores C --memory M
                               --cases-per-job K --walltime T --queue Q --account A
                               --job-prologue LINE --interface IFACE --python PATH]
    pfdem plot DIR
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from pfdem.cli_args import add_overrides_argument

log = logging.getLogger(__name__)


def add_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``pfdem sweep`` on an ``argparse`` sub-parsers object."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "sweep",
        help="run a parameter campaign (one-at-a-time or grid) and fit its results",
        description=(
            "Run every case of a campaign TOML (docs/campaigns.md). Cases that completed "
            "with the same resolved config are skipped; failed or unfinished ones re-run."
        ),
    )
    p.add_argument("campaign", type=Path, help="campaign TOML file")
    p.add_argument(
        "--workers", type=int, default=None, help="parallel workers (default: all cores)"
    )
    p.add_argument(
        "--executor",
        choices=("process", "dask"),
        default="process",
        help="local process pool (default) or a Dask LocalCluster",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="address of a running Dask scheduler (e.g. a dask-jobqueue SLURMCluster)",
    )
    p.add_argument(
        "--threads-per-worker",
        type=int,
        default=None,
        help="numba/BLAS threads per worker (default: cores // workers)",
    )
    p.add_argument("--out", type=Path, default=None, help="campaign folder (default runs/NAME)")
    add_overrides_argument(p, "override applied to every case (repeatable)")
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="list the cases, validating each config, and exit (2 if any is invalid)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-figures", action="store_true", help="do not draw campaign figures")
    _add_cluster_arguments(p)
    p.set_defaults(func=sweep_main)
    return p


def _add_cluster_arguments(p: argparse.ArgumentParser) -> None:
    from pfdem.campaigns.cluster_options import SCHEDULERS

    g = p.add_argument_group(
        "batch cluster",
        "Run the cases in batch jobs that pfdem submits and cancels itself (dask-jobqueue; "
        'pip install "pfdem[slurm]"). Each option overrides the [cluster] table of the '
        "campaign file; the campaign folder must be on a file system the nodes share.",
    )
    g.add_argument(
        "--cluster",
        choices=(*SCHEDULERS, "none"),
        default=None,
        help="batch scheduler to submit jobs to ('none': run locally despite a [cluster] table)",
    )
    g.add_argument("--jobs", type=int, default=None, help="jobs kept running (default 1)")
    g.add_argument("--cores", type=int, default=None, help="CPU cores per job (required)")
    g.add_argument(
        "--cases-per-job",
        type=int,
        default=None,
        help="cases run at once in each job, each with cores // cases-per-job threads (default 1)",
    )
    g.add_argument("--memory", default=None, help="memory per job, e.g. 64GB (required)")
    g.add_argument("--walltime", default=None, help="walltime per job, HH:MM:SS (default 01:00:00)")
    g.add_argument("--queue", default=None, help="partition / queue")
    g.add_argument("--account", default=None, help="account / project to charge")
    g.add_argument(
        "--job-prologue",
        action="append",
        default=None,
        metavar="LINE",
        help="shell line run first in each job, e.g. 'module load python' (repeatable)",
    )
    g.add_argument(
        "--interface",
        default=None,
        help="network interface of the Dask scheduler and workers (e.g. ib0; lo: one node)",
    )
    g.add_argument("--python", default=None, help="Python on the nodes (default: this interpreter)")


def _cluster_command_line(args: argparse.Namespace) -> dict[str, Any]:
    return {
        "scheduler": args.cluster,
        "jobs": args.jobs,
        "cores": args.cores,
        "cases_per_job": args.cases_per_job,
        "memory": args.memory,
        "walltime": args.walltime,
        "queue": args.queue,
        "account": args.account,
        "job_prologue": args.job_prologue,
        "interface": args.interface,
        "python": args.python,
    }


def _executor_factory(args: argparse.Namespace, spec: Any, out: Path) -> Callable[[], Any]:
    """Checks the options now; returns what starts the executor they ask for (a batch
    cluster, a Dask cluster or the process pool) once some case is to run."""
    from pfdem.campaigns.cluster_options import cluster_options
    from pfdem.campaigns.errors import CampaignError
    from pfdem.campaigns.executors import make_executor

    options = cluster_options(spec.cluster, _cluster_command_line(args))
    if options is None:
        return lambda: make_executor(
            args.executor,
            n_workers=args.workers,
            scheduler=args.scheduler,
            threads_per_worker=args.threads_per_worker,
        )
    local = [
        flag
        for flag, given in (
            ("--workers", args.workers is not None),
            ("--threads-per-worker", args.threads_per_worker is not None),
            ("--scheduler", args.scheduler is not None),
            ("--executor dask", args.executor != "process"),
        )
        if given
    ]
    if local:
        raise CampaignError(
            f"{', '.join(local)} cannot be combined with a {options.scheduler} cluster: "
            "use --jobs, --cores and --cases-per-job (or --cluster none to run locally)"
        )
    from pfdem.campaigns.jobqueue import JobQueueExecutor

    level = max(logging.getLogger().getEffectiveLevel(), logging.INFO)

    def start() -> JobQueueExecutor:
        import distributed  # noqa: F401 -- importing it sets its loggers to INFO: quiet them

        for name in ("distributed", "dask_jobqueue"):  # INFO lines drown the progress bar
            logging.getLogger(name).setLevel(level)
        return JobQueueExecutor(
            options, log_directory=out.resolve() / "cluster-logs", progress=not args.no_progress
        )

    return start


def add_plot_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``pfdem plot`` on an ``argparse`` sub-parsers object."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "plot",
        help="redraw the figures of a run or campaign folder without re-running",
    )
    p.add_argument("folder", type=Path, help="run folder or campaign folder (has campaign.csv)")
    p.set_defaults(func=plot_main)
    return p


def sweep_main(args: argparse.Namespace) -> int:
    """Run ``pfdem sweep``: 0 when every case completed, 1 otherwise, 2 for bad input, 130
    when interrupted (Ctrl-C or SIGTERM; the finished cases are kept)."""
    from pfdem.campaigns.engine import CampaignInterrupted, run_campaign
    from pfdem.campaigns.spec import CampaignError, load_campaign

    if args.workers is not None and args.workers < 1:
        print("pfdem sweep: --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        spec = load_campaign(args.campaign)
        if args.overrides:
            spec = spec.with_overrides(args.overrides)
        out = args.out if args.out is not None else Path("runs") / spec.name
        start_executor = _executor_factory(args, spec, out)  # checks the cluster options
        if args.dry_run:
            return dry_run(spec)
        with sigterm_as_interrupt():
            result = run_campaign(
                spec,
                out,
                start_executor=start_executor,
                progress=not args.no_progress,
                figures=not args.no_figures,
            )
    except CampaignError as exc:
        print(f"pfdem sweep: {exc}", file=sys.stderr)
        return 2
    except CampaignInterrupted as exc:
        print(f"pfdem sweep: {exc} ({exc.result.out_dir})", file=sys.stderr)
        return 130
    except KeyboardInterrupt:  # before any case ran (e.g. while waiting for cluster jobs)
        print("pfdem sweep: interrupted before any case ran", file=sys.stderr)
        return 130
    n_done, n_failed = result.count("completed"), result.count("failed")
    print(
        f"{spec.name}: {n_done} completed ({len(result.skipped)} already done), "
        f"{n_failed} failed -> {result.out_dir}"
    )
    for r in result.records:
        if r["status"] != "completed":
            print(f"  {r['name']}: {r['status']}: {r.get('error') or ''}", file=sys.stderr)
    return 0 if result.ok else 1


def dry_run(spec: Any) -> int:
    """List the cases, validating each one's config; 2 when any is invalid, else 0."""
    from pfdem.campaigns.spec import build_cases, resolve_config

    cases = build_cases(spec)  # raises for an invalid base (exit 2 in pfdem.cli.main)
    invalid = 0
    for case in cases:
        try:
            resolve_config(case.config)
        except Exception as exc:  # ConfigError and friends: the message names the key
            invalid += 1
            print(f"{case.name}: invalid: {exc}")
        else:
            print(f"{case.name}: ok")
    if invalid:
        print(f"pfdem sweep: {invalid} of {len(cases)} case(s) invalid", file=sys.stderr)
        return 2
    print(f"{spec.name}: {len(cases)} case(s), all valid")
    return 0


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within: SIGTERM (``kill``, a job scheduler) raises KeyboardInterrupt like Ctrl-C.

    Once: further SIGTERMs are ignored, so that they do not cut the clean-up short.
    """

    def interrupt(signum: int, frame: Any) -> None:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise KeyboardInterrupt(f"signal {signum}")

    try:
        previous = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: leave SIGTERM alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def is_campaign_folder(folder: Path) -> bool:
    """A campaign folder has ``campaign.csv`` (and ``campaign.json``)."""
    return (folder / "campaign.csv").is_file() or (folder / "campaign.json").is_file()


def plot_main(args: argparse.Namespace) -> int:
    """Redraw a campaign's figures, or a run's (via ``pfdem.plots.run_figures.redraw_run``)."""
    folder: Path = args.folder
    if not folder.is_dir():
        print(f"pfdem plot: {folder} is not a folder", file=sys.stderr)
        return 2
    if is_campaign_folder(folder):
        from pfdem.campaigns.analyze import write_fits
        from pfdem.campaigns.figures import draw_campaign_figures

        write_fits(folder)
        written = draw_campaign_figures(folder)
    else:
        from pfdem.plots.run_figures import redraw_run

        written = list(redraw_run(folder) or [])
    for path in written:
        print(path)
    return 0
