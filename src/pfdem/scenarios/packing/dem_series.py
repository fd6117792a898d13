"""DEM time series of a packing run: VTK files (.vtu) and ParaView collections (.pvd).

Every field snapshot of a packing run carries the DEM state of the last coupling as ``dem_*``
attributes (:meth:`Packing.snapshot_attrs`, :class:`pfdem.dem.DEMFrame`). From them this
module writes, in the run's ``fields/`` folder and at the snapshot times:

* ``dem_NNNN_bodies.vtu`` / ``dem_NNNN_contacts.vtu`` (:func:`pfdem.dem.write_dem_frame_vtk`:
  grain and wall polygons; the contact network as lines centroid → contact point → centroid
  with the normal and tangential forces, N);
* ``dem_bodies.pvd`` and ``dem_contacts.pvd``, the time series (simulated time in s) that
  ParaView opens.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from pfdem.dem import DEMFrame, write_dem_frame_vtk, write_pvd
from pfdem.io.run_folder import FIELDS_DIR, RunFolder

__all__ = ["read_dem_frames", "write_dem_series"]

PREFIX = "dem_"


def read_dem_frames(run_dir: str | Path) -> list[tuple[float, int, DEMFrame]]:
    """(time in s, number of grains, DEM frame) of every snapshot that holds one."""
    frames = []
    for path in RunFolder(Path(run_dir)).snapshot_paths():
        with xr.open_dataset(path) as ds:
            attrs = dict(ds.attrs)
        if f"{PREFIX}vertex_counts" not in attrs:
            continue
        arrays = {k.removeprefix(PREFIX): v for k, v in attrs.items() if k.startswith(PREFIX)}
        frame = DEMFrame.from_arrays(arrays)
        frames.append((float(attrs["time_s"]), int(np.asarray(attrs["dem_grains"])), frame))
    return frames


def write_dem_series(run_dir: str | Path) -> list[Path]:
    """Write the DEM .vtu files and the two .pvd collections (module doc); return them."""
    folder = Path(run_dir) / FIELDS_DIR
    bodies: list[tuple[float, str]] = []
    contacts: list[tuple[float, str]] = []
    written: list[Path] = []
    for index, (time_s, _, frame) in enumerate(read_dem_frames(run_dir)):
        b, c = write_dem_frame_vtk(frame, folder / f"dem_{index:04d}")
        bodies.append((time_s, b.name))
        contacts.append((time_s, c.name))
        written += [b, c]
    if bodies:
        written.append(write_pvd(folder / "dem_bodies.pvd", bodies))
        written.append(write_pvd(folder / "dem_contacts.pvd", contacts))
    return written
