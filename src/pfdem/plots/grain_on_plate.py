"""Figures of a grain-on-plate run (paper §3), drawn from its run folder only.

- ``strain.png``: ε(t) with the Spiers fit ε = ((n+1) k t)^{1/(n+1)};
- ``activity_vs_strain.png``: solid activity in the contact vs strain;
- ``pore_concentration.png``: mean pore supersaturation (c - c_eq)/c_eq vs time;
- ``grain_shape.png``: η = ½ outline at the first and last snapshots above the plate, the
  part the DEM pushes into the plate hatched as the overlap (the dissolving contact), so it
  does not read as the grain passing into the plate.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from pfdem.io.run_folder import FIGURES_DIR, RunFolder
from pfdem.plots.style import new_figure, save

DAY = 86400.0


def meridian_section(
    ds: xr.Dataset,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str, str]:
    """x, y [µm], the grain's η, the plate mask and the axis labels of a snapshot.

    A sphere's (r, z) fields are mirrored about the axis r = 0, so the section through the
    axis is drawn (−R … R); a plane run is returned as it is.
    """
    eta, plate = ds["eta"].values[0], ds["plate"].values
    if "r_m" in ds.coords or "r_m" in ds:
        r, z = ds["r_m"].values * 1e6, ds["z_m"].values * 1e6
        x = np.concatenate([-r[::-1], r])
        eta = np.concatenate([eta[::-1], eta], axis=0)
        plate = np.concatenate([plate[::-1], plate], axis=0)
        return x, z, eta, plate, "r [µm] (mirrored about the axis)", "z [µm]"
    return ds["x_m"].values * 1e6, ds["y_m"].values * 1e6, eta, plate, "x [µm]", "y [µm]"


def draw_shape(
    ax: Any, path: Path, style: str, colour: str, label: str, hatch: bool
) -> tuple[str, str, float, float]:
    """Draw a snapshot's grain outline (η = ½) above the plate, and hatch the overlap.

    Returns the axis labels, the plate top and the lowest y [µm].
    """
    with xr.open_dataset(path) as ds:
        x, y, eta, plate, xlabel, ylabel = meridian_section(ds)
        plate = plate.astype(bool)
    plate_top = float(y[int(plate[0].sum()) - 1] + (y[1] - y[0]) / 2)
    above = np.where(plate, np.nan, eta)
    ax.contour(x, y, above.T, levels=[0.5], linestyles=style, colors=colour)
    if hatch:
        inside = np.where(plate & (eta >= 0.5), 1.0, np.nan)
        ax.contourf(x, y, inside.T, levels=[0.5, 1.5], colors="none", hatches=["////"])
    ax.plot([], [], style, color=colour, label=label)
    ax.axhline(plate_top, color="0.3", lw=0.8)
    return xlabel, ylabel, plate_top, float(y[0])


def draw(run_dir: Path) -> list[Path]:
    folder = RunFolder(run_dir)
    series, summary = folder.read_series(), folder.read_summary()
    out = run_dir / FIGURES_DIR
    t = series["time_s"]
    written = []

    fig, axes = new_figure()
    ax = axes[0][0]
    ax.plot(t / DAY, 100 * series["strain"], "o", ms=3, label="simulated")
    if "spiers_n" in summary:
        n, k = summary["spiers_n"], summary["spiers_k_per_s"]
        tt = np.linspace(t[1] if t.size > 1 else t[0], t[-1], 200)
        ax.plot(
            tt / DAY,
            100 * ((n + 1) * k * tt) ** (1 / (n + 1)),
            "k--",
            label=f"Spiers fit, n+1 = {n + 1:.2f}, r = {summary['spiers_r']:.4f}",
        )
    ax.set_xlabel("time [day]")
    ax.set_ylabel("vertical strain ε = Δy/2R [%]")
    ax.legend()
    written.append(save(fig, out / "strain.png"))

    fig, axes = new_figure()
    ax = axes[0][0]
    ax.plot(100 * series["strain"], series["solid_activity"], "-")
    ax.set_xlabel("vertical strain [%]")
    ax.set_ylabel("solid activity a_s in the contact")
    written.append(save(fig, out / "activity_vs_strain.png"))

    fig, axes = new_figure()
    ax = axes[0][0]
    ax.plot(t / DAY, 100 * series["pore_supersaturation"], "-")
    ax.set_xlabel("time [day]")
    ax.set_ylabel("mean pore (c − c_eq)/c_eq [%]")
    written.append(save(fig, out / "pore_concentration.png"))

    snapshots = folder.snapshot_paths()
    fig, axes = new_figure(width=4.5, height=4.5)
    ax = axes[0][0]
    for path, style, colour in ((snapshots[0], "--", "0.5"), (snapshots[-1], "-", "k")):
        with xr.open_dataset(path) as ds:
            label = f"t = {ds.attrs['time_s'] / DAY:.3g} day"
        xlabel, ylabel, plate_top, y0 = draw_shape(ax, path, style, colour, label, style == "-")
    ax.axhspan(y0, plate_top, color="tab:blue", alpha=0.15, lw=0, label="plate")
    ax.fill_between([], [], hatch="////", facecolor="none", label="overlap (dissolving contact)")
    ax.set_aspect("equal")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper right", fontsize=8)
    written.append(save(fig, out / "grain_shape.png"))
    return written
