"""Reproduce all of the paper's §2 with one call: Tables 2 and 3, the appendix studies and
the calibration on synthetic data, then a side-by-side report (``section2.json``).

    pfdem bench --only section2_reproduction      # the benchmark: wall time vs 20 min
    python -m pfdem.campaigns.section2 [OUT]       # the same, as a script

Each campaign lands in ``OUT/<campaign name>/`` (run folders, campaign.csv, fits.json,
figures); the calibration in ``OUT/calibration/``.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import logging
import sys
import threading
import time
from pathlib import Path
from typing import Any

from pfdem.campaigns.executors import Executor, ProcessPoolExecutor
from pfdem.campaigns.priority import PriorityExecutor
from pfdem.io.atomic import write_json

log = logging.getLogger(__name__)

CAMPAIGNS = (
    "indentation_diffusion_table2",
    "indentation_dissolution_table3",
    "indentation_well_saturation",
    "indentation_mesh",
    "indentation_mesh_unscaled",
)

PRIORITY = {
    "calibration": 0,
    "indentation_diffusion_table2": 1,
    "indentation_well_saturation": 2,
    "indentation_dissolution_table3": 3,
    "indentation_mesh": 3,
    "indentation_mesh_unscaled": 3,
}
"""Order in which the studies' runs get a free worker (0 first): the calibration, whose runs
wait on one another, then the long campaigns (7 062-14 124 steps per case), then the short ones
(56-79 steps) to fill the end."""

_FIGURES = threading.Lock()
"""Figures are drawn one at a time (matplotlib is not thread-safe) while other studies run."""

PAPER = {
    "indentation_diffusion_table2": {
        "linear_in": ["kappa_c_w", "c_eq"],
        "pressure_exponent": 1.4,
        "d_exponent": -2.0,
        "mean_relative_error_below": 0.04,
        "max_relative_error": 0.12,
    },
    "indentation_dissolution_table3": {
        "linear_in": ["k_diss"],
        "pressure_exponent": 1.3,
        "mean_relative_error_below": 0.04,
        "max_relative_error": 0.11,
    },
}

SYNTHETIC_KAPPA_W = 6e-18
"""κ_c·w [m³/s] that generates the synthetic calibration data (to be recovered)."""

SYNTHETIC_OVERRIDES = (
    "run.end_time_s=86400",
    "chemistry.k_diss=0.03",
    "indentation.material_thickness_m=30e-6",
)


def repository_root() -> Path:
    return Path(__file__).resolve().parents[3]


def _campaign(name: str, out: Path, executor: Executor) -> dict[str, Any]:
    from pfdem.campaigns import load_campaign, run_campaign
    from pfdem.campaigns.figures import draw_campaign_figures

    spec = load_campaign(repository_root() / "campaigns" / f"{name}.toml")
    t0 = time.perf_counter()
    result = run_campaign(spec, out / name, executor, progress=False, figures=False)
    with _FIGURES:
        draw_campaign_figures(out / name)
    fits = json.loads((out / name / "fits.json").read_text())
    return {"ok": result.ok, "wall_time_s": time.perf_counter() - t0, "fits": fits}


def _synthetic_rate(job: tuple[Path, Path, float]) -> float:
    """Rate of one synthetic-data run (module level: runs in a worker process)."""
    import pfdem

    example, folder, pressure = job
    result = pfdem.run(
        example,
        folder,
        [
            *SYNTHETIC_OVERRIDES,
            f"indentation.diffusivity_times_width_m3_per_s={SYNTHETIC_KAPPA_W}",
            f"indentation.pressure_pa={pressure}",
            "output.figures=false",
            "output.vtk=false",
        ],
        force=True,  # regenerated on every reproduction
        progress=False,
    )
    return float(result.summary["rate_m_per_s"])


def _synthetic_calibration(out: Path, executor: Executor) -> dict[str, Any]:
    from pfdem.calibration.data import read_rate_csv
    from pfdem.calibration.figure import calibration_figure
    from pfdem.calibration.search import calibrate
    from pfdem.config import load_config

    example = repository_root() / "examples" / "indentation.toml"
    t0 = time.perf_counter()
    rows = ["pressure_pa,rate_m_per_s"]
    pressures = (100e6, 150e6, 200e6, 250e6, 300e6)
    # the five synthetic runs are independent: side by side on the workers
    futures = [
        executor.submit(_synthetic_rate, (example, out / "synthetic" / f"P={p:g}", p))
        for p in pressures
    ]
    rates = [f.result() for f in futures]
    for pressure, rate in zip(pressures, rates, strict=True):
        rows.append(f"{pressure},{rate!r}")
    (out / "synthetic_rates.csv").write_text("\n".join(rows) + "\n")
    data = read_rate_csv(out / "synthetic_rates.csv")
    result = calibrate(data, load_config(example, SYNTHETIC_OVERRIDES), out, executor=executor)
    report = result.to_dict()
    write_json(out / "calibration.json", report)
    with _FIGURES:
        calibration_figure(data, result, out / "calibration.png")
    return {
        "true_kappa_c_times_w_m3_per_s": SYNTHETIC_KAPPA_W,
        "recovered_kappa_c_times_w_m3_per_s": result.kappa_w_m3_per_s,
        "relative_error": result.kappa_w_m3_per_s / SYNTHETIC_KAPPA_W - 1.0,
        "k_diss": result.k_diss,
        "converged": result.converged,
        "iterations": result.iterations,
        "diffusion_limited": report["diffusion_limited"],
        "wall_time_s": time.perf_counter() - t0,
    }


def _rows(folder: Path) -> list[dict[str, str]]:
    import csv

    with (folder / "campaign.csv").open(newline="") as fh:
        return [r for r in csv.DictReader(fh) if r["status"] == "completed"]


def appendix_figures(out: Path) -> list[Path]:
    """Appendix figures: rate vs well saturation, and rate vs cell size with/without the
    kinetic rescaling (drawn from the campaigns' campaign.csv)."""
    from pfdem.plots.style import new_figure, save

    um_per_day = 1e6 * 86400.0
    rows = sorted(
        _rows(out / "indentation_well_saturation"), key=lambda r: float(r["sat_well_mean"])
    )
    fig, axes = new_figure()
    ax = axes[0][0]
    ax.plot(
        [100 * float(r["sat_well_mean"]) for r in rows],
        [float(r["rate_m_per_s"]) * um_per_day for r in rows],
        "o-",
    )
    ax.set_xlabel("mean well saturation sat_well [%]")
    ax.set_ylabel("indentation rate [µm/day]")
    written = [save(fig, out / "appendix_well_saturation.png")]
    fig, axes = new_figure()
    ax = axes[0][0]
    for name, label in (
        ("indentation_mesh", "with e_d rescaling (m^i/m^j)"),
        ("indentation_mesh_unscaled", "without rescaling"),
    ):
        rows = sorted(_rows(out / name), key=lambda r: float(r["indentation.cell_size_m"]))
        ax.plot(
            [float(r["indentation.cell_size_m"]) * 1e6 for r in rows],
            [float(r["rate_m_per_s"]) * um_per_day for r in rows],
            "o-",
            label=label,
        )
    ax.set_xlabel("cell size Δx [µm]")
    ax.set_ylabel("indentation rate [µm/day]")
    ax.set_ylim(0, None)
    ax.legend()
    written.append(save(fig, out / "appendix_mesh_dependency.png"))
    return written


def reproduce_section2(out: str | Path = "runs/section2", workers: int = 2) -> dict[str, Any]:
    """Run every §2 study into ``out``; returns (and writes) the report.

    The studies run side by side, each from a thread of this process, on one pool of
    ``workers`` processes (its workers import pfdem and load the compiled kernels once): a
    free worker takes the waiting run of the most urgent study (:data:`PRIORITY`), so the
    workers stay busy while a study fits and draws or the calibration computes its next step.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    report: dict[str, Any] = {"campaigns": {}, "paper": PAPER}
    pool = ProcessPoolExecutor(workers)
    # paused until every study has queued its first runs: the first free workers, too, go
    # to the most urgent study rather than to whichever prepared its cases first
    shared = PriorityExecutor(pool, workers, paused=True)
    studies = cf.ThreadPoolExecutor(len(CAMPAIGNS) + 1, thread_name_prefix="section2")
    try:
        lanes = {name: shared.lane(priority) for name, priority in PRIORITY.items()}
        calibration = studies.submit(
            _synthetic_calibration, out / "calibration", lanes["calibration"]
        )
        campaigns = {name: studies.submit(_campaign, name, out, lanes[name]) for name in CAMPAIGNS}
        started = {"calibration": calibration, **campaigns}
        while not all(lanes[n].submitted or f.done() for n, f in started.items()):
            time.sleep(0.01)
        shared.resume()
        for name in CAMPAIGNS:
            report["campaigns"][name] = campaigns[name].result()
            log.info("campaign %s done", name)
        report["calibration"] = calibration.result()
    except BaseException:  # Ctrl-C or a failed study: end the others' runs, then re-raise
        shared.stop()
        pool.abort()
        studies.shutdown(wait=True, cancel_futures=True)
        raise
    finally:
        studies.shutdown(wait=True)
        shared.stop()
        pool.close()
    report["appendix_figures"] = [str(p) for p in appendix_figures(out)]
    report["wall_time_s"] = time.perf_counter() - t0
    write_json(out / "section2.json", report)
    (out / "section2.md").write_text(report_markdown(report))
    return report


def _fit_line(fits: dict[str, Any], axis: str) -> dict[str, dict[str, Any]]:
    series = fits["axes"][axis]["series"][0]
    return series["fits"]


def _loglog(fits: dict[str, Any]) -> float:
    from pfdem.analysis.fits import fit_power

    series = fits["axes"]["indentation.pressure_pa"]["series"][0]
    return float(fit_power(series["x"], series["y"], method="loglog").params["b"])


def _power_text(fit: dict[str, Any]) -> str:
    b, se = fit["params"]["b"], fit["stderr"]["b"]
    return f"b = {b:.2f} ± {se:.2f} (R² = {fit['r_squared']:.4f})"


def _theory_text(theory: dict[str, Any]) -> str:
    mean, worst = theory["mean_relative_error"], theory["max_relative_error"]
    return f"mean {100 * mean:.1f} %, max {100 * worst:.1f} %"


def report_markdown(report: dict[str, Any]) -> str:
    """The side-by-side table of docs/validation.md, from a reproduction's report."""
    t2 = report["campaigns"]["indentation_diffusion_table2"]["fits"]
    t3 = report["campaigns"]["indentation_dissolution_table3"]["fits"]
    p2 = _fit_line(t2, "indentation.pressure_pa")
    p3 = _fit_line(t3, "indentation.pressure_pa")
    kw = _fit_line(t2, "indentation.diffusivity_times_width_m3_per_s")["proportional"]
    ceq = _fit_line(t2, "chemistry.c_eq_mol_per_m3")["proportional"]
    kd = _fit_line(t3, "chemistry.k_diss")["proportional"]
    d2 = _fit_line(t2, "indentation.indenter_diameter_m")["power"]
    cal = report["calibration"]
    recovered = (
        f"{cal['recovered_kappa_c_times_w_m3_per_s']:.3g} vs "
        f"{cal['true_kappa_c_times_w_m3_per_s']:.3g} m³/s ({100 * cal['relative_error']:+.1f} %)"
    )
    rows = [
        ("Table 2", "ẏ vs κ_c·w, y = aX", f"R² = {kw['r_squared']:.4f}", "linear"),
        ("Table 2", "ẏ vs c_eq, y = aX", f"R² = {ceq['r_squared']:.4f}", "linear"),
        ("Table 2", "ẏ vs P, y = aP^b (least squares on ẏ)", _power_text(p2["power"]), "b ≈ 1.4"),
        ("Table 2", "ẏ vs P, log-log slope", f"b = {_loglog(t2):.2f}", "b ≈ 1.4"),
        ("Table 2", "ẏ vs P, y = aP + b", f"R² = {p2['linear']['r_squared']:.4f}", "good fit"),
        ("Table 2", "ẏ vs P, y = aP", f"R² = {p2['proportional']['r_squared']:.4f}", "worse"),
        ("Table 2", "ẏ vs d, y = a d^b", _power_text(d2), "b = −2"),
        (
            "Table 2",
            "simulated vs α κ_c w c_eq P^1.4/d²",
            _theory_text(t2["theory"]),
            "mean < 4 %, max 12 %",
        ),
        ("Table 3", "ẏ vs k_diss, y = aX", f"R² = {kd['r_squared']:.4f}", "linear"),
        ("Table 3", "ẏ vs P, y = aP^b (least squares on ẏ)", _power_text(p3["power"]), "b ≈ 1.3"),
        ("Table 3", "ẏ vs P, log-log slope", f"b = {_loglog(t3):.2f}", "b ≈ 1.3"),
        ("Table 3", "ẏ vs P, y = aP + b", f"R² = {p3['linear']['r_squared']:.4f}", "good fit"),
        (
            "Table 3",
            "simulated vs α k_diss P^1.3",
            _theory_text(t3["theory"]),
            "mean < 4 %, max 11 %",
        ),
        ("Calibration", "κ_c·w recovered from synthetic data", recovered, "(trial and error)"),
    ]
    lines = ["| study | quantity | this model | paper |", "|---|---|---|---|"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines += ["", f"Wall time of the whole reproduction: {report['wall_time_s']:.0f} s."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    out = args[0] if args else "runs/section2"
    report = reproduce_section2(out)
    ok = all(c["ok"] for c in report["campaigns"].values())
    state = "all cases completed" if ok else "some cases failed"
    print(f"section 2 reproduced in {report['wall_time_s']:.0f} s into {out} ({state})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
