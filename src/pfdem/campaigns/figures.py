"""Campaign figures, drawn from ``fits.json`` and ``campaign.json`` only.

* ``figures/<quantity>_vs_<axis>.png|pdf`` -- the swept quantity against each axis, with the
  fitted curves (parameters with 95 % CI and R² in the legend);
* ``figures/sim_vs_theory.png|pdf`` -- simulated against theory ``α f`` with the 1:1 line,
  α and the mean and largest relative errors (paper §2.3).

Axis labels come from the campaign's ``[labels]`` table, else from the key: the unit suffix
of the name (``_m_per_s`` -> m/s, ``_s`` -> s, ...) becomes the bracketed unit.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pfdem.campaigns.spec import safe_name

# Longest first: the first suffix that matches wins.
_UNIT_SUFFIXES: tuple[tuple[str, str], ...] = (
    ("_j_per_mol_k", "J/(mol K)"),
    ("_mol_per_m3", "mol/m$^3$"),
    ("_m3_per_mol", "m$^3$/mol"),
    ("_m2_per_s", "m$^2$/s"),
    ("_m3_per_s", "m$^3$/s"),
    ("_m_per_s", "m/s"),
    ("_per_day", "1/day"),
    ("_per_s", "1/s"),
    ("_cells", "cells"),
    ("_mpa", "MPa"),
    ("_pa", "Pa"),
    ("_um", "µm"),
    ("_m", "m"),
    ("_s", "s"),
    ("_k", "K"),
)

_MARKERS = ("o", "s", "^", "D", "v", "P", "X")

_FIT_STYLE = {
    "proportional": {"color": "C0", "linestyle": "-"},
    "linear": {"color": "C1", "linestyle": "--"},
    "power": {"color": "C2", "linestyle": ":"},
}


def label_for(key: str, labels: Mapping[str, str] | None = None) -> str:
    """Axis label of a config or summary key (``"x.cell_size_m"`` -> ``cell size [m]``)."""
    if labels and key in labels:
        return labels[key]
    name = key.rsplit(".", 1)[-1]
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix) and len(name) > len(suffix):
            return f"{name[: -len(suffix)].replace('_', ' ')} [{unit}]"
    return name.replace("_", " ")


def _fmt(value: float) -> str:
    if not math.isfinite(value):
        return "n/a"
    return f"{value:.4g}"


def _fit_label(fit: Mapping[str, Any]) -> str:
    parts = []
    for name, value in fit["params"].items():
        lo, hi = fit["ci95"][name]
        half = (hi - lo) / 2.0 if all(math.isfinite(v) for v in (lo, hi)) else math.nan
        parts.append(
            f"{name} = {_fmt(value)}" + (f" ± {_fmt(half)}" if math.isfinite(half) else "")
        )
    return f"{fit['formula']}: " + ", ".join(parts) + f", R² = {fit['r_squared']:.4f}"


def _predict(fit: Mapping[str, Any], x: np.ndarray) -> np.ndarray:
    p = fit["params"]
    if fit["model"] == "proportional":
        return p["a"] * x
    if fit["model"] == "linear":
        return p["a"] * x + p["b"]
    return p["a"] * np.power(x, p["b"])


def _style() -> dict[str, Any]:
    return {
        "font.size": 9,
        "axes.labelsize": 9,
        "legend.fontsize": 7,
        "xtick.labelsize": 8,
        "ytick.labelsize": 8,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "figure.dpi": 100,
        "savefig.dpi": 300,
        "savefig.bbox": "tight",
    }


def _save(fig: Any, path: Path) -> list[Path]:
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for ext in (".png", ".pdf"):
        target = path.with_suffix(ext)
        fig.savefig(target)
        written.append(target)
    return written


def draw_axis_figure(
    key: str, axis: Mapping[str, Any], quantity: str, labels: Mapping[str, str], path: Path
) -> list[Path]:
    """The quantity against one axis, with every fit of every series."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(3.5, 3.6), layout="constrained")
        series_list = axis["series"]
        for i, series in enumerate(series_list):
            if not series["x"]:
                continue
            marker_color = "k" if len(series_list) == 1 else f"C{i % 10}"
            data_label = series["label"] or "simulation"
            if series["numeric"]:
                ax.plot(series["x"], series["y"], "o", color=marker_color, ms=4, label=data_label)
            else:
                categories = [str(v) for v in series["x"]]
                ax.plot(categories, series["y"], "o", color=marker_color, ms=4, label=data_label)
                continue
            x = np.asarray(series["x"], dtype=float)
            lo, hi = float(x.min()), float(x.max())
            grid = np.linspace(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo), 200)
            fits = series["fits"]
            for model in sorted(fits, key=lambda m: list(_FIT_STYLE).index(m)):
                fit = fits[model]
                if "error" in fit:
                    continue
                style = _FIT_STYLE.get(model, {"color": "C3", "linestyle": "-"})
                several = len(series_list) > 1
                g = grid[grid > 0] if model == "power" else grid
                ax.plot(
                    g,
                    _predict(fit, g),
                    lw=1.0,
                    color=marker_color if several else style["color"],
                    linestyle=style["linestyle"],
                    label=None if several else _fit_label(fit),
                )
        ax.set_xlabel(label_for(key, labels))
        ax.set_ylabel(label_for(quantity, labels))
        numeric = all(series["numeric"] for series in series_list if series["x"])
        ax.ticklabel_format(  # a categorical x axis (e.g. a κ_c map name) has no sci format
            axis="both" if numeric else "y", style="sci", scilimits=(-3, 4), useMathText=True
        )
        fig.legend(
            loc="outside lower center",
            frameon=False,
            ncols=1,
            title="± : half-width of the 95 % CI" if len(series_list) == 1 else None,
            title_fontsize=7,
        )
        written = _save(fig, path)
        plt.close(fig)
    return written


def draw_theory_figure(
    theory: Mapping[str, Any], quantity: str, labels: Mapping[str, str], path: Path
) -> list[Path]:
    """Simulated against theory, coloured by the axis each case varies, with the 1:1 line."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    y_sim = np.asarray(theory["y_sim"], dtype=float)
    y_th = np.asarray(theory["y_theory"], dtype=float)
    with plt.rc_context(_style()):
        fig, ax = plt.subplots(figsize=(3.3, 3.1), layout="constrained")
        for i, axis in enumerate(dict.fromkeys(theory["axis"])):
            sel = np.array([a == axis for a in theory["axis"]])
            name = axis if axis in ("default", "grid") else label_for(axis, labels).split(" [")[0]
            ax.plot(
                y_th[sel],
                y_sim[sel],
                _MARKERS[i % len(_MARKERS)],
                ms=6 - (i % 3),
                mfc="none",
                mew=1.0,
                color=f"C{i % 10}",
                label=name,
            )
        lo = float(min(y_sim.min(), y_th.min()))
        hi = float(max(y_sim.max(), y_th.max()))
        pad = 0.05 * (hi - lo) if hi > lo else 0.05 * abs(hi) or 1.0
        line = np.array([lo - pad, hi + pad])
        ax.plot(line, line, "k-", lw=0.8, label="1:1")
        ax.set_xlim(*line)
        ax.set_ylim(*line)
        ax.set_aspect("equal")
        unit = label_for(quantity, labels)
        bracket = unit[unit.index("[") :] if "[" in unit else ""
        shape = theory.get("label") or "f"
        ax.set_xlabel(f"theory α·{shape} {bracket}".strip())
        ax.set_ylabel(f"simulation {bracket}".strip())
        ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 4), useMathText=True)
        text = (
            f"α = {_fmt(theory['alpha'])} ({theory['alpha_from']})\n"
            f"mean rel. error = {100 * theory['mean_relative_error']:.2f} %\n"
            f"max rel. error = {100 * theory['max_relative_error']:.2f} %"
        )
        ax.text(0.04, 0.96, text, transform=ax.transAxes, va="top", fontsize=7)
        ax.legend(loc="lower right", frameon=False)
        written = _save(fig, path)
        plt.close(fig)
    return written


def draw_campaign_figures(out_dir: str | Path) -> list[Path]:
    """Draw every figure of a campaign folder (recomputing ``fits.json`` if it is missing)."""
    out_dir = Path(out_dir)
    campaign = json.loads((out_dir / "campaign.json").read_text(encoding="utf-8"))
    fits_path = out_dir / "fits.json"
    if fits_path.is_file():
        fits = json.loads(fits_path.read_text(encoding="utf-8"))
    else:
        from pfdem.campaigns.analyze import write_fits

        fits = write_fits(out_dir)
    labels = campaign.get("labels", {})
    quantity = fits["quantity"]
    figures = out_dir / "figures"
    written: list[Path] = []
    for key, axis in fits["axes"].items():
        if not any(s["x"] for s in axis["series"]):
            continue
        stem = safe_name(f"{quantity}_vs_{key.rsplit('.', 1)[-1]}")
        written += draw_axis_figure(key, axis, quantity, labels, figures / stem)
    theory = fits.get("theory")
    if theory and "alpha" in theory:
        written += draw_theory_figure(theory, quantity, labels, figures / "sim_vs_theory")
    written += draw_scenario_figures(out_dir)
    return written


def draw_scenario_figures(out_dir: Path) -> list[Path]:
    """The figures a scenario draws from a campaign of its runs (grain on plate: paper §3)."""
    from pfdem.campaigns.records import load_records
    from pfdem.plots.grain_on_plate_campaign import draw_campaign

    _, records = load_records(out_dir)
    return draw_campaign(out_dir, records)
