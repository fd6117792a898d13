"""DEM bodies and contacts as VTK unstructured grids (.vtu) that ParaView opens.

``<stem>_bodies.vtu``: one polygon cell per body in its current position, with cell data
``body`` (index), ``wall`` (1 for walls), ``velocity_x_m_per_s``, ``velocity_y_m_per_s``,
``rotation_rad``. ``<stem>_contacts.vtu``: one line cell per contact (overlap region) from the
centroid of body i through the contact point to the centroid of body j (the force-chain
network), with cell data ``normal_force_n``, ``tangential_force_n``, ``overlap_area_m2``.
:func:`write_pvd` indexes a time series of such files.

:class:`DEMFrame` holds what is written as plain arrays, so that a DEM state can be stored
(e.g. in a field snapshot, :meth:`DEMFrame.to_arrays`) and written later
(:func:`write_dem_frame_vtk`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pfdem.io.vtk_series import pvd_text
from pfdem.io.vtk_xml import VTK_LINE, VTK_POLY_LINE, VTK_POLYGON, write_unstructured_grid

if TYPE_CHECKING:
    from pfdem.dem.system import DEMSystem

__all__ = ["DEMFrame", "write_dem_frame_vtk", "write_dem_vtk", "write_pvd"]


def _write(stem: Path, xy: np.ndarray, cells: list[list[int]], tid: int, data: dict) -> Path:
    """``<stem>.vtu``: the ``cells`` (point indices) of type ``tid`` on the points ``xy`` (z =
    0), cell data ``data`` as float64 (:func:`pfdem.io.vtk_xml.write_unstructured_grid`)."""
    connectivity = np.asarray([k for c in cells for k in c], dtype=np.int64)
    offsets = np.cumsum([len(c) for c in cells]).astype(np.int64)
    points = np.zeros((len(xy), 3))
    points[:, :2] = xy
    path = stem.with_name(stem.name + ".vtu")
    write_unstructured_grid(
        path, points, connectivity, offsets, np.full(len(cells), tid, dtype=np.uint8),
        {k: np.asarray(v, dtype=np.float64) for k, v in data.items()},
    )  # fmt: skip
    return Path(os.path.abspath(path))


@dataclass(frozen=True)
class DEMFrame:
    """Bodies and contacts of one DEM state as arrays (SI).

    Attributes
    ----------
    vertex_counts : ndarray of int, shape (n_bodies,)
        Vertices of each body's polygon; ``vertices_m`` holds them body after body.
    vertices_m : ndarray, shape (sum of vertex_counts, 2)
        Polygon vertices in their current position (m).
    centroids_m : ndarray, shape (n_bodies, 2)
        Body centroids (m).
    wall : ndarray of bool, shape (n_bodies,)
    velocity_m_per_s : ndarray, shape (n_bodies, 2)
    rotation_rad : ndarray, shape (n_bodies,)
    contact_bodies : ndarray of int, shape (n_contacts, 2)
        (i, j), i < j, one row per overlap region.
    contact_points_m : ndarray, shape (n_contacts, 2)
    normal_force_n, tangential_force_n, overlap_area_m2 : ndarray, shape (n_contacts,)
    """

    vertex_counts: np.ndarray
    vertices_m: np.ndarray
    centroids_m: np.ndarray
    wall: np.ndarray
    velocity_m_per_s: np.ndarray
    rotation_rad: np.ndarray
    contact_bodies: np.ndarray
    contact_points_m: np.ndarray
    normal_force_n: np.ndarray
    tangential_force_n: np.ndarray
    overlap_area_m2: np.ndarray

    @classmethod
    def from_system(cls, system: DEMSystem) -> DEMFrame:
        """The current positions and the last step's contacts of ``system``."""
        polygons = [system.polygon(b).vertices for b in range(system.n_bodies)]
        contacts = system.contacts(with_polygons=False)
        return cls(
            vertex_counts=np.array([len(v) for v in polygons], dtype=np.int64),
            vertices_m=np.concatenate(polygons).astype(float),
            centroids_m=np.array(system.position, dtype=float),
            wall=np.array(system.arrays.wall, dtype=bool),
            velocity_m_per_s=np.array(system.velocity, dtype=float),
            rotation_rad=np.array(system.rotation, dtype=float),
            contact_bodies=np.array(
                [(c.body_i, c.body_j) for c in contacts], dtype=np.int64
            ).reshape(-1, 2),
            contact_points_m=np.array([c.point for c in contacts], dtype=float).reshape(-1, 2),
            normal_force_n=np.array([c.normal_force for c in contacts], dtype=float),
            tangential_force_n=np.array([c.tangential_force for c in contacts], dtype=float),
            overlap_area_m2=np.array([c.overlap_area for c in contacts], dtype=float),
        )

    @property
    def n_bodies(self) -> int:
        return int(self.vertex_counts.size)

    @property
    def n_contacts(self) -> int:
        return int(self.normal_force_n.size)

    def body_vertices(self, body: int) -> np.ndarray:
        """Polygon of ``body`` (m), shape (m, 2)."""
        start = int(self.vertex_counts[:body].sum())
        return self.vertices_m[start : start + int(self.vertex_counts[body])]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Flat 1-D numeric arrays (netCDF attributes take no 2-D or boolean arrays)."""
        return {
            "vertex_counts": self.vertex_counts,
            "vertices_x_m": self.vertices_m[:, 0],
            "vertices_y_m": self.vertices_m[:, 1],
            "centroids_x_m": self.centroids_m[:, 0],
            "centroids_y_m": self.centroids_m[:, 1],
            "wall": self.wall.astype(np.int8),
            "velocity_x_m_per_s": self.velocity_m_per_s[:, 0],
            "velocity_y_m_per_s": self.velocity_m_per_s[:, 1],
            "rotation_rad": self.rotation_rad,
            "contact_i": self.contact_bodies[:, 0],
            "contact_j": self.contact_bodies[:, 1],
            "contact_x_m": self.contact_points_m[:, 0],
            "contact_y_m": self.contact_points_m[:, 1],
            "normal_force_n": self.normal_force_n,
            "tangential_force_n": self.tangential_force_n,
            "overlap_area_m2": self.overlap_area_m2,
        }

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, object]) -> DEMFrame:
        """Inverse of :meth:`to_arrays`; a missing contact array reads as no contacts."""

        def get(key: str, dtype: type = float) -> np.ndarray:
            return np.atleast_1d(np.asarray(arrays.get(key, []), dtype=dtype))

        def pair(kx: str, ky: str, dtype: type = float) -> np.ndarray:
            return np.column_stack([get(kx, dtype), get(ky, dtype)]).reshape(-1, 2)

        return cls(
            vertex_counts=get("vertex_counts", np.int64),
            vertices_m=pair("vertices_x_m", "vertices_y_m"),
            centroids_m=pair("centroids_x_m", "centroids_y_m"),
            wall=get("wall", np.int8).astype(bool),
            velocity_m_per_s=pair("velocity_x_m_per_s", "velocity_y_m_per_s"),
            rotation_rad=get("rotation_rad"),
            contact_bodies=pair("contact_i", "contact_j", np.int64),
            contact_points_m=pair("contact_x_m", "contact_y_m"),
            normal_force_n=get("normal_force_n"),
            tangential_force_n=get("tangential_force_n"),
            overlap_area_m2=get("overlap_area_m2"),
        )


def write_dem_vtk(system: DEMSystem, stem: str | Path) -> tuple[Path, Path]:
    """Write the bodies and the contact network of ``system`` (module doc); return both paths.

    Parameters
    ----------
    system : DEMSystem
        Its current positions and last step's contacts are written (m, N).
    stem : str or Path
        Path without extension; ``_bodies.vtu`` and ``_contacts.vtu`` are appended.
    """
    return write_dem_frame_vtk(DEMFrame.from_system(system), stem)


def write_dem_frame_vtk(frame: DEMFrame, stem: str | Path) -> tuple[Path, Path]:
    """Write the bodies and contacts of ``frame`` as :func:`write_dem_vtk` does."""
    stem = Path(stem)
    cells: list[list[int]] = []
    start = 0
    for count in frame.vertex_counts:
        cells.append(list(range(start, start + int(count))))
        start += int(count)
    bodies = _write(
        stem.with_name(stem.name + "_bodies"), frame.vertices_m, cells, VTK_POLYGON,
        {
            "body": np.arange(frame.n_bodies),
            "wall": frame.wall.astype(float),
            "velocity_x_m_per_s": frame.velocity_m_per_s[:, 0],
            "velocity_y_m_per_s": frame.velocity_m_per_s[:, 1],
            "rotation_rad": frame.rotation_rad,
        },
    )  # fmt: skip
    n = frame.n_contacts
    xy = np.zeros((max(3 * n, 2), 2))
    lines: list[list[int]] = []
    for k in range(n):
        i, j = frame.contact_bodies[k]
        xy[3 * k] = frame.centroids_m[i]
        xy[3 * k + 1] = frame.contact_points_m[k]
        xy[3 * k + 2] = frame.centroids_m[j]
        lines.append([3 * k, 3 * k + 1, 3 * k + 2])
    data: dict[str, np.ndarray] = {
        "normal_force_n": frame.normal_force_n,
        "tangential_force_n": frame.tangential_force_n,
        "overlap_area_m2": frame.overlap_area_m2,
    }
    if not lines:  # VTK readers want at least one cell: a degenerate line of zero force
        lines, data = [[0, 1]], {k: np.zeros(1) for k in data}
        tid = VTK_LINE
    else:
        tid = VTK_POLY_LINE
    network = _write(stem.with_name(stem.name + "_contacts"), xy, lines, tid, data)
    return bodies, network


def write_pvd(path: str | Path, entries: Sequence[tuple[float, str | Path]]) -> Path:
    """Write a ParaView collection (.pvd) of (time in s, file) entries, files relative to it."""
    path = Path(path)
    path.write_text(pvd_text((t, str(f)) for t, f in entries))
    return path
