"""Figures of an indentation run, drawn from its :class:`~pfdem.io.run_data.RunRecord` (read
from the run folder, or handed over from memory at the end of the run).

- ``displacement.png``: indenter displacement vs time with the fitted steady rate;
- ``saturation.png``: mean film and well saturations vs time, with the regime bands;
- ``fields.png``: final maps of η, c (in the fluid only: masked in the solid, η > ½, and in
  the indenter, κ_c = 0), a_s and κ_c (log scale; blank where κ_c = 0, i.e. no solute
  transport) in the (r, z) plane.

A partial run (no steady rate or means in its summary yet) is drawn without them.

Each figure is built in two parts, its frame (figure, axes, labels; for the fields map its
meshes and colour bars on the preview's grid) and its data (``_*_data``), so that the figure
process can build and draw the frame while the run steps and finish it with the record
(:mod:`pfdem.plots.prepared`); ``draw`` builds both at once, to the same pixels.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial
from pathlib import Path
from typing import Any, NamedTuple

import matplotlib.colors as mcolors
import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import QuadMesh
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.text import Text

from pfdem.analysis.regime import DIFFUSION_LIMITED, DISSOLUTION_LIMITED
from pfdem.io.run_data import RunRecord, Snapshot
from pfdem.plots.prepared import DrawOne, FigureSpec, finished_once
from pfdem.plots.style import new_figure, save
from pfdem.plots.ticks import InView, PlainPowers, fixed_ticks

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


def _displacement_frame() -> tuple[Figure, Axes]:
    fig, axes = new_figure(margins=_LINE_MARGINS)
    ax = axes[0][0]
    ax.set_xlabel("time [day]")
    ax.set_ylabel("displacement [µm]")
    return fig, ax


def _displacement_data(ax: Axes, record: RunRecord) -> bool:
    series, summary = record.series, record.summary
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
    ax.legend()
    return True


def _displacement(record: RunRecord, out: Path) -> Path:
    fig, ax = _displacement_frame()
    _displacement_data(ax, record)
    return save(fig, out / "displacement.png")


def _prepare_displacement(preview: RunRecord | None) -> DrawOne:
    fig, ax = _displacement_frame()
    return finished_once(fig, partial(_displacement_data, ax), "displacement.png", _displacement)


def _mean_label(name: str, summary: Mapping[str, Any], key: str) -> str:
    value = summary.get(key)
    return name if value is None else f"{name} (mean {100 * value:.0f} %)"


def _saturation_frame() -> tuple[Figure, Axes, list[Rectangle]]:
    fig, axes = new_figure(margins=_LINE_MARGINS)
    ax = axes[0][0]
    bands = [
        ax.axhspan(
            100 * DIFFUSION_LIMITED,
            110,
            color="tab:blue",
            alpha=0.07,
            lw=0,
            label=f"diffusion-limited: film ≥ {100 * DIFFUSION_LIMITED:.0f} %",
        ),
        ax.axhspan(
            -5,
            100 * DISSOLUTION_LIMITED,
            color="tab:orange",
            alpha=0.07,
            lw=0,
            label=f"dissolution-limited: film ≤ {100 * DISSOLUTION_LIMITED:.0f} %",
        ),
    ]
    ax.set_ylim(-5, 110)
    ax.set_xlabel("time [day]")
    ax.set_ylabel("saturation [%]")
    return fig, ax, bands


def _saturation_data(ax: Axes, bands: list[Rectangle], record: RunRecord) -> bool:
    series, summary = record.series, record.summary
    t = series["time_s"] / DAY
    (film,) = ax.plot(
        t, 100 * series["sat_film"], label=_mean_label("film", summary, "sat_film_mean")
    )
    (well,) = ax.plot(
        t, 100 * series["sat_well"], label=_mean_label("well", summary, "sat_well_mean")
    )
    regime = summary.get("regime")
    if regime is not None:
        ax.set_title(f"regime: {regime}-limited" if regime != "mixed" else "regime: mixed")
    ax.legend(handles=[film, well, *bands], fontsize=8)  # the lines first, then the bands
    return True


def _saturation(record: RunRecord, out: Path) -> Path:
    fig, ax, bands = _saturation_frame()
    _saturation_data(ax, bands, record)
    return save(fig, out / "saturation.png")


def _prepare_saturation(preview: RunRecord | None) -> DrawOne:
    fig, ax, bands = _saturation_frame()
    return finished_once(fig, partial(_saturation_data, ax, bands), "saturation.png", _saturation)


class _Map(NamedTuple):
    title: str
    label: str
    values: np.ndarray
    options: dict[str, Any]
    """pcolormesh keywords; without ``vmin`` the colour limits follow the data."""


def _grid(snapshot: Snapshot) -> tuple[str, np.ndarray, np.ndarray]:
    """The horizontal coordinate's name and the cell centres (x or r, z) [µm]."""
    horizontal = "r_m" if "r_m" in snapshot.coords else "x_m"
    return horizontal, snapshot.coords[horizontal] * 1e6, snapshot.coords["z_m"] * 1e6


def _maps(snapshot: Snapshot) -> list[_Map]:
    eta = snapshot.fields["eta"][0]
    kappa = snapshot.fields["kappa_c"]
    return [
        _Map("phase field", "η", eta, {"vmin": 0, "vmax": 1, "cmap": "viridis"}),
        _Map(
            "solute in the fluid (grey: solid η > ½, or indenter)",
            "c [mol/m³]",
            np.where((eta > 0.5) | (kappa <= 0), np.nan, snapshot.fields["c"]),
            {"cmap": "magma"},
        ),
        _Map("solid activity", "a_s", snapshot.fields["a_s"], {"cmap": "cividis"}),
        _Map(
            "diffusivity (white: κ_c = 0, no transport: solid, indenter)",
            "κ_c [m²/s]",
            np.where(kappa > 0, kappa, np.nan),
            {"cmap": "plasma", "norm": mcolors.LogNorm()},
        ),
    ]


def _time_title(snapshot: Snapshot) -> str:
    return f"t = {snapshot.time_s / DAY:.3g} day"


class _FieldsMap(NamedTuple):
    """The fields map's figure and what its data changes: the meshes, the colour bars whose
    limits follow the data (their axes), the title."""

    fig: Figure
    meshes: list[QuadMesh]
    scaled_bars: list[Axes]
    title: Text


def _fields_frame(snapshot: Snapshot) -> _FieldsMap:
    """The four maps of ``snapshot`` with their colour bars."""
    horizontal, x, z = _grid(snapshot)
    fig, axes = new_figure(2, 2, width=5.0, height=2.6, margins=_MAP_MARGINS)
    meshes, scaled_bars = [], []
    for ax, (title, label, values, options) in zip(axes.ravel(), _maps(snapshot), strict=True):
        if label.startswith("c "):
            ax.set_facecolor("0.75")  # shows through where the solid is masked
        mesh = ax.pcolormesh(x, z, values.T, shading="nearest", **options)
        bar = fig.colorbar(mesh, ax=ax, label=label)
        if isinstance(mesh.norm, mcolors.LogNorm):  # its locators return six decades of ticks
            bar.locator, bar.minorlocator = InView(bar.locator), InView(bar.minorlocator)
            bar.formatter = PlainPowers(bar.formatter)
        if "vmin" not in options:
            scaled_bars.append(bar.ax)
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(f"{horizontal[0]} [µm]")
        ax.set_ylabel("z [µm]")
        ax.grid(False)
        fixed_ticks(ax)  # the grid's extent: every draw of this map has these limits
        meshes.append(mesh)
    return _FieldsMap(fig, meshes, scaled_bars, fig.suptitle(_time_title(snapshot)))


def _changed_by_data(fields_map: _FieldsMap) -> list[Artist]:
    """What :func:`_fields_data` changes, in drawing order: each mesh and then its axes'
    spines (drawn over its edge), the colour bars whose limits follow the data, the title."""
    changing: list[Artist] = []
    for mesh in fields_map.meshes:
        assert mesh.axes is not None
        changing += [mesh, *mesh.axes.spines.values()]
    return [*changing, *fields_map.scaled_bars, fields_map.title]


def _fields_data(fig: Figure, meshes: list[QuadMesh], grid: Snapshot, snapshot: Snapshot) -> bool:
    """The maps of ``snapshot`` on the meshes built for ``grid``'s snapshot (False, nothing
    changed, where the grids differ); data-scaled colour limits (and bars) follow the data."""
    (name, x, z), (name0, x0, z0) = _grid(snapshot), _grid(grid)
    if name != name0 or not (np.array_equal(x, x0) and np.array_equal(z, z0)):
        return False
    for mesh, current in zip(meshes, _maps(snapshot), strict=True):
        mesh.set_array(current.values.T)
        if "vmin" not in current.options:
            mesh.autoscale()  # vmin, vmax from the data: one update of the colour bar
    fig.suptitle(_time_title(snapshot))
    return True


def _fields(record: RunRecord, out: Path) -> Path:
    return save(_fields_frame(record.last_snapshot).fig, out / "fields.png")


def _prepare_fields(preview: RunRecord | None) -> DrawOne:
    if preview is None:
        raise ValueError("the fields map is built on the preview's grid: a preview is needed")
    grid = preview.last_snapshot
    fields_map = _fields_frame(grid)

    def fill(record: RunRecord) -> bool:
        return _fields_data(fields_map.fig, fields_map.meshes, grid, record.last_snapshot)

    changing = partial(_changed_by_data, fields_map)
    return finished_once(fields_map.fig, fill, "fields.png", _fields, changing)


FIGURES = (
    FigureSpec(_displacement, 0.10, _prepare_displacement, 0.06, frame_only=True),
    FigureSpec(_saturation, 0.11, _prepare_saturation, 0.065, frame_only=True),
    FigureSpec(_fields, 0.53, _prepare_fields, 0.13),
)
"""The figures in the order :func:`draw` writes them, each with its draw time [s] and, once
prepared, its finish time [s], for :func:`pfdem.plots.drawers.split_by_time` and
:func:`pfdem.plots.prepared.prepare_figures`: CPU time of each function's first call on the
main job's record after the figure process's warm-up, 3 fresh processes, load 3.3 (0.10-0.11,
0.11-0.12, 0.50-0.57 s; docs/performance.md, "Two figure drawers"); finish after
``prepare_figures`` on the record's first snapshot, 3 fresh processes, load 2.3-2.5
(0.055-0.062, 0.059-0.066 s; "Fifth pass"); the fields map's, redrawn where it changed
(:mod:`pfdem.plots.redraw`), 0.110-0.132 s warmed up and 0.142-0.151 s not, 5 fresh
processes each (``python benchmarks/fields_map_finish.py``; "Sixth pass")."""


def draw(record: RunRecord, out: Path) -> list[Path]:
    """Write displacement.png, saturation.png and fields.png into ``out``."""
    return [figure.draw(record, out) for figure in FIGURES]
