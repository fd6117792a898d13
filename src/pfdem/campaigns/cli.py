"""``pfdem sweep`` and ``pfdem plot``: argparse sub-commands, wired into :mod:`pfdem.cli`.

::

    pfdem sweep CAMPAIGN.toml [--workers N] [--executor process|dask] [--scheduler ADDRESS]
                              [--threads-per-worker T] [--out DIR] [--set section.key=value]
                              [--dry-run] [--no-progress] [--no-figures]
    pfdem plot DIR
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import sys
from collections.abc import Iterator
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
    p.set_defaults(func=sweep_main)
    return p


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
    from pfdem.campaigns.executors import make_executor
    from pfdem.campaigns.spec import CampaignError, load_campaign

    if args.workers is not None and args.workers < 1:
        print("pfdem sweep: --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        spec = load_campaign(args.campaign)
        if args.overrides:
            spec = spec.with_overrides(args.overrides)
        if args.dry_run:
            return dry_run(spec)
        out = args.out if args.out is not None else Path("runs") / spec.name
        with (
            sigterm_as_interrupt(),
            make_executor(
                args.executor,
                n_workers=args.workers,
                scheduler=args.scheduler,
                threads_per_worker=args.threads_per_worker,
            ) as executor,
        ):
            result = run_campaign(
                spec,
                out,
                executor,
                progress=not args.no_progress,
                figures=not args.no_figures,
            )
    except CampaignError as exc:
        print(f"pfdem sweep: {exc}", file=sys.stderr)
        return 2
    except CampaignInterrupted as exc:
        print(f"pfdem sweep: {exc} ({exc.result.out_dir})", file=sys.stderr)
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
    """Within: SIGTERM (``kill``, a job scheduler) raises KeyboardInterrupt like Ctrl-C."""

    def interrupt(signum: int, frame: Any) -> None:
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
