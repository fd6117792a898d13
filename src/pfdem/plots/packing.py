"""Figures of a packing run (issue 9), drawn from its :class:`~pfdem.io.run_data.RunRecord`
(read from the run folder, or handed over from memory at the end of the run).

- ``axial_strain.png``: axial strain ε(t) with the Spiers fit ε = ((n+1) k t)^{1/(n+1)};
- ``porosity.png``: porosity vs time;
- ``contact_pressure.png``: mean, median and 10–90 % band of the contact pressures vs time,
  with the contact width (median) on a second axis;
- ``coordination.png``: coordination number and pore supersaturation vs time;
- ``packing.png``: η_j = ½ outlines of the grains at the first and last snapshots, walls, and
  the contact network (force chains) of the last snapshot;
- ``movie.gif``: Σ η with the contact network, and c, of every snapshot (Pillow writer).

The movie is drawn from the record's frames (:func:`figure_frame`: Σ η, c and the DEM state
of every snapshot). The contact network is drawn from the DEM state stored in each snapshot
(:mod:`pfdem.scenarios.packing.dem_series`): one segment per contact, grain centroid →
contact point → other grain's centroid (a wall contact: grain centroid → contact point), its
width proportional to the normal force (the largest of the run: 4 pt). The DEM VTK series
(``fields/dem_bodies.pvd`` ...) is written by the run itself, at each snapshot.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from pfdem.dem import DEMFrame
from pfdem.io.run_data import RunRecord
from pfdem.plots.style import new_figure, save
from pfdem.scenarios.packing.dem_series import dem_frame_of
from pfdem.scenarios.packing.dem_series import movie_frame as figure_frame

__all__ = ["draw", "figure_frame", "network_segments"]

DAY = 86400.0


def _strain(ax: Any, t: Any, series: Any, summary: Any) -> None:
    ax.plot(t / DAY, 100 * series["axial_strain"], "o", ms=3, label="simulated")
    if "spiers_n" in summary:
        n, k = summary["spiers_n"], summary["spiers_k_per_s"]
        tt = np.linspace(t[1] if t.size > 1 else t[0], t[-1], 200)
        label = f"Spiers fit, n+1 = {n + 1:.2f}, R² = {summary['spiers_r2']:.4f}"
        ax.plot(tt / DAY, 100 * ((n + 1) * k * tt) ** (1 / (n + 1)), "k--", label=label)
    ax.set_xlabel("time [day]")
    ax.set_ylabel("axial strain [%]")
    ax.legend()


def network_segments(frame: DEMFrame, n_grains: int) -> tuple[list[Any], Any]:
    """Segments (µm) of the contact network and their normal forces (N); module doc."""
    segments = []
    um = 1e6
    for k in range(frame.n_contacts):
        i, j = (int(b) for b in frame.contact_bodies[k])
        point = frame.contact_points_m[k] * um
        ends = [frame.centroids_m[b] * um for b in (i, j) if b < n_grains]
        if len(ends) == 2:
            segments.append([ends[0], point, ends[1]])
        elif ends:
            segments.append([ends[0], point])
    forces = frame.normal_force_n[
        [k for k in range(frame.n_contacts) if min(frame.contact_bodies[k]) < n_grains]
    ]
    return segments, forces


def _widths(forces: Any, largest: float) -> Any:
    return 0.3 + 3.7 * np.asarray(forces) / largest if largest > 0 else np.ones(len(forces))


def _movie(record: RunRecord, path: Path) -> Path | None:
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.collections import LineCollection

    if not record.frames:
        return None
    frames = []
    for snap in record.frames:
        x, y = snap.coords["x_m"] * 1e6, snap.coords["y_m"] * 1e6
        frames.append((snap.time_s, snap.fields["eta_sum"].T, snap.fields["c"].T, x, y))
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(8, 4))
    _, eta, c, x, y = frames[0]
    ext = (x[0], x[-1], y[0], y[-1])
    im0 = a0.imshow(eta, origin="lower", extent=ext, vmin=0, vmax=1, cmap="gray_r")
    lo = min(float(f[2].min()) for f in frames)
    hi = max(float(f[2].max()) for f in frames)
    im1 = a1.imshow(c, origin="lower", extent=ext, vmin=lo, vmax=hi, cmap="viridis")
    fig.colorbar(im1, ax=a1, label="c [mol/m³]")
    networks = []
    for snap in record.frames:
        dem = dem_frame_of(snap.attrs)
        networks.append(network_segments(dem[1], dem[0]) if dem is not None else ([], []))
    largest = max((float(np.max(f)) for _, f in networks if len(f)), default=0.0)
    lines = LineCollection([], colors="tab:red", alpha=0.8)
    a0.add_collection(lines)

    def set_network(k: int) -> None:
        segments, forces = networks[k]
        lines.set_segments(segments)
        lines.set_linewidth(_widths(forces, largest))

    set_network(0)
    a0.set_title("Σ η, contact network (width ∝ F_n)")
    for a in (a0, a1):
        a.set_xlabel("x [µm]")
    a0.set_ylabel("y [µm]")
    title = fig.suptitle("")

    def update(k: int) -> tuple[Any, ...]:
        t, e, cc, _, _ = frames[k]
        im0.set_data(e)
        im1.set_data(cc)
        set_network(k)
        title.set_text(f"t = {t / DAY:.3g} day")
        return im0, im1, lines, title

    anim = FuncAnimation(fig, update, frames=len(frames))
    anim.save(path, writer=PillowWriter(fps=4))
    plt.close(fig)
    return path


def draw(record: RunRecord, out: Path) -> list[Path]:
    """Write the figures and the movie of the module doc into ``out``."""
    series, summary = record.series, record.summary
    t = series["time_s"]
    written = []

    fig, axes = new_figure()
    _strain(axes[0][0], t, series, summary)
    written.append(save(fig, out / "axial_strain.png"))

    fig, axes = new_figure()
    ax = axes[0][0]
    ax.plot(t / DAY, series["porosity"], "-")
    ax.set_xlabel("time [day]")
    ax.set_ylabel("porosity [–]")
    written.append(save(fig, out / "porosity.png"))

    fig, axes = new_figure()
    ax = axes[0][0]
    ax.fill_between(t / DAY, series["p10_pressure_pa"] / 1e6, series["p90_pressure_pa"] / 1e6,
                    alpha=0.3, label="10–90 %")  # fmt: skip
    ax.plot(t / DAY, series["mean_pressure_pa"] / 1e6, "-", label="mean")
    ax.plot(t / DAY, series["p50_pressure_pa"] / 1e6, "--", label="median")
    ax.set_xlabel("time [day]")
    ax.set_ylabel("contact pressure [MPa]")
    ax.legend(loc="upper left")
    twin = ax.twinx()
    twin.plot(t / DAY, series["p50_contact_width_m"] * 1e6, ":", color="k")
    twin.set_ylabel("median contact width [µm] (dotted)")
    written.append(save(fig, out / "contact_pressure.png"))

    fig, axes = new_figure()
    ax = axes[0][0]
    ax.plot(t / DAY, series["coordination_number"], "-", label="coordination number")
    ax.set_xlabel("time [day]")
    ax.set_ylabel("coordination number [–]")
    twin = ax.twinx()
    twin.plot(t / DAY, 100 * series["pore_supersaturation"], "--", color="tab:red")
    twin.set_ylabel("mean pore (c − c_eq)/c_eq [%] (dashed)")
    written.append(save(fig, out / "coordination.png"))

    fig, axes = new_figure(width=4.5, height=4.5)
    ax = axes[0][0]
    for snap, colour in ((record.first_snapshot, "0.6"), (record.last_snapshot, "k")):
        x, y = snap.coords["x_m"] * 1e6, snap.coords["y_m"] * 1e6
        for eta_k in snap.fields["eta"]:  # one order parameter: separate grains
            if eta_k.max() > 0.5:
                ax.contour(x, y, eta_k.T, levels=[0.5], colors=colour, linewidths=0.8)
        walls = snap.fields["walls"].T
        ax.plot([], [], color=colour, label=f"t = {snap.time_s / DAY:.3g} day")
    ax.contourf(x, y, walls, levels=[0.5, 1.5], colors=["tab:blue"], alpha=0.2)
    dem = dem_frame_of(record.last_snapshot.attrs)
    if dem is not None:
        from matplotlib.collections import LineCollection

        n_grains, frame = dem
        segments, forces = network_segments(frame, n_grains)
        largest = float(np.max(forces)) if len(forces) else 0.0
        ax.add_collection(LineCollection(segments, colors="tab:red",
                                         linewidths=_widths(forces, largest)))  # fmt: skip
        ax.plot([], [], color="tab:red", label="contact network (last, width ∝ F_n)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [µm]")
    ax.set_ylabel("y [µm]")
    ax.legend(loc="upper right", fontsize=8)
    written.append(save(fig, out / "packing.png"))
    movie = _movie(record, out / "movie.gif")
    if movie is not None:
        written.append(movie)
    return written
