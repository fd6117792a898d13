"""What a run's figures are drawn from, read from its folder or handed over from memory.

A :class:`RunRecord` holds the summary (as in ``summary.json``), the series (as in
``series.csv``), the first and last snapshots (as in ``fields/``) and, for figures that need
every snapshot (a movie), a reduced frame of each (the scenario's ``figure_frame``). The
plot functions take a record only, so one drawing code path serves both sources:
:func:`read_run_record` (``pfdem plot DIR``, from the folder alone) and
:func:`record_from_memory` (the end of a run, from the driver's own arrays, without re-reading
what it has just written). Both give the same values:
the series and snapshots are written losslessly (``repr`` floats, float64 netCDF) and the
summary goes through the same JSON encoding as ``summary.json``.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pfdem.io.atomic import json_default
from pfdem.io.run_folder import TIME_COORD, FieldSpec, RunFolder, snapshot_global_attrs


@dataclass(frozen=True)
class Snapshot:
    """One snapshot in SI: spatial coordinates (``r_m``/``x_m``, ``z_m``/``y_m``), fields
    (``eta`` with a leading phase axis, ``c``, ...) and the file's global attributes."""

    time_s: float
    coords: Mapping[str, NDArray[np.float64]]
    fields: Mapping[str, NDArray[np.float64]]
    attrs: Mapping[str, Any]


@dataclass(frozen=True)
class RunRecord:
    """A run's results as its figures need them (see the module docstring)."""

    scenario: str
    summary: Mapping[str, Any]
    series: Mapping[str, NDArray[np.float64]]
    first_snapshot: Snapshot
    last_snapshot: Snapshot
    frames: tuple[Snapshot, ...] = ()
    """``figure_frame(snapshot)`` of every snapshot in order; () if the figures need none."""


FigureFrame = Callable[[Snapshot], Snapshot | None]
"""Reduces a snapshot to what a scenario's figures need of every snapshot
(:meth:`pfdem.scenarios.base.Scenario.figure_frame`)."""


def snapshot_in_memory(
    index: int,
    time_s: float,
    coords: Mapping[str, NDArray[np.float64]],
    fields: Mapping[str, FieldSpec],
    attrs: Mapping[str, Any],
) -> Snapshot:
    """A copy of the snapshot being written (the model's arrays change at the next step)."""
    return Snapshot(
        float(time_s),
        {k: np.array(v, dtype=float) for k, v in coords.items()},
        {k: np.array(spec.values, dtype=float) for k, spec in fields.items()},
        {
            k: np.array(v) if isinstance(v, np.ndarray) else v
            for k, v in snapshot_global_attrs(index, time_s, attrs).items()
        },
    )


def series_arrays(rows: Sequence[Mapping[str, float]]) -> dict[str, NDArray[np.float64]]:
    """Series rows as columns, the arrays :meth:`RunFolder.read_series` returns."""
    if not rows:
        return {}
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def record_from_memory(
    scenario: str,
    summary: Mapping[str, Any],
    rows: Sequence[Mapping[str, float]],
    first_snapshot: Snapshot,
    last_snapshot: Snapshot,
    frames: tuple[Snapshot, ...] = (),
) -> RunRecord:
    """The record of a run that has just finished, from the driver's memory."""
    encoded = json.loads(json.dumps(dict(summary), default=json_default))
    series = series_arrays(rows)
    return RunRecord(scenario, encoded, series, first_snapshot, last_snapshot, frames)


def preview_record(scenario: str, initial: Snapshot) -> RunRecord:
    """What a run's figures can be built from when it starts (:mod:`pfdem.plots.prepared`):
    its initial state as the first and last snapshot, no summary, no series yet."""
    return RunRecord(scenario, {}, {}, initial, initial)


def read_snapshot(path: Any) -> Snapshot:
    """A netCDF snapshot of ``fields/`` (written by :meth:`RunFolder.write_snapshot`)."""
    import netCDF4

    with netCDF4.Dataset(path) as nc:
        nc.set_auto_mask(False)
        values = {name: np.array(var[...]) for name, var in nc.variables.items()}
        attrs = {name: nc.getncattr(name) for name in nc.ncattrs()}
        dims = set(nc.dimensions)
    coords = {k: v for k, v in values.items() if k in dims and k != TIME_COORD}
    fields = {k: v for k, v in values.items() if k not in dims}
    return Snapshot(float(attrs["time_s"]), coords, fields, attrs)


def read_run_record(folder: RunFolder, figure_frame: FigureFrame | None = None) -> RunRecord:
    """The record of the run in ``folder``, from its files alone (finished or partial);
    with ``figure_frame``, its frames from every snapshot (each read once)."""
    paths = folder.snapshot_paths()
    if not paths:
        raise FileNotFoundError(f"{folder.path}: no snapshot in fields/ to draw from")
    frames: list[Snapshot] = []
    if figure_frame is None:
        first = read_snapshot(paths[0])
        last = first if len(paths) == 1 else read_snapshot(paths[-1])
    else:
        for k, path in enumerate(paths):
            snapshot = read_snapshot(path)
            first = snapshot if k == 0 else first
            last = snapshot
            frame = figure_frame(snapshot)
            if frame is not None:
                frames.append(frame)
    scenario = str(folder.read_meta()["scenario"])
    summary, series = folder.read_summary(), folder.read_series()
    return RunRecord(scenario, summary, series, first, last, tuple(frames))
