"""Grain on plate: the Spiers exponents of two campaign folders over a common window.

A convergence check compares the same cases (same k_prec/k_diss, κ_c map, pore factor, face
mean) run at two settings, e.g. R/40 against R/80 or the coupling interval halved. Both runs
are refitted over the same simulated time, t ≤ ``until_s`` (default: the shortest run's end),
with :func:`pfdem.analysis.spiers.spiers_summary`, the fits every run's ``summary.json`` has,
and Δn = n(B) − n(A) of the whole-run fit is checked against a tolerance (issue 8: 0.05 for
the mesh, 0.03 for the coupling interval).

    python -m pfdem.campaigns.grain_on_plate_convergence A B [--until-days D] [--tolerance T]
        [--a-where KEY=VALUE] [--b-where KEY=VALUE]
    python -m pfdem.campaigns.grain_on_plate_convergence A [--until-days D]   # A's table only

Each strain level is timed by its coupling (``coupling_time_s`` in ``series.csv``); run
folders written before that column fall back to the level's first row, which lags the
coupling by up to one row interval (``level times: first_row`` in the output);
``--row-times`` forces that fallback, to see how far the lag moves the fits.

``--a-where`` / ``--b-where`` keep only the cases of A / B whose run config has KEY (dotted,
e.g. ``grain_on_plate.coupling_interval_s``) equal to VALUE, so one folder can hold both
settings. Prints one markdown table (A alone: A's cases refitted over the window); exit 0
when every matched case is within the tolerance,
1 otherwise, 2 for bad input (a folder without cases, no case in common).
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from pfdem.analysis.spiers import spiers_summary

DAY = 86400.0
QUANTITIES = (
    ("spiers_n", "n whole"),
    ("spiers_n_eps_le_0.05", "n ε ≤ 0.05"),
    ("spiers_n_late", "n last third"),
    ("local_n_late", "local n, last third"),
    ("spiers_offset_n", "n finite contact"),
    ("spiers_offset_nominal_n", "n finite contact, d₀/2R"),
)


@dataclass(frozen=True)
class Refit:
    """One case refitted over ``t ≤ until_s``: its match key and the fits."""

    key: tuple[str, ...]
    ratio: float
    fits: dict[str, Any]
    final_strain: float
    mass_error: float


def _config_value(config: dict[str, Any], dotted: str) -> Any:
    value: Any = config
    for part in dotted.split("."):
        if not isinstance(value, dict) or part not in value:
            return None
        value = value[part]
    return value


def _matches(config: dict[str, Any], where: Sequence[tuple[str, str]]) -> bool:
    for key, wanted in where:
        value = _config_value(config, key)
        if value is None:
            return False
        try:
            if not math.isclose(float(value), float(wanted), rel_tol=1e-9):
                return False
        except (TypeError, ValueError):
            if str(value) != wanted:
                return False
    return True


def case_runs(folder: Path, where: Sequence[tuple[str, str]] = ()) -> list[Any]:
    """The completed grain-on-plate cases of a campaign folder that match ``where``."""
    from pfdem.campaigns.records import load_records
    from pfdem.plots.grain_on_plate_campaign import load_cases

    _, records = load_records(folder)
    cases = load_cases(records, folder)
    configs = [
        tomllib.loads((c.folder.path / "config.toml").read_text(encoding="utf-8")) for c in cases
    ]
    return [c for c, cfg in zip(cases, configs, strict=True) if _matches(cfg, where)]


def initial_strains(case: Any) -> tuple[float, float]:
    """ε₀ of the finite-contact fits of a case: the run's own initial contact and the ideal
    disc's d₀/2R (:func:`pfdem.scenarios.grain_on_plate.geometry.initial_contact_strain`).

    A summary with ``spiers_offset_nominal_eps0`` has both. An older one has only
    ``spiers_offset_eps0``, which was d₀/2R: the run's own ε₀ is then measured from the first
    row's ``overlap_width_m`` and the grain radius of the run's ``config.toml``, and is d₀/2R
    where either is missing.
    """
    from pfdem.scenarios.grain_on_plate.geometry import initial_contact_strain

    summary = case.summary
    if "spiers_offset_nominal_eps0" in summary:
        return float(summary["spiers_offset_eps0"]), float(summary["spiers_offset_nominal_eps0"])
    nominal = float(summary.get("spiers_offset_eps0", 0.0))
    width = case.series.get("overlap_width_m")
    config = None if case.folder is None else case.folder.path / "config.toml"
    if width is None or config is None or not config.is_file():
        return nominal, nominal
    section = tomllib.loads(config.read_text(encoding="utf-8")).get("grain_on_plate", {})
    return initial_contact_strain(float(section["grain_radius_m"]), float(width[0])), nominal


def refit(case: Any, until_s: float, row_times: bool = False) -> Refit:
    """Refit one case (:class:`pfdem.plots.grain_on_plate_campaign.CaseRun`) over t ≤ until_s.

    The strain levels take their coupling's time (``coupling_time_s`` of ``series.csv``); a
    run folder without that column, or ``row_times``, gives each level its first row's time
    (:func:`pfdem.analysis.spiers.strain_levels`). The finite-contact fits take ε₀ from
    :func:`initial_strains`.
    """
    t, eps = case.series["time_s"], case.series["strain"]
    keep = t <= until_s * (1.0 + 1e-9)
    level_times = None if row_times else case.series.get("coupling_time_s")
    measured, nominal = initial_strains(case)
    return Refit(
        key=(f"{case.ratio:.6g}", case.group),
        ratio=case.ratio,
        fits=spiers_summary(
            t[keep],
            eps[keep],
            initial_strain=measured,
            level_times=None if level_times is None else level_times[keep],
            nominal_strain=nominal,
        ),
        final_strain=float(eps[keep][-1]),
        mass_error=float(case.summary.get("mass_balance_relative_error", math.nan)),
    )


def _fmt(value: Any) -> str:
    return "–" if value is None or not np.isfinite(value) else f"{value:.4f}"


def _sources(refits: Sequence[Refit]) -> str:
    """The level-time sources of ``refits`` (``spiers_summary``'s ``level_times``)."""
    return "/".join(sorted({str(r.fits.get("level_times")) for r in refits}))


def compare(
    a: list[Any], b: list[Any], until_s: float | None, tolerance: float, row_times: bool = False
) -> tuple[list[str], bool]:
    """Markdown lines comparing the matched cases of ``a`` and ``b``, and whether every
    |Δn| (whole run) ≤ ``tolerance``. Raises ValueError when no case is in common."""
    ends = [float(c.series["time_s"][-1]) for c in (*a, *b)]
    window = min(ends) if until_s is None else until_s
    fits_a = {r.key: r for r in (refit(c, window, row_times) for c in a)}
    fits_b = {r.key: r for r in (refit(c, window, row_times) for c in b)}
    common = sorted(set(fits_a) & set(fits_b), key=lambda k: (k[1], float(k[0])))
    if not common:
        raise ValueError(
            f"no case in common (A: {sorted(fits_a)}, B: {sorted(fits_b)}); "
            "cases match on k_prec/k_diss, κ_c map, pore factor and face mean"
        )
    head = " | ".join(f"{label} A → B" for _, label in QUANTITIES)
    lines = [
        f"window: t ≤ {window / DAY:.4g} days; tolerance |Δn whole| ≤ {tolerance:g}; level "
        f"times A: {_sources(list(fits_a.values()))}, B: {_sources(list(fits_b.values()))}",
        "",
        f"| k_prec/k_diss | group | {head} | Δn whole | r (B) | ε end A → B | mass error B | ok |",
        "|---|---|" + "---|" * len(QUANTITIES) + "---|---|---|---|---|",
    ]
    all_ok = True
    for key in common:
        ra, rb = fits_a[key], fits_b[key]
        na, nb = ra.fits.get("spiers_n"), rb.fits.get("spiers_n")
        delta = nb - na if na is not None and nb is not None else math.nan
        ok = bool(np.isfinite(delta) and abs(delta) <= tolerance)
        all_ok &= ok
        cells = [f"{_fmt(ra.fits.get(q))} → {_fmt(rb.fits.get(q))}" for q, _ in QUANTITIES]
        lines.append(
            f"| {ra.ratio:g} | {key[1]} | {' | '.join(cells)} | {delta:+.4f} | "
            f"{_fmt(rb.fits.get('spiers_r'))} | {ra.final_strain:.5f} → {rb.final_strain:.5f} | "
            f"{rb.mass_error:.2g} | {'yes' if ok else 'NO'} |"
        )
    return lines, all_ok


def table(cases: list[Any], until_s: float | None, row_times: bool = False) -> list[str]:
    """Markdown lines of the cases refitted over t ≤ ``until_s`` (default: the shortest run),
    one row per group and k_prec/k_diss."""
    window = min(float(c.series["time_s"][-1]) for c in cases) if until_s is None else until_s
    refits = sorted((refit(c, window, row_times) for c in cases), key=lambda r: (r.key[1], r.ratio))
    head = " | ".join(label for _, label in QUANTITIES)
    lines = [
        f"window: t ≤ {window / DAY:.4g} days; level times: {_sources(refits)}",
        "",
        f"| k_prec/k_diss | group | {head} | r | r last third | ε end | mass error |",
        "|---|---|" + "---|" * len(QUANTITIES) + "---|---|---|---|",
    ]
    for r in refits:
        cells = " | ".join(_fmt(r.fits.get(q)) for q, _ in QUANTITIES)
        lines.append(
            f"| {r.ratio:g} | {r.key[1]} | {cells} | {_fmt(r.fits.get('spiers_r'))} | "
            f"{_fmt(r.fits.get('spiers_r_late'))} | {r.final_strain:.5f} | {r.mass_error:.2g} |"
        )
    return lines


def _where(items: Sequence[str] | None, flag: str) -> list[tuple[str, str]]:
    out = []
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"{flag} takes KEY=VALUE, got {item!r}")
        out.append((key.strip(), value.strip().strip("'\"")))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m pfdem.campaigns.grain_on_plate_convergence",
        description="Spiers exponents of two grain-on-plate campaign folders over one window.",
    )
    parser.add_argument("a", type=Path, help="campaign folder A (the reference)")
    parser.add_argument("b", type=Path, nargs="?", help="campaign folder B (omit: A's table)")
    parser.add_argument("--until-days", type=float, default=None, help="window end [days]")
    parser.add_argument("--tolerance", type=float, default=0.05, help="bound on |Δn whole|")
    parser.add_argument("--a-where", action="append", metavar="KEY=VALUE")
    parser.add_argument("--b-where", action="append", metavar="KEY=VALUE")
    parser.add_argument(
        "--row-times",
        action="store_true",
        help="time each strain level by its first series row (lagging its coupling by up to "
        "one row interval, as run folders without coupling_time_s are), to compare",
    )
    args = parser.parse_args(argv)
    try:
        if args.until_days is not None and not args.until_days > 0:
            raise ValueError(f"--until-days must be > 0, got {args.until_days}")
        if not args.tolerance > 0:
            raise ValueError(f"--tolerance must be > 0, got {args.tolerance}")
        until = None if args.until_days is None else args.until_days * DAY
        a = case_runs(args.a, _where(args.a_where, "--a-where"))
        b = [] if args.b is None else case_runs(args.b, _where(args.b_where, "--b-where"))
        for name, cases in (("A", a), ("B", b if args.b is not None else a)):
            if not cases:
                raise ValueError(f"{name}: no completed grain-on-plate case matches")
        if args.b is None:
            lines, ok = table(a, until, args.row_times), True
        else:
            lines, ok = compare(a, b, until, args.tolerance, args.row_times)
    except (OSError, ValueError) as exc:
        print(f"grain_on_plate_convergence: {exc}", file=sys.stderr)
        return 2
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
