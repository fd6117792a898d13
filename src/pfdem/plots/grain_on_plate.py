"""Figures of a grain-on-plate run (paper §3), drawn from its
:class:`~pfdem.io.run_data.RunRecord` (read from the run folder, or handed over from memory at
the end of the run).

- ``strain.png``: ε(t) with the Spiers fit ε = ((n+1) k t)^{1/(n+1)};
- ``activity_vs_strain.png``: solid activity in the contact vs strain;
- ``pore_concentration.png``: mean pore supersaturation (c - c_eq)/c_eq vs time;
- ``grain_shape.png``: η = ½ outline at the first and last snapshots above the plate, the
  part the DEM pushes into the plate hatched as the overlap (the dissolving contact), so it
  does not read as the grain passing into the plate.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from pfdem.io.run_data import RunRecord, Snapshot
from pfdem.plots.style import new_figure, save

if TYPE_CHECKING:
    import xarray as xr

DAY = 86400.0
Section = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str, str]


def meridian_section(ds: xr.Dataset) -> Section:
    """:func:`snapshot_section` of a snapshot opened with xarray."""
    names = ("r_m", "z_m", "x_m", "y_m", "eta", "plate")
    return _section({k: ds[k].values for k in names if k in ds.coords or k in ds})


def snapshot_section(snapshot: Snapshot) -> Section:
    """x, y [µm], the grain's η, the plate mask and the axis labels of a snapshot.

    A sphere's (r, z) fields are mirrored about the axis r = 0, so the section through the
    axis is drawn (−R … R); a plane run is returned as it is.
    """
    return _section({**snapshot.coords, **snapshot.fields})


def _section(ds: Mapping[str, Any]) -> Section:
    eta, plate = ds["eta"][0], ds["plate"]
    if "r_m" in ds:
        r, z = ds["r_m"] * 1e6, ds["z_m"] * 1e6
        x = np.concatenate([-r[::-1], r])
        eta = np.concatenate([eta[::-1], eta], axis=0)
        plate = np.concatenate([plate[::-1], plate], axis=0)
        return x, z, eta, plate, "r [µm] (mirrored about the axis)", "z [µm]"
    return ds["x_m"] * 1e6, ds["y_m"] * 1e6, eta, plate, "x [µm]", "y [µm]"


def draw_shape(
    ax: Any, section: Section, style: str, colour: str, label: str, hatch: bool
) -> tuple[str, str, float, float]:
    """Draw a snapshot's grain outline (η = ½) above the plate, and hatch the overlap.

    ``section`` is :func:`snapshot_section` (or :func:`meridian_section`) of the snapshot.
    Returns the axis labels, the plate top and the lowest y [µm].
    """
    x, y, eta, plate, xlabel, ylabel = section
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


def draw(record: RunRecord, out: Path) -> list[Path]:
    """Write strain.png, activity_vs_strain.png, pore_concentration.png and grain_shape.png
    into ``out``."""
    series, summary = record.series, record.summary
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

    fig, axes = new_figure(width=4.5, height=4.5)
    ax = axes[0][0]
    for snapshot, style, colour in (
        (record.first_snapshot, "--", "0.5"),
        (record.last_snapshot, "-", "k"),
    ):
        label = f"t = {snapshot.time_s / DAY:.3g} day"
        xlabel, ylabel, plate_top, y0 = draw_shape(
            ax, snapshot_section(snapshot), style, colour, label, style == "-"
        )
    ax.axhspan(y0, plate_top, color="tab:blue", alpha=0.15, lw=0, label="plate")
    ax.fill_between([], [], hatch="////", facecolor="none", label="overlap (dissolving contact)")
    ax.set_aspect("equal")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend(loc="upper right", fontsize=8)
    written.append(save(fig, out / "grain_shape.png"))
    return written
