"""The ``pfdem`` command line: run, sweep, plot, verify, bench, calibrate.

Each subcommand lives with the part of the package it drives; this module only wires them.
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

from pfdem import (
    __version__,
    thread_policy,  # noqa: F401  (first: its free-core estimate starts here)
)
from pfdem.cli_args import add_overrides_argument
from pfdem.config import ConfigError
from pfdem.io.lock import RunFolderError

log = logging.getLogger("pfdem")

ONE_BLAS_THREAD = ("OPENBLAS_NUM_THREADS", "1")
"""Set for the ``pfdem`` command's process before NumPy is imported, unless the user set it:
pfdem's linear algebra is sparse or compiled and caps OpenBLAS at one thread where it calls it
(:mod:`pfdem.blas_threads`), but NumPy's and SciPy's OpenBLAS each start a pool at import whose
threads spin: 0.23 s of CPU in a 0.5 s import of numpy, numba and scipy on two cores
(docs/performance.md, "OpenBLAS's idle pools"), time the figure process and the output thread
need."""


def _add_run_parser(subparsers: argparse._SubParsersAction) -> None:
    from pfdem.scenarios import scenario_names

    p = subparsers.add_parser(
        "run",
        help="run one scenario from a TOML config into a run folder",
        description=(
            "Run a scenario. The run folder gets config.toml (resolved), meta.json, "
            "summary.json, series.csv, fields/ (netCDF + VTK) and figures/. "
            f"Scenarios: {', '.join(scenario_names())}."
        ),
        epilog=(
            "Exit status: 0 completed; 2 bad input, refused before computing (config, "
            "occupied or locked run folder, unusable path, resume mismatch); 3 stopped at "
            "run.max_steps; 4 the run failed (meta.json and summary.json say why)."
        ),
    )
    p.add_argument("config", nargs="?", type=Path, help="TOML config file")
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run folder (default runs/<scenario>-<time>); one holding another run is refused",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="replace the run already in --out (removed only once the new run is set up)",
    )
    add_overrides_argument(
        p,
        "override a config value (repeatable), e.g. --set run.end_time_s=1e5; with --resume "
        "only keys safe mid-run (end time, output intervals)",
    )
    p.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="DIR",
        help=(
            "continue the interrupted run in DIR from its last checkpoint (config.toml must "
            "match the checkpoint; restarts from config.toml if there is no checkpoint yet)"
        ),
    )
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.set_defaults(func=_run_main)


def _run_main(args: argparse.Namespace) -> int:
    from pfdem.plots.figure_process import start_early, take_early

    start_early()  # before numba and scipy: its matplotlib import overlaps theirs
    try:
        return _run_command(args)
    finally:
        unused = take_early()  # refused before the run took it (bad input): stopped now
        if unused is not None:
            unused.close()


def _run_command(args: argparse.Namespace) -> int:
    if _own_process:  # this process ends with the command: its imports frozen for good
        from pfdem.frozen_imports import imports_frozen

        with imports_frozen():
            import pfdem.driver.runner  # noqa: F401
    from pfdem.api import resume, run

    progress = False if args.no_progress else None
    if args.resume is not None:
        if args.config is not None or args.out is not None or args.force:
            raise ConfigError(
                "--resume DIR takes the run folder only (no CONFIG, --out or --force; "
                "--set only for keys safe mid-run)"
            )
        result = resume(args.resume, args.overrides, progress=progress, figures_in_child=True)
    else:
        if args.config is None:
            raise ConfigError("pfdem run needs a CONFIG.toml (or --resume DIR)")
        command = "pfdem " + " ".join(shlex.quote(a) for a in sys.argv[1:])
        result = run(
            args.config,
            args.out,
            args.overrides,
            force=args.force,
            command=command,
            progress=progress,
            figures_in_child=True,
        )
    status = result.summary.get("status")
    print(f"{status}: {result.out_dir}")
    return 0 if status == "completed" else 3


def _add_bench_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "bench",
        help="performance benchmarks (ratios against baselines, in one run)",
        description="Run the benchmarks; each reports its measure, its baseline and the ratio.",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="small sizes (seconds)")
    p.add_argument("--only", action="append", default=None, metavar="NAME", help="run only NAME")
    p.add_argument(
        "--peers", action="store_true", help="pfdem against FiPy and py-pde (pfdem[peers])"
    )
    p.add_argument(
        "--large",
        action="store_true",
        help="with --peers or --only peer_stiff_diffusion: also the stiff-diffusion sizes that "
        "take minutes per run (FiPy 1024², py-pde 512² and 1024²; one alternated pair each, "
        "about an hour on 2 cores)",
    )
    p.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="campaign benchmarks: keep each campaign folder in DIR/<campaign name> (default "
        "runs/bench); a second call resumes it, reusing the completed cases",
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="campaign benchmarks: empty the campaign folder first, so every case runs (after "
        "a change of the code, which the config hash does not see)",
    )
    p.set_defaults(func=_bench_main)


def _bench_main(args: argparse.Namespace) -> int:
    import json

    from pfdem.bench import all_passed, resolve_names, run_benchmarks, summary_line

    only = [*(args.only or []), "peers"] if args.peers else args.only
    try:
        resolve_names(
            only,
            quick=args.quick,
            large=args.large,
            campaign_options=args.out is not None or args.fresh,
        )
    except ValueError as error:
        print(f"pfdem bench: {error}", file=sys.stderr)
        return 2
    results = run_benchmarks(
        only, quick=args.quick, large=args.large, out=args.out, fresh=args.fresh
    )
    if args.json:
        print(json.dumps(results, indent=2, sort_keys=True))
    else:
        for name, result in results["benchmarks"].items():
            print(summary_line(name, result))
            for key, value in result.items():
                print(f"  {key}: {value}")
    return 0 if all_passed(results) else 1


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pfdem",
        description="Phase-field + DEM simulation of pressure-solution creep.",
    )
    parser.add_argument("--version", action="version", version=f"pfdem {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more logging")
    subparsers = parser.add_subparsers(dest="command", required=True)
    _add_run_parser(subparsers)
    from pfdem.campaigns.cli import add_plot_parser, add_sweep_parser
    from pfdem.verification.cli import add_verify_parser

    add_sweep_parser(subparsers)
    add_plot_parser(subparsers)
    add_verify_parser(subparsers)
    _add_bench_parser(subparsers)
    from pfdem.calibration.cli import add_calibrate_parser

    add_calibrate_parser(subparsers)
    return parser


def _run_failure_types() -> tuple[type[BaseException], ...]:
    """Errors that end a run that had started (exit 4): divergence, solver, DEM, coupling."""
    from pfdem.coupling.pf_to_dem import GrainDetectionError
    from pfdem.dem.equilibrium import EquilibriumError
    from pfdem.diffusion import LinearSolverError
    from pfdem.driver.simulation import SimulationDivergedError

    return (SimulationDivergedError, LinearSolverError, EquilibriumError, GrainDetectionError)


def main(argv: Sequence[str] | None = None) -> int:
    """Exit status: 0 done, 1 a result below its target, 2 bad input (nothing computed, or
    a path that cannot be read or written), 3 stopped early (max_steps), 4 the run failed."""
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        code: int = args.func(args)
    except ConfigError as exc:
        print(f"pfdem: configuration error: {exc}", file=sys.stderr)
        return 2
    except RunFolderError as exc:
        print(f"pfdem: run folder: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        where = exc.filename if exc.filename is not None else ""
        reason = exc.strerror or str(exc)
        print(f"pfdem: cannot use {where}: {reason}" if where else f"pfdem: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:
        if isinstance(exc, _run_failure_types()):
            print(f"pfdem: the run failed: {exc}", file=sys.stderr)
            return 4
        raise
    return code


_own_process = False
"""True in the ``pfdem`` command (:func:`console_main`), False when :func:`main` is called
from Python: the garbage-collector settings are for a process that ends with the command."""


def console_main() -> int:
    """The ``pfdem`` command (and ``python -m pfdem.cli``): :func:`main` in a process of its
    own, whose imports ``pfdem run`` keeps out of the cyclic garbage collector, and which
    exits with every object frozen (``gc.freeze``): the interpreter's exit then frees by
    reference count only, instead of a collection over every object of numba, scipy and
    matplotlib (0.2-0.3 s measured). Its OpenBLAS libraries start no thread pool
    (:data:`ONE_BLAS_THREAD`, where the user has not set ``OPENBLAS_NUM_THREADS``)."""
    global _own_process
    _own_process = True
    os.environ.setdefault(*ONE_BLAS_THREAD)
    try:
        return main()
    finally:
        gc.freeze()


if __name__ == "__main__":
    sys.exit(console_main())
