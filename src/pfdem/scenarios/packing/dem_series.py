"""DEM outputs of a packing run: its VTK series, and the DEM state its figures draw.

Every field snapshot of a packing run carries the DEM state of the last coupling as ``dem_*``
attributes (:meth:`Packing.snapshot_attrs`, :class:`pfdem.dem.DEMFrame`), read back by
:func:`dem_frame_of`. With ``output.vtk = true`` the same state is written at each snapshot,
while the run goes (:meth:`Packing.extra_vtk_writer`, :mod:`pfdem.io.vtk_series`), as two
series in the run's ``fields/`` folder:

* ``dem_bodies_NNNN.vtu`` / ``dem_contacts_NNNN.vtu`` (:func:`pfdem.dem.write_dem_frame_vtk`:
  grain and wall polygons; the contact network as lines centroid → contact point → centroid
  with the normal and tangential forces, N);
* ``dem_bodies.pvd`` and ``dem_contacts.pvd``, their time series (simulated time in s) that
  ParaView opens.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pfdem.dem import DEMFrame, write_dem_frame_vtk
from pfdem.io.run_data import Snapshot, read_snapshot
from pfdem.io.run_folder import RunFolder

__all__ = ["dem_frame_of", "movie_frame", "read_dem_frames", "write_dem_vtk_series"]

PREFIX = "dem_"
SERIES = ("dem_bodies", "dem_contacts")
"""The VTK series of the DEM state (``fields/<series>.pvd``)."""


def dem_frame_of(attrs: Mapping[str, Any]) -> tuple[int, DEMFrame] | None:
    """(number of grains, DEM frame) stored in a snapshot's attributes; None if it has none."""
    if f"{PREFIX}vertex_counts" not in attrs:
        return None
    arrays = {k.removeprefix(PREFIX): v for k, v in attrs.items() if k.startswith(PREFIX)}
    return int(np.asarray(attrs["dem_grains"])), DEMFrame.from_arrays(arrays)


def read_dem_frames(run_dir: str | Path) -> list[tuple[float, int, DEMFrame]]:
    """(time in s, number of grains, DEM frame) of every snapshot of ``run_dir`` that holds one."""
    frames = []
    for path in RunFolder(Path(run_dir)).snapshot_paths():
        snapshot = read_snapshot(path)
        found = dem_frame_of(snapshot.attrs)
        if found is not None:
            frames.append((snapshot.time_s, *found))
    return frames


def movie_frame(snapshot: Snapshot) -> Snapshot:
    """What the movie needs of a snapshot: Σ_j η_j (``eta_sum``), c, and its attributes (the
    DEM state): 2 grids instead of the order parameters + 4 (``Packing.figure_frame``)."""
    fields = {"eta_sum": snapshot.fields["eta"].sum(axis=0), "c": snapshot.fields["c"]}
    return Snapshot(snapshot.time_s, snapshot.coords, fields, snapshot.attrs)


def write_dem_vtk_series(frame: DEMFrame, stem: Path) -> dict[str, Path]:
    """Write the bodies and contacts of ``frame`` from ``stem``; return them by series."""
    bodies, contacts = write_dem_frame_vtk(frame, stem)
    return dict(zip(SERIES, (bodies, contacts), strict=True))
