"""``pfdem calibrate``: fit κ_c·w (and k_diss) to measured indentation rates."""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
from pathlib import Path

from pfdem.cli_args import add_overrides_argument


def add_calibrate_parser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "calibrate",
        help="calibrate κ_c·w and k_diss against measured (pressure, rate) data",
        description=(
            "Fit y = aP and y = aP^b with 75 % envelopes to a CSV of measured rates "
            "(columns pressure_pa [Pa], rate_m_per_s [m/s]), then find κ_c·w so the simulated "
            "rates match the target fit (log-space secant search) and k_diss so that "
            "sat_film >= 80 %. Shows each simulated run; ends by saying whether the search "
            "met the tolerance and how far the calibrated model misses each data point. "
            "Writes calibration.json and calibration.png into --out. "
            "Exit status: 0 converged, 1 not converged, 2 bad input."
        ),
    )
    p.add_argument(
        "data",
        type=Path,
        help="CSV with a header and columns pressure_pa [Pa] and rate_m_per_s [m/s], >= 3 rows",
    )
    p.add_argument(
        "--config",
        type=Path,
        default=None,
        help="base indentation config (default: the one shipped with pfdem, the same run as "
        "examples/indentation.toml)",
    )
    add_overrides_argument(p, "override the base config (repeatable)")
    p.add_argument(
        "--out", type=Path, default=Path("calibration"), help="output folder (default calibration)"
    )
    p.add_argument(
        "--target-fit",
        choices=("power", "proportional"),
        default="power",
        help="fit the simulated rates must match: power y = aP^b or proportional y = aP "
        "(default power)",
    )
    p.add_argument(
        "--pressures",
        type=int,
        default=3,
        help="pressures simulated per iteration, log-spaced over the data (1-20, default 3)",
    )
    p.add_argument(
        "--tolerance",
        type=float,
        default=0.01,
        help="accepted |mean ln(simulated/fit)| over those pressures, 0 < tol <= 1 "
        "(default 0.01, i.e. about 1 %%)",
    )
    p.add_argument("--quiet", action="store_true", help="do not show each simulated run")
    p.set_defaults(func=calibrate_main)


def _check_options(args: argparse.Namespace) -> None:
    from pfdem.config import ConfigError

    if not (math.isfinite(args.tolerance) and 0.0 < args.tolerance <= 1.0):
        raise ConfigError(
            f"--tolerance = {args.tolerance!r}: allowed 0 < tolerance <= 1 "
            "(|mean ln(simulated/fit)|; 0.01 is about 1 %)"
        )
    if not 1 <= args.pressures <= 20:
        raise ConfigError(f"--pressures = {args.pressures!r}: allowed 1 .. 20")
    if args.out.exists() and not args.out.is_dir():
        raise ConfigError(f"--out {args.out} exists and is not a folder")


def calibrate_main(args: argparse.Namespace) -> int:
    from pfdem.calibration.data import read_rate_csv
    from pfdem.calibration.figure import calibration_figure
    from pfdem.calibration.search import calibrate, default_base_config, load_base
    from pfdem.io.atomic import write_json

    _check_options(args)
    data = read_rate_csv(args.data)
    base = load_base(args.config or default_base_config(), args.overrides)
    if not args.quiet:
        logging.getLogger("pfdem.calibration").setLevel(logging.INFO)
    args.out.mkdir(parents=True, exist_ok=True)
    result = calibrate(
        data,
        base,
        args.out,
        target_fit=args.target_fit,
        n_pressures=args.pressures,
        tolerance=args.tolerance,
    )
    report = result.to_dict()
    misses = result.data_misses(data)
    report["data_misses"] = misses
    write_json(args.out / "calibration.json", report)
    calibration_figure(data, result, args.out / "calibration.png")
    keys = ("kappa_c_times_w_m3_per_s", "k_diss", "converged", "iterations")
    shown = (*keys, "diffusion_limited", "sat_film_min")
    print(json.dumps({k: report[k] for k in shown}, indent=2))
    verdict = (
        f"converged: |mean ln(simulated/fit)| = {abs(result.misfit):.3g} <= tolerance "
        f"{result.tolerance:g} after {result.iterations} iterations"
        if result.converged
        else f"NOT converged: |mean ln(simulated/fit)| = {abs(result.misfit):.3g} > tolerance "
        f"{result.tolerance:g} after {result.iterations} iterations"
    )
    print(verdict, file=sys.stderr)
    print("model vs each data point (ln(model/measured), %):", file=sys.stderr)
    for m in misses:
        log_ratio = m["log_ratio_model_to_measured"]
        print(
            f"  P = {m['pressure_pa']:.4g} Pa: measured {m['measured_rate_m_per_s']:.4g} m/s, "
            f"model {m['model_rate_m_per_s']:.4g} m/s, {log_ratio:+.3f} "
            f"({math.expm1(log_ratio):+.1%})",
            file=sys.stderr,
        )
    return 0 if result.converged else 1
