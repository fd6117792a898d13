"""Figures of an indentation run, drawn from its :class:`~pfdem.io.run_data.RunRecord` (read
from the run folder, or handed over from memory at the end of the run).

- ``displacement.png``: indenter displacement vs time with the fitted steady rate;
- ``saturation.png``: mean film and well saturations vs time, with the regime bands;
- ``fields.png``: final maps of η, c (in the fluid only: masked in the solid, η > ½, and in
  the indenter, κ_c = 0), a_s and κ_c (log scale; blank where κ_c = 0, i.e. no solute
  transport) in the (r, z) plane.

A partial run (no steady rate or means in its summary yet) is drawn without them.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib.colors as mcolors
import numpy as np

from pfdem.analysis.regime import DIFFUSION_LIMITED, DISSOLUTION_LIMITED
from pfdem.io.run_data import RunRecord
from pfdem.plots.style import new_figure, save

DAY = 86400.0
# fixed layouts (constrained layout measured every tick label at each save: half the cost)
_LINE_MARGINS = {"left": 0.13, "right": 0.97, "bottom": 0.13, "top": 0.91}
_MAP_MARGINS = {
    "left": 0.06,
    "right": 0.98,
    "bottom": 0.09,
    "top": 0.89,
    "wspace": 0.18,
    "hspace": 0.45,
}


def _displacement(record: RunRecord, out: Path) -> Path:
    series, summary = record.series, record.summary
    fig, axes = new_figure(margins=_LINE_MARGINS)
    ax = axes[0][0]
    t = series["time_s"] / DAY
    ax.plot(t, series["displacement_m"] * 1e6, "-", lw=1.5, label="simulated")
    rate, t0 = summary.get("rate_m_per_s"), summary.get("rate_steady_from_s")
    if rate is not None and t0 is not None:
        k0 = min(int(np.searchsorted(series["time_s"], t0)), t.size - 1)
        y0 = series["displacement_m"][k0]
        tt = series["time_s"][k0:]
        ax.plot(
            tt / DAY,
            (y0 + rate * (tt - tt[0])) * 1e6,
            "k--",
            label=f"steady rate {rate * DAY * 1e6:.3g} µm/day",
        )
        ax.axvline(t0 / DAY, color="0.6", lw=0.8, ls=":", label="steady from")
    ax.set_xlabel("time [day]")
    ax.set_ylabel("displacement [µm]")
    ax.legend()
    return save(fig, out / "displacement.png")


def _mean_label(name: str, summary: Mapping[str, Any], key: str) -> str:
    value = summary.get(key)
    return name if value is None else f"{name} (mean {100 * value:.0f} %)"


def _saturation(record: RunRecord, out: Path) -> Path:
    series, summary = record.series, record.summary
    fig, axes = new_figure(margins=_LINE_MARGINS)
    ax = axes[0][0]
    t = series["time_s"] / DAY
    ax.plot(t, 100 * series["sat_film"], label=_mean_label("film", summary, "sat_film_mean"))
    ax.plot(t, 100 * series["sat_well"], label=_mean_label("well", summary, "sat_well_mean"))
    ax.axhspan(
        100 * DIFFUSION_LIMITED,
        110,
        color="tab:blue",
        alpha=0.07,
        lw=0,
        label=f"diffusion-limited: film ≥ {100 * DIFFUSION_LIMITED:.0f} %",
    )
    ax.axhspan(
        -5,
        100 * DISSOLUTION_LIMITED,
        color="tab:orange",
        alpha=0.07,
        lw=0,
        label=f"dissolution-limited: film ≤ {100 * DISSOLUTION_LIMITED:.0f} %",
    )
    ax.set_ylim(-5, 110)
    ax.set_xlabel("time [day]")
    ax.set_ylabel("saturation [%]")
    regime = summary.get("regime")
    if regime is not None:
        ax.set_title(f"regime: {regime}-limited" if regime != "mixed" else "regime: mixed")
    ax.legend(fontsize=8)
    return save(fig, out / "saturation.png")


def _fields(record: RunRecord, out: Path) -> Path:
    snapshot = record.last_snapshot
    horizontal = "r_m" if "r_m" in snapshot.coords else "x_m"
    x = snapshot.coords[horizontal] * 1e6
    z = snapshot.coords["z_m"] * 1e6
    eta = snapshot.fields["eta"][0]
    kappa = snapshot.fields["kappa_c"]
    # (title, colour-bar label, values, pcolormesh options)
    maps: list[tuple[str, str, np.ndarray, dict[str, Any]]] = [
        ("phase field", "η", eta, {"vmin": 0, "vmax": 1, "cmap": "viridis"}),
        (
            "solute in the fluid (grey: solid η > ½, or indenter)",
            "c [mol/m³]",
            np.where((eta > 0.5) | (kappa <= 0), np.nan, snapshot.fields["c"]),
            {"cmap": "magma"},
        ),
        ("solid activity", "a_s", snapshot.fields["a_s"], {"cmap": "cividis"}),
        (
            "diffusivity (white: κ_c = 0, no transport: solid, indenter)",
            "κ_c [m²/s]",
            np.where(kappa > 0, kappa, np.nan),
            {"cmap": "plasma", "norm": mcolors.LogNorm()},
        ),
    ]
    time_s = snapshot.time_s
    fig, axes = new_figure(2, 2, width=5.0, height=2.6, margins=_MAP_MARGINS)
    for ax, (title, label, values, kwargs) in zip(axes.ravel(), maps, strict=True):
        if label.startswith("c "):
            ax.set_facecolor("0.75")  # shows through where the solid is masked
        mesh = ax.pcolormesh(x, z, values.T, shading="nearest", **kwargs)
        fig.colorbar(mesh, ax=ax, label=label)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(f"{horizontal[0]} [µm]")
        ax.set_ylabel("z [µm]")
        ax.grid(False)
    fig.suptitle(f"t = {time_s / DAY:.3g} day")
    return save(fig, out / "fields.png")


FIGURES = ((_displacement, 0.10), (_saturation, 0.11), (_fields, 0.53))
"""The figures in the order :func:`draw` writes them, each with its draw time [s], for
:func:`pfdem.plots.drawers.split_by_time`: CPU time of each function's first call on the main
job's record after the figure process's warm-up, 3 fresh processes, load 3.3 (0.10-0.11,
0.11-0.12, 0.50-0.57 s; docs/performance.md, "Two figure drawers")."""


def draw(record: RunRecord, out: Path) -> list[Path]:
    """Write displacement.png, saturation.png and fields.png into ``out``."""
    return [figure(record, out) for figure, _ in FIGURES]
