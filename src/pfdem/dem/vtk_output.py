"""DEM bodies and contacts as VTK unstructured grids (.vtu) that ParaView opens.

``<stem>_bodies.vtu``: one polygon cell per body in its current position, with cell data
``body`` (index), ``wall`` (1 for walls), ``velocity_x_m_per_s``, ``velocity_y_m_per_s``,
``rotation_rad``. ``<stem>_contacts.vtu``: one line cell per contact (overlap region) from the
centroid of body i through the contact point to the centroid of body j (the force-chain
network), with cell data ``normal_force_n``, ``tangential_force_n``, ``overlap_area_m2``.
:func:`write_pvd` indexes a time series of such files.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import numpy as np

if TYPE_CHECKING:
    from pfdem.dem.system import DEMSystem

__all__ = ["write_dem_vtk", "write_pvd"]


def _write(stem: Path, xy: np.ndarray, cells: list[list[int]], tid: int, data: dict) -> Path:
    from pyevtk.hl import unstructuredGridToVTK

    connectivity = np.asarray([k for c in cells for k in c], dtype=np.int64)
    offsets = np.cumsum([len(c) for c in cells]).astype(np.int64)
    x = np.ascontiguousarray(xy[:, 0], dtype=np.float64)
    y = np.ascontiguousarray(xy[:, 1], dtype=np.float64)
    written = unstructuredGridToVTK(
        str(stem), x, y, np.zeros_like(x), connectivity, offsets,
        np.full(len(cells), tid, dtype=np.uint8),
        cellData={k: np.ascontiguousarray(v, dtype=np.float64) for k, v in data.items()},
    )  # fmt: skip
    return Path(written)


def write_dem_vtk(system: DEMSystem, stem: str | Path) -> tuple[Path, Path]:
    """Write the bodies and the contact network of ``system`` (module doc); return both paths.

    Parameters
    ----------
    system : DEMSystem
        Its current positions and last step's contacts are written (m, N).
    stem : str or Path
        Path without extension; ``_bodies.vtu`` and ``_contacts.vtu`` are appended.
    """
    from pyevtk.vtk import VtkLine, VtkPolygon, VtkPolyLine

    stem = Path(stem)
    points: list[np.ndarray] = []
    cells: list[list[int]] = []
    start = 0
    for b in range(system.n_bodies):
        v = system.polygon(b).vertices
        points.append(v)
        cells.append(list(range(start, start + len(v))))
        start += len(v)
    bodies = _write(
        stem.with_name(stem.name + "_bodies"), np.concatenate(points), cells, VtkPolygon.tid,
        {
            "body": np.arange(system.n_bodies),
            "wall": system.arrays.wall.astype(float),
            "velocity_x_m_per_s": system.velocity[:, 0],
            "velocity_y_m_per_s": system.velocity[:, 1],
            "rotation_rad": system.rotation,
        },
    )  # fmt: skip
    contacts = system.contacts(with_polygons=False)
    xy = np.zeros((max(3 * len(contacts), 2), 2))
    lines: list[list[int]] = []
    for k, c in enumerate(contacts):
        xy[3 * k] = system.position[c.body_i]
        xy[3 * k + 1] = c.point
        xy[3 * k + 2] = system.position[c.body_j]
        lines.append([3 * k, 3 * k + 1, 3 * k + 2])
    data = {
        "normal_force_n": [c.normal_force for c in contacts],
        "tangential_force_n": [c.tangential_force for c in contacts],
        "overlap_area_m2": [c.overlap_area for c in contacts],
    }
    if not lines:  # VTK readers want at least one cell: a degenerate line of zero force
        lines, data = [[0, 1]], {k: [0.0] for k in data}
        tid = VtkLine.tid
    else:
        tid = VtkPolyLine.tid
    network = _write(stem.with_name(stem.name + "_contacts"), xy, lines, tid, data)
    return bodies, network


def write_pvd(path: str | Path, entries: Sequence[tuple[float, str | Path]]) -> Path:
    """Write a ParaView collection (.pvd) of (time in s, file) entries, files relative to it."""
    path = Path(path)
    rows = "\n".join(
        f'    <DataSet timestep="{t!r}" part="0" file={quoteattr(str(f))}/>' for t, f in entries
    )
    path.write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
        f"{rows}\n  </Collection>\n</VTKFile>\n"
    )
    return path
