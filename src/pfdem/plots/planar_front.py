"""Figures of a planar-front run: front position vs time and the final η profile."""

from __future__ import annotations

from pathlib import Path

from pfdem.io.run_data import RunRecord
from pfdem.plots.style import new_figure, save


def draw(record: RunRecord, out: Path) -> list[Path]:
    """Write front_position.png into ``out``."""
    series, summary = record.series, record.summary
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
    snapshots = [record.first_snapshot]
    if record.last_snapshot.attrs["snapshot"] != record.first_snapshot.attrs["snapshot"]:
        snapshots.append(record.last_snapshot)
    for snapshot in snapshots:
        eta = snapshot.fields["eta"][0].mean(axis=-1)
        label = f"t = {snapshot.time_s / 3600:.3g} h"
        ax.plot(snapshot.coords["x_m"] * 1e6, eta, label=label)
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("η (column mean)")
    ax.legend()
    return [save(fig, out / "front_position.png")]
