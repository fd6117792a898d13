"""Figures of a planar-front run: front position vs time and the final η profile."""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from pfdem.io.run_folder import FIGURES_DIR, RunFolder
from pfdem.plots.style import new_figure, save


def draw(run_dir: Path) -> list[Path]:
    folder = RunFolder(run_dir)
    series = folder.read_series()
    summary = folder.read_summary()
    fig, axes = new_figure(2)
    ax = axes[0][0]
    ax.plot(
        series["time_s"] / 3600.0, series["front_position_m"] * 1e6, "o-", ms=3, label="simulated"
    )
    t = series["time_s"]
    theory = summary.get("front_speed_theory_m_per_s")
    if theory is not None:
        x0 = series["front_position_m"][0]
        ax.plot(t / 3600.0, (x0 - theory * t) * 1e6, "k--", label="sharp-interface theory")
    ax.set_xlabel("time [h]")
    ax.set_ylabel("front position [µm]")
    ax.legend()
    ax = axes[0][1]
    snapshots = folder.snapshot_paths()
    for path in dict.fromkeys((snapshots[0], snapshots[-1])):
        with xr.open_dataset(path) as ds:
            eta = ds["eta"].values[0].mean(axis=-1)
            ax.plot(ds["x_m"].values * 1e6, eta, label=f"t = {ds.attrs['time_s'] / 3600:.3g} h")
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("η (column mean)")
    ax.legend()
    return [save(fig, run_dir / FIGURES_DIR / "front_position.png")]
