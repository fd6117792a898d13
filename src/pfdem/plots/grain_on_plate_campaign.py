"""The paper's five §3 figures, drawn from a grain-on-plate campaign folder only.

Written to ``OUT/figures/`` by :func:`draw_campaign` (``pfdem sweep`` and ``pfdem plot`` call it
through :mod:`pfdem.campaigns.figures` when the cases are grain-on-plate runs):

- ``gop_strain_vs_time.png``: ε(t) of every case with its whole-run Spiers fit;
- ``gop_exponent_vs_ratio.png``: n (whole run, 95 % interval; late third, open) against
  k_prec/k_diss, one line per (κ_c map, pore factor, face mean), the paper's bracket shaded;
- ``gop_activity_vs_strain.png``: a_s in the contact against ε;
- ``gop_pore_concentration.png``: mean pore c/c_eq against t;
- ``gop_grain_shapes.png``: the grain at the start and at a common strain for the slowest and
  the fastest precipitation. The grain is drawn only above the plate; the part the DEM pushes
  into the plate is hatched as the overlap (the contact zone, where the grain dissolves), so it
  does not read as the grain passing into the plate.
"""

from __future__ import annotations

import tomllib
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from pfdem.io.run_folder import RunFolder
from pfdem.plots.grain_on_plate import Section, draw_shape, meridian_section
from pfdem.plots.style import new_figure, save

DAY = 86400.0
PAPER_N_PLUS_ONE = (1.95, 2.25)
"""The paper's bracket of n + 1 (§3 "Results")."""


@dataclass(frozen=True)
class CaseRun:
    """One completed case: its ratio, group label, series, summary and run folder."""

    ratio: float
    group: str
    series: dict[str, NDArray[np.float64]]
    summary: dict[str, Any]
    folder: RunFolder


def _group_label(section: dict[str, Any]) -> str:
    return (
        f"{section.get('diffusivity_map', 'connected')}, pore ×"
        f"{section.get('pore_diffusivity_factor', 100.0):g}, "
        f"{section.get('face_mean', 'harmonic')}"
    )


def load_cases(records: list[dict[str, Any]], out_dir: Path | None = None) -> list[CaseRun]:
    """The completed grain-on-plate cases of campaign records, sorted by group and ratio.

    A relative ``run_dir`` is taken from the campaign folder ``out_dir``.
    """
    cases = []
    for rec in records:
        run_dir = rec.get("run_dir")
        if rec.get("status") != "completed" or not run_dir:
            continue
        path = Path(run_dir)
        if not path.is_absolute() and out_dir is not None:
            path = out_dir / path
        if not (path / "config.toml").is_file():
            continue
        folder = RunFolder(path)
        config = tomllib.loads((folder.path / "config.toml").read_text(encoding="utf-8"))
        if config.get("run", {}).get("scenario") != "grain_on_plate":
            continue
        chem = config["chemistry"]
        cases.append(
            CaseRun(
                ratio=float(chem["k_prec"]) / float(chem["k_diss"]),
                group=_group_label(config.get("grain_on_plate", {})),
                series=folder.read_series(),
                summary=folder.read_summary(),
                folder=folder,
            )
        )
    return sorted(cases, key=lambda c: (c.group, c.ratio))


def _colours(n: int) -> list[Any]:
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    return [cmap(x) for x in np.linspace(0.0, 0.9, max(n, 1))]


def _by_group(cases: list[CaseRun]) -> dict[str, list[CaseRun]]:
    groups: dict[str, list[CaseRun]] = defaultdict(list)
    for case in cases:
        groups[case.group].append(case)
    return dict(groups)


def draw_strain(cases: list[CaseRun], path: Path) -> Path:
    groups = _by_group(cases)
    fig, axes = new_figure(ncols=len(groups))
    for ax, (group, members) in zip(axes[0], groups.items(), strict=True):
        for case, colour in zip(members, _colours(len(members)), strict=True):
            t, eps = case.series["time_s"], case.series["strain"]
            ax.plot(t / DAY, 100 * eps, "-", color=colour, label=f"{case.ratio:g}")
            s = case.summary
            if "spiers_n" in s:
                n, k = s["spiers_n"], s["spiers_k_per_s"]
                tt = np.linspace(t[1], t[-1], 100)
                ax.plot(tt / DAY, 100 * ((n + 1) * k * tt) ** (1 / (n + 1)), ":", color="k")
        ax.set_title(group, fontsize=9)
        ax.set_xlabel("time [day]")
        ax.set_ylabel("vertical strain ε = Δy/2R [%]")
        ax.legend(title="k_prec/k_diss (⋯ Spiers fits)", fontsize=7, title_fontsize=7)
    return save(fig, path)


def draw_exponent(cases: list[CaseRun], path: Path) -> Path:
    fig, axes = new_figure(width=5.5)
    ax = axes[0][0]
    lo, hi = PAPER_N_PLUS_ONE
    ax.axhspan(lo - 1, hi - 1, color="0.85", lw=0, label="paper: n + 1 ∈ [1.95, 2.25]")
    for (group, members), colour in zip(
        _by_group(cases).items(), _colours(len(_by_group(cases))), strict=True
    ):
        done = [c for c in members if "spiers_n" in c.summary]
        x = np.array([c.ratio for c in done])
        n = np.array([c.summary["spiers_n"] for c in done])
        ci = np.array([c.summary["spiers_n_ci95"] for c in done]).reshape(-1, 2)
        ax.errorbar(
            x, n, yerr=[n - ci[:, 0], ci[:, 1] - n], fmt="o-", color=colour, ms=4, label=group
        )
        late = np.array([c.summary.get("spiers_n_late", np.nan) for c in done])
        ax.plot(x, late, "o--", mfc="none", color=colour, ms=4)
    ax.plot([], [], "o--", mfc="none", color="k", label="late third of the run")
    ax.set_xscale("log")
    ax.set_xlabel("k_prec / k_diss")
    ax.set_ylabel("Spiers exponent n")
    ax.legend(fontsize=7)
    return save(fig, path)


def draw_activity(cases: list[CaseRun], path: Path) -> Path:
    groups = _by_group(cases)
    fig, axes = new_figure(ncols=len(groups))
    for ax, (group, members) in zip(axes[0], groups.items(), strict=True):
        for case, colour in zip(members, _colours(len(members)), strict=True):
            s = case.series
            ax.plot(100 * s["strain"], s["solid_activity"], color=colour, label=f"{case.ratio:g}")
        ax.set_title(group, fontsize=9)
        ax.set_xlabel("vertical strain ε [%]")
        ax.set_ylabel("solid activity a_s in the contact")
        ax.legend(title="k_prec/k_diss", fontsize=7, title_fontsize=7)
    return save(fig, path)


def draw_pore(cases: list[CaseRun], path: Path) -> Path:
    groups = _by_group(cases)
    fig, axes = new_figure(ncols=len(groups))
    for ax, (group, members) in zip(axes[0], groups.items(), strict=True):
        for case, colour in zip(members, _colours(len(members)), strict=True):
            s = case.series
            ax.plot(
                s["time_s"] / DAY,
                1 + s["pore_supersaturation"],
                color=colour,
                label=f"{case.ratio:g}",
            )
        ax.set_title(group, fontsize=9)
        ax.set_xlabel("time [day]")
        ax.set_ylabel("mean pore c / c_eq")
        ax.legend(title="k_prec/k_diss", fontsize=7, title_fontsize=7)
    return save(fig, path)


def snapshot_at_strain(case: CaseRun, strain: float) -> Path:
    """The snapshot whose strain (interpolated from the series) is nearest ``strain``."""
    paths = case.folder.snapshot_paths()
    times = []
    for p in paths:
        with xr.open_dataset(p) as ds:
            times.append(float(ds.attrs["time_s"]))
    eps = np.interp(times, case.series["time_s"], case.series["strain"])
    return paths[int(np.argmin(np.abs(eps - strain)))]


def _section(path: Path) -> Section:
    with xr.open_dataset(path) as ds:
        return meridian_section(ds)


def draw_shapes(cases: list[CaseRun], path: Path) -> Path | None:
    members = _by_group(cases)[cases[0].group]
    if len(members) < 2:
        return None
    slow, fast = members[0], members[-1]
    common = 0.95 * min(float(slow.series["strain"][-1]), float(fast.series["strain"][-1]))
    fig, axes = new_figure(ncols=2, width=4.2, height=4.2)
    for ax, case in zip(axes[0], (slow, fast), strict=True):
        start = case.folder.snapshot_paths()[0]
        later = snapshot_at_strain(case, common)
        draw_shape(ax, _section(start), "--", "0.5", "start", hatch=False)
        eps = float(np.interp(_time(later), case.series["time_s"], case.series["strain"]))
        xlabel, ylabel, plate_top, y0 = draw_shape(
            ax, _section(later), "-", "k", f"ε = {100 * eps:.1f} %", hatch=True
        )
        ax.axhspan(y0, plate_top, color="tab:blue", alpha=0.12, lw=0, label="plate")
        ax.fill_between(
            [], [], hatch="////", facecolor="none", label="overlap (dissolving contact)"
        )
        ax.set_ylim(plate_top - 25, None)
        ax.set_aspect("equal")
        ax.set_title(f"k_prec/k_diss = {case.ratio:g}", fontsize=9)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.legend(loc="upper right", fontsize=7)
    return save(fig, path)


def _time(path: Path) -> float:
    with xr.open_dataset(path) as ds:
        return float(ds.attrs["time_s"])


def draw_campaign(out_dir: Path, records: list[dict[str, Any]]) -> list[Path]:
    """Draw the five figures into ``out_dir/figures``; nothing when no case is completed."""
    cases = load_cases(records, out_dir)
    if not cases:
        return []
    figures = out_dir / "figures"
    written = [
        draw_strain(cases, figures / "gop_strain_vs_time.png"),
        draw_exponent(cases, figures / "gop_exponent_vs_ratio.png"),
        draw_activity(cases, figures / "gop_activity_vs_strain.png"),
        draw_pore(cases, figures / "gop_pore_concentration.png"),
    ]
    shapes = draw_shapes(cases, figures / "gop_grain_shapes.png")
    return written + ([shapes] if shapes is not None else [])
